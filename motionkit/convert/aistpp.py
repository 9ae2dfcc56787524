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
``ignore_list.txt`` (lines stripped: one has a trailing space); music is
``MUSIC_DIR/{music_id}.wav`` with the music id the 5th ``_`` field.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, load_body_model, smpl_joints
from ..body.safe_pickle import UnsafePickleError, safe_load_pickle
from ..io import check_frames
from .runner import Conversion, InputError, Sequence, Track, sha256_file
from .texts import AIST_GENRES, aist_captions

__all__ = ["parse_sequence_name", "music_bpm", "load_aist_motion", "aist_conversion", "AIST_FPS"]

AIST_FPS = 60.0
_NAME = re.compile(r"^(g[A-Z]{2})_(s[A-Z]{2})_(c[A-Za-z0-9]+)_(d\d+)_(m[A-Z]{2}\d)_(ch\d+)$")


def parse_sequence_name(name: str) -> dict | None:
    """Fields of an AIST++ sequence name such as ``gBR_sBM_cAll_d04_mBR0_ch01``.

    Returns
    -------
    dict or None
        ``genre, situation, camera, dancer, music_id, choreography``; ``None``
        when the name does not follow the AIST convention.
    """
    match = _NAME.match(name)
    if not match:
        return None
    keys = ("genre", "situation", "camera", "dancer", "music_id", "choreography")
    return dict(zip(keys, match.groups()))


def music_bpm(music_id: str) -> float | None:
    """Tempo (BPM) of an AIST music id: ``80 + 10 n`` (House ``mHO``: ``110 + 5 n``).

    From google-research/mint ``tools/preprocessing.py::_get_tempo``; ``None``
    for ids outside the 60 AIST pieces.
    """
    match = re.fullmatch(r"m([A-Z]{2})(\d)", music_id or "")
    if not match or "g" + match.group(1) not in AIST_GENRES:
        return None
    digit = int(match.group(2))
    if digit > 5:
        return None
    return float(110 + 5 * digit) if match.group(1) == "HO" else float(80 + 10 * digit)


#: Audio file types looked for, in order, as ``MUSIC_DIR/{music_id}.{ext}``.
MUSIC_EXTENSIONS = ("wav", "mp3", "flac", "ogg", "m4a")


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
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        name = line.strip()  # EDGE's copy of ignore_list.txt has a trailing space
        for suffix in (".pkl", ".json", ".npy"):  # Bailando's copy lists "name.json"
            if name.endswith(suffix):
                name = name[: -len(suffix)]
        if name and not name.startswith("#"):
            names.append(name)
    return names


def load_aist_motion(sequence: Sequence, raw: bytes, context: dict):
    """Joints of one AIST++ motion pickle (the converter's ``load_motion``)."""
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
    if poses.ndim == 3 and poses.shape[1:] == (24, 3):
        poses = poses.reshape(len(poses), 72)
    if poses.ndim != 2 or poses.shape[1] != 72:
        raise InputError(f"smpl_poses must have shape (N, 72) or (N, 24, 3), got {poses.shape}")
    if trans.shape != (len(poses), 3):
        raise InputError(f"smpl_trans must have shape ({len(poses)}, 3) to match smpl_poses, got {trans.shape}")
    if len(poses) == 0:
        raise InputError("zero frames")
    check_frames(len(poses), sequence.input_name)  # bounded like every input (motionkit.io)
    if scaling.size != 1 or not np.isfinite(scaling[0]) or scaling[0] <= 0:
        raise InputError(f"smpl_scaling must be one positive number, got {scaling.tolist()}")
    for name, array in (("smpl_poses", poses), ("smpl_trans", trans)):
        if not np.all(np.isfinite(array)):
            bad = np.argwhere(~np.isfinite(array))[0]
            raise InputError(f"{name} contains NaN or inf (first at frame {int(bad[0])})")
    # World = scaling * SMPL + trans (AIST++ fit); metric SMPL scale = SMPL + trans / scaling.
    joints = smpl_joints(poses, translation=trans / scaling[0], rest_joints=context["rest_joints"],
                         parents=context["parents"])
    info = sequence.info
    captions = aist_captions(genre=info.get("genre", ""), situation=info.get("situation", ""), bpm=info.get("bpm"))
    return joints, AIST_FPS, {"joints60": joints.astype(np.float32)}, captions


