"""AIST++ (``motions/*.pkl`` SMPL fits, 60 FPS, y-up) -> HumanML3D-layout folder.

Per sequence (data_formats.md §1, §4.6):

1. ``smpl_poses`` (N, 72) axis-angle, ``smpl_trans`` (N, 3), ``smpl_scaling``
   (1,) from the pickle (restricted unpickler: nothing is executed);
2. joints = SMPL FK with ``transl = smpl_trans / smpl_scaling`` on the SMPL
   MALE zero-shape rest skeleton (AIST++'s fitting model; embedded, or from
   ``--body-model``) -> ``joints60/{id}.npy`` (N, 24, 3);
3. no axis change (y-up already); 60 -> 20 FPS by stride 3 (``--resample``);
4. ``joints_to_hml263`` of the first 22 joints.

Splits are ``splits/crossmodal_{train,val,test}.txt`` minus
``ignore_list.txt`` (lines stripped: one has a trailing space).  Without
``splits/`` the released crossmodal rule (:func:`motionkit.aist_names.crossmodal_split`)
gives all three; with only some lists (EDGE's ``data/splits/``: train, test and
ignore, no val) val / test come from their list or the rule and train is every
sequence in neither and not ignored (MCM's ``get_index_file.py``).  Music is
``MUSIC_DIR/{music_id}.wav`` with the music id the 5th ``_`` field.  Training
slices: :mod:`.slicing` (10-s windows by default).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..aist_names import AIST_FPS, crossmodal_split, music_tempo, parse_sequence_name
from ..body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, smpl_joints
from ..body.safe_pickle import UnsafePickleError, safe_load_pickle
from ..exceptions import MotionkitError
from ..io import check_frames
from ..util import valid_choice
from .dataset import AudioTrack, Clip, Conversion, Dataset, DatasetScan, InputError, Motion, ResampleOption
from .scan_helpers import audio_options, body_model_file, record_input, require_model_type
from .slicing import SLICE_PRESETS
from .texts import aist_captions

__all__ = ["DATASET", "AistppOptions", "AistLoader", "scan", "aist_conversion", "parse_sequence_name", "music_bpm",
           "AIST_FPS"]

#: Former name of :func:`motionkit.aist_names.music_tempo` (the one tempo rule).
music_bpm = music_tempo

#: Audio file types looked for, in order, as ``MUSIC_DIR/{music_id}.{ext}``.
MUSIC_EXTENSIONS = ("wav", "mp3", "flac", "ogg", "m4a")


@dataclass(frozen=True)
class AistppOptions:
    """Options of an AIST++ conversion.

    Attributes
    ----------
    music_dir : path, optional
        Folder of ``{music_id}.wav``; default ``root/music``, ``root/wavs`` or ``root/audio``.
    audio : bool
        Compute ``audio_features/`` (needs the music).
    body_model : path, optional
        An SMPL model file (``.pkl``/``.npz``) whose zero-shape rest joints
        replace the embedded SMPL MALE ones.
    resample : {"auto", "stride", "linear"}
        60 -> 20 FPS method (``auto`` = stride 3).
    split_set : str
        Prefix of the split files (``crossmodal`` or ``pose``).
    """

    music_dir: str | None = None
    audio: bool = True
    body_model: str | None = None
    resample: ResampleOption = "auto"
    split_set: str = "crossmodal"


def _music_file(music_dir: Path, music_id: str) -> Path:
    for extension in MUSIC_EXTENSIONS:
        candidate = music_dir / f"{music_id}.{extension}"
        if candidate.is_file():
            return candidate
    return music_dir / f"{music_id}.wav"  # reported as missing


def _read_list(path: Path) -> list:
    if not path.is_file():
        return []
    names = []
    from ..io import read_text_bytes

    for line in read_text_bytes(path).decode("utf-8", errors="replace").splitlines():
        name = line.strip()  # EDGE's copy of ignore_list.txt has a trailing space
        for suffix in (".pkl", ".json", ".npy"):  # Bailando's copy lists "name.json"
            if name.endswith(suffix):
                name = name[: -len(suffix)]
        if name and not name.startswith("#"):
            names.append(name)
    return names


def _smpl_arrays(raw: bytes):
    try:
        data = safe_load_pickle(raw)
    except UnsafePickleError as error:
        raise InputError(f"unsafe pickle refused (nothing was executed): {error}") from None
    except Exception as error:
        raise InputError(f"unreadable pickle: {type(error).__name__}: {error}") from None
    if not isinstance(data, dict):
        raise InputError(f"expected a dict with smpl_poses/smpl_trans/smpl_scaling, got {type(data).__name__}")
    missing = [key for key in ("smpl_poses", "smpl_trans", "smpl_scaling") if key not in data]
    if missing:
        raise InputError(f"missing keys: {', '.join(missing)} (has {', '.join(sorted(map(str, data)))})")
    try:
        poses = np.asarray(data["smpl_poses"], dtype=np.float64)
        trans = np.asarray(data["smpl_trans"], dtype=np.float64)
        scaling = np.asarray(data["smpl_scaling"], dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InputError(f"non-numeric SMPL arrays: {error}") from None
    return poses, trans, scaling


def _checked(poses, trans, scaling):
    if poses.ndim == 3 and poses.shape[1:] == (24, 3):
        poses = poses.reshape(len(poses), 72)
    if poses.ndim != 2 or poses.shape[1] != 72:
        raise InputError(f"smpl_poses must have shape (N, 72) or (N, 24, 3), got {poses.shape}")
    if trans.shape != (len(poses), 3):
        raise InputError(f"smpl_trans must have shape ({len(poses)}, 3) to match smpl_poses, got {trans.shape}")
    if len(poses) == 0:
        raise InputError("zero frames")
    check_frames(len(poses), "smpl_poses")  # bounded like every input (motionkit.io)
    if scaling.size != 1 or not np.isfinite(scaling[0]) or scaling[0] <= 0:
        raise InputError(f"smpl_scaling must be one positive number, got {scaling.tolist()}")
    for name, array in (("smpl_poses", poses), ("smpl_trans", trans)):
        if not np.all(np.isfinite(array)):
            bad = np.argwhere(~np.isfinite(array))[0]
            raise InputError(f"{name} contains NaN or inf (first at frame {int(bad[0])})")
    return poses, trans, scaling


@dataclass(frozen=True, eq=False)
class AistLoader:
    """``loader(clip, raw) -> Motion`` of AIST++: SMPL FK of one motion pickle on a fixed rest skeleton."""

    rest_joints: np.ndarray
    parents: np.ndarray

    def __call__(self, clip: Clip, raw: bytes) -> Motion:
        poses, trans, scaling = _checked(*_smpl_arrays(raw))
        # World = scaling * SMPL + trans (AIST++ fit); metric SMPL scale = SMPL + trans / scaling.
        joints = smpl_joints(poses, translation=trans / scaling[0], rest_joints=self.rest_joints,
                             parents=self.parents)
        info = clip.info
        captions = aist_captions(genre=info.get("genre", ""), situation=info.get("situation", ""),
                                 bpm=info.get("bpm"))
        return Motion(joints=joints, fps=AIST_FPS, captions=captions,
                      extra_arrays={"joints60": joints.astype(np.float32)})


_SPLITS = ("train", "val", "test")


def _listed_splits(root: Path, split_set: str, inputs: dict) -> dict:
    """split -> names of each ``splits/{split_set}_{split}.txt`` that exists."""
    lists = {}
    for split in _SPLITS:
        split_path = root / "splits" / f"{split_set}_{split}.txt"
        if split_path.is_file():
            record_input(inputs, split_path, root)
            lists[split] = _read_list(split_path)
    return lists


#: ``split_sources`` entries.
RULE_SOURCE = "the released crossmodal rule (motionkit.aist_names.crossmodal_split)"
REMAINDER_SOURCE = "every sequence in neither val nor test and not ignored (MCM's get_index_file.py)"


def _ignore_list(root: Path, inputs: dict, warnings: list) -> set:
    ignore_path = root / "ignore_list.txt"
    record_input(inputs, ignore_path, root)
    if not ignore_path.is_file():
        warnings.append(f"no {ignore_path}: the 45 badly reconstructed AIST++ sequences of the official ignore list "
                        "are NOT left out (the list cannot be derived; copy ignore_list.txt from the AIST++ download)")
    return set(_read_list(ignore_path))


def _splits(root: Path, split_set: str, names: list, inputs: dict, warnings: list) -> tuple[dict, set, dict]:
    """(name -> split, ignored names, split -> where it came from).

    All three lists present: they are the splits.  None (crossmodal): the
    released rule.  Some (EDGE's folder): val and test from their list or the
    rule, train = every other sequence that is not ignored.
    """
    lists = _listed_splits(root, split_set, inputs)
    sources = {split: f"splits/{split_set}_{split}.txt" for split in lists}
    ignored = _ignore_list(root, inputs, warnings)
    if len(lists) < 3 and split_set == "crossmodal":
        given = bool(lists)
        for split in (("val", "test") if given else _SPLITS):
            if split not in lists:
                lists[split] = [name for name in names if crossmodal_split(name) == split]
                sources[split] = RULE_SOURCE
        if given:
            held = set(lists["val"]) | set(lists["test"])
            lists["train"] = [name for name in names if name not in held and name not in ignored]
            sources["train"] = REMAINDER_SOURCE
        warnings.append("split lists: " + "; ".join(f"{split} from {sources[split]}" for split in _SPLITS))
    splits = {}
    for split in _SPLITS:
        for name in lists.get(split, []):
            splits.setdefault(name, split)
    sources["ignore"] = (f"ignore_list.txt ({len(ignored)} names)" if (root / "ignore_list.txt").is_file()
                         else "absent: no sequence left out (the official list has 45)")
    return splits, ignored, sources


def _music_folder(root: Path, options: AistppOptions) -> Path | None:
    if not options.audio:
        return None
    candidates = [Path(options.music_dir)] if options.music_dir else [root / "music", root / "wavs", root / "audio"]
    music_path = next((c.resolve() for c in candidates if c.is_dir()), None)
    if music_path is None:
        raise MotionkitError(
            f"no music folder ({', '.join(str(c) for c in candidates)} not found): "
            "pass --music-dir DIR with the AIST music ({music_id}.wav) or --no-audio"
        )
    return music_path


def _body(options: AistppOptions, inputs: dict):
    if options.body_model is None:
        return AistLoader(SMPL_MALE_REST_JOINTS, np.asarray(SMPL_PARENTS_24)), \
            {"model": "embedded SMPL MALE, betas = 0 (AIST++ fitting model)"}
    model, body = body_model_file(options.body_model, betas="zero", inputs=inputs)
    require_model_type(model, "smpl", options.body_model, "AIST++ was fitted with SMPL (24 joints)")
    return AistLoader(np.asarray(model.rest_joints(), dtype=np.float64), np.asarray(model.parents)), body


def _clip(path: Path, root: Path, splits: dict, ignored: set, music_path, tracks: dict) -> Clip:
    seq_id = path.stem
    fields = parse_sequence_name(seq_id)
    clip = Clip(seq_id=seq_id, input_path=str(path), input_name=path.relative_to(root).as_posix(),
                split=splits.get(seq_id, ""), status="ignored" if seq_id in ignored else "pending")
    if fields is None:
        clip.error = "unexpected sequence name (expected like gBR_sBM_cAll_d04_mBR0_ch01)"
        return clip
    music_id = fields.music_id
    clip.info = {"genre": fields.genre, "situation": fields.situation, "music_id": music_id,
                 "bpm": music_tempo(music_id)}
    if music_path is not None:
        clip.track = music_id
        if music_id not in tracks:
            audio_file = _music_file(music_path, music_id)
            tracks[music_id] = AudioTrack(key=music_id, path=str(audio_file), input_name=f"music/{audio_file.name}",
                                          start_bpm=clip.info["bpm"])
    return clip


def _manifest_options(options: AistppOptions, body: dict) -> dict:
    return {
        "source_fps": AIST_FPS,
        "resample": options.resample,
        "resample_60_to_20": "stride" if options.resample == "auto" else options.resample,
        "body_model": body,
        "axes": "y-up as stored (no AMASS z-up transform)",
        "translation": "smpl_trans / smpl_scaling",
        "split_set": options.split_set,
        "ignore_list": "ignore_list.txt (stripped lines) left out",
        "features": "motionkit.features.joints_to_hml263 (HumanML3D, feet threshold 0.002)",
        **audio_options(options.audio, "librosa 35-d baseline (EDGE), one row per feature frame"),
    }


def scan(root: Path, options: AistppOptions) -> DatasetScan:
    """Scan an AIST++ annotation folder (``motions/``, ``splits/``, ``ignore_list.txt``, music).

    Raises
    ------
    MotionkitError
        No ``motions/*.pkl``, no music folder (with audio), a non-SMPL ``body_model``.
    """
    valid_choice(options.resample, ("auto", "stride", "linear"), name="resample")
    motion_files = sorted((root / "motions" if (root / "motions").is_dir() else root).glob("*.pkl"))
    if not motion_files:
        raise MotionkitError(f"no AIST++ motions found: expected {root}/motions/*.pkl")
    inputs: dict = {}
    warnings: list = []
    splits, ignored, sources = _splits(root, options.split_set, [path.stem for path in motion_files], inputs,
                                       warnings)
    music_path = _music_folder(root, options)
    loader, body = _body(options, inputs)
    tracks: dict = {}
    clips = [_clip(path, root, splits, ignored, music_path, tracks) for path in motion_files]
    return DatasetScan(
        clips=clips, tracks=tracks, loader=loader, options=_manifest_options(options, body), inputs=inputs,
        input_folders=(root,) + ((music_path,) if music_path is not None else ()), warnings=warnings,
        layout={"joints60": "(N, 24, 3) float32 SMPL joints at 60 FPS, metres, y-up (trans/scaling), whole "
                            "sequences only"},
        slicing=SLICE_PRESETS["default"], split_sources=sources,
    )


#: The AIST++ dataset module's declaration (see :mod:`motionkit.convert.dataset`).
DATASET = Dataset(name="aist++", options=AistppOptions, scan=scan)


def aist_conversion(root, out, **options) -> Conversion:
    """Scan an AIST++ annotation folder and describe its conversion (keywords: :class:`AistppOptions`)."""
    return DATASET.conversion(root, out, **options)