def aist_conversion(
    root,
    out,
    *,
    music_dir=None,
    audio: bool = True,
    body_model=None,
    resample: str = "auto",
    split_set: str = "crossmodal",
) -> Conversion:
    """Scan an AIST++ annotation folder and describe its conversion.

    Parameters
    ----------
    root : path
        The AIST++ annotations (``motions/``, ``splits/``, ``ignore_list.txt``).
    out : path
        Output folder.
    music_dir : path, optional
        Folder of ``{music_id}.wav``; default ``root/music`` or ``root/wavs``.
    audio : bool
        Compute ``audio_features/`` (needs the music).
    body_model : path, optional
        An SMPL model file (``.pkl``/``.npz``) whose zero-shape rest joints
        replace the embedded SMPL MALE ones.
    resample : {"auto", "stride", "linear"}
        60 -> 20 FPS method (``auto`` = stride 3).
    split_set : str
        Prefix of the split files (``crossmodal`` or ``pose``).

    Returns
    -------
    Conversion
    """
    from ..exceptions import MotionkitError

    root = Path(root).resolve()
    motions_dir = root / "motions" if (root / "motions").is_dir() else root
    motion_files = sorted(motions_dir.glob("*.pkl"))
    if not motion_files:
        raise MotionkitError(f"no AIST++ motions found: expected {root}/motions/*.pkl")
    inputs = {}
    splits = {}
    for split in ("train", "val", "test"):
        split_path = root / "splits" / f"{split_set}_{split}.txt"
        if split_path.is_file():
            inputs[split_path.relative_to(root).as_posix()] = sha256_file(split_path)
        for name in _read_list(split_path):
            splits.setdefault(name, split)
    ignore_path = root / "ignore_list.txt"
    ignored = set(_read_list(ignore_path))
    if ignore_path.is_file():
        inputs["ignore_list.txt"] = sha256_file(ignore_path)
    warnings = []
    if not splits:
        warnings.append(f"no split files {split_set}_{{train,val,test}}.txt under {root / 'splits'}: "
                        "train/val/test.txt will be empty and Mean/Std come from all sequences")

    music_path = None
    if audio:
        candidates = [Path(music_dir)] if music_dir else [root / "music", root / "wavs", root / "audio"]
        music_path = next((c.resolve() for c in candidates if c.is_dir()), None)
        if music_path is None:
            raise MotionkitError(
                f"no music folder ({', '.join(str(c) for c in candidates)} not found): "
                "pass --music-dir DIR with the AIST music ({music_id}.wav) or --no-audio"
            )

    if body_model is not None:
        model = load_body_model(body_model)
        if model.model_type != "smpl":
            raise MotionkitError(
                f"AIST++ was fitted with SMPL (24 joints); {body_model} is a {model.model_type} model"
            )
        rest_joints, parents = model.rest_joints(), model.parents
        body = {"model": "file", "path": Path(body_model).name, "sha256": model.sha256, "betas": "zero"}
        inputs[f"body_model/{Path(body_model).name}"] = model.sha256
    else:
        rest_joints, parents = SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24
        body = {"model": "embedded SMPL MALE, betas = 0 (AIST++ fitting model)"}

    sequences, tracks = [], {}
    for path in motion_files:
        seq_id = path.stem
        fields = parse_sequence_name(seq_id)
        info = {}
        error = None
        track = None
        if fields is None:
            error = "unexpected sequence name (expected like gBR_sBM_cAll_d04_mBR0_ch01)"
        else:
            info = {
                "genre": fields["genre"],
                "situation": fields["situation"],
                "music_id": fields["music_id"],
                "bpm": music_bpm(fields["music_id"]),
            }
            if audio:
                track = fields["music_id"]
                if track not in tracks:
                    audio_file = _music_file(music_path, track)
                    tracks[track] = Track(key=track, path=str(audio_file), input_name=f"music/{audio_file.name}",
                                          start_bpm=info["bpm"])
        sequences.append(
            Sequence(
                seq_id=seq_id,
                input_path=str(path),
                input_name=path.relative_to(root).as_posix(),
                split=splits.get(seq_id, ""),
                info=info,
                track=track,
                status="ignored" if seq_id in ignored else "pending",
                error=error,
            )
        )
    options = {
        "source_fps": AIST_FPS,
        "resample": resample,
        "resample_60_to_20": "stride" if resample == "auto" else resample,
        "body_model": body,
        "axes": "y-up as stored (no AMASS z-up transform)",
        "translation": "smpl_trans / smpl_scaling",
        "split_set": split_set,
        "ignore_list": "ignore_list.txt (stripped lines) left out",
        "audio": "librosa 35-d baseline (EDGE), one row per feature frame" if audio else None,
        "features": "motionkit.features.joints_to_hml263 (HumanML3D, feet threshold 0.002)",
    }
    if audio:
        from .audio import AUDIO_RECIPE

        options["audio_recipe"] = AUDIO_RECIPE
    folders = (root,) + ((music_path,) if music_path is not None else ())
    return Conversion(
        source="aist++",
        root=root,
        out=Path(out),
        sequences=sequences,
        tracks=tracks,
        options=options,
        load_motion=load_aist_motion,
        context={
            "rest_joints": np.asarray(rest_joints, dtype=np.float64),
            "parents": np.asarray(parents),
            "layout_extra": {"joints60": "(N, 24, 3) float32 SMPL joints at 60 FPS, metres, y-up (trans/scaling)"},
        },
        inputs=inputs,
        input_folders=folders,
        warnings=warnings,
    )
