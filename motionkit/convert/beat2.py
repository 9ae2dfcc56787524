"""BEAT2 / BEATX (``smplxflame_30/*.npz`` SMPL-X fits, 30 FPS, y-up) -> HumanML3D-layout folder.

Per sequence (data_formats.md §2.2, §4.6):

1. ``poses`` (T, 165) axis-angle (``[0:3]`` global orientation, ``[3:66]`` the
   21 body joints), ``trans`` (T, 3) metres, ``betas`` (300,),
   ``mocap_frame_rate`` (30) from the ``.npz`` (read with ``allow_pickle=False``);
2. the first 22 SMPL-X joints by FK.  With ``--body-model SMPLX_NEUTRAL_2020.npz``
   the rest joints are ``J_regressor @ (v_template + shapedirs . betas)`` for
   each sequence's betas (expressions, which only move the face, are taken as
   zero).  Without a model file the embedded SMPL MALE zero-shape skeleton is
   used: HumanML3D retargets every bone length, but the rest bone *directions*
   of the two bodies differ, and on a real BEAT2 clip ``new_joints`` differ from
   the conversion with the clip's own SMPL-X rest skeleton by 2.7 cm on average
   and 10 cm at worst (left elbow), rot6d channels by up to 0.68 (issue 10 #16;
   stated in the warning and the manifest);
3. no axis change (y-up); 30 -> 20 FPS by time-aligned linear interpolation of
   the positions (a 3:2 ratio: HumanML3D's ``int(30 / 20) = 1`` stride would
   keep 30 FPS mislabelled as 20);
4. ``joints_to_hml263``.

Texts are the spoken transcript of ``textgrid/{id}.TextGrid``; audio features
come from ``wave16k/{id}.wav``; splits from ``train_test_split.csv`` (``id,type``).
"""

from __future__ import annotations

import csv
import functools
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, smplx_body_joints
from ..exceptions import MotionkitError
from ..io import load_npz
from ..util import valid_choice
from .dataset import AudioTrack, Clip, Conversion, Dataset, DatasetScan, InputError, Motion, ResampleOption
from .scan_helpers import audio_options, body_model_file, input_name, record_input
from .slicing import SLICE_PRESETS
from .textgrid import read_textgrid, transcript
from .texts import speech_captions

__all__ = ["DATASET", "BeatOptions", "BeatLoader", "scan", "beat_conversion", "BEAT2_FPS",
           "NO_BODY_MODEL_ERROR"]

BEAT2_FPS = 30.0
#: Measured size of the no-``--body-model`` approximation (issue 10 #16, a real BEAT2 clip).
NO_BODY_MODEL_ERROR = ("new_joints differ from the conversion with the clip's own SMPL-X rest skeleton by "
                       "2.7 cm on average and 10 cm at worst (left elbow); rot6d channels by up to 0.68")


@dataclass(frozen=True)
class BeatOptions:
    """Options of a BEAT2 conversion.

    Attributes
    ----------
    audio : bool
        Compute ``audio_features/`` from each clip's wav.
    body_model : path, optional
        SMPL-X model file (``SMPLX_NEUTRAL_2020.npz``) for shape-aware rest joints.
    resample : {"auto", "linear"}
        30 -> 20 FPS method (``auto`` = linear; a stride cannot do 3:2).
    hands : bool
        Also write the 52-joint body + hands features (:mod:`.hands`); needs
        ``body_model`` (the fingers' rest joints).
    """

    audio: bool = True
    body_model: str | None = None
    resample: ResampleOption = "auto"
    hands: bool = False


@dataclass(eq=False)
class BeatLoader:
    """``loader(clip, raw) -> Motion`` of BEAT2: SMPL-X body FK of one ``.npz``.

    With a body model the rest joints depend on each clip's betas; they are
    cached per loader, i.e. per model (a cache keyed on the betas alone would
    hand a second conversion with another model the first model's joints).
    """

    rest_joints: np.ndarray
    parents: np.ndarray
    body_model: object = None
    _rest_cache: dict = field(default_factory=dict, repr=False)

    def rest_for(self, betas: np.ndarray) -> np.ndarray:
        if self.body_model is None:
            return self.rest_joints
        key = betas.tobytes()
        if key not in self._rest_cache:
            if len(self._rest_cache) > 64:
                self._rest_cache.clear()
            self._rest_cache[key] = self.body_model.rest_joints(betas)
        return self._rest_cache[key]

    def __call__(self, clip: Clip, raw: bytes) -> Motion:
        poses, trans, betas, fps = _checked(*_npz_arrays(raw))
        joints = smplx_body_joints(poses[:, :66], rest_joints=self.rest_for(betas), parents=self.parents,
                                   translation=trans)
        tiers = _tiers(clip)
        return Motion(joints=joints, fps=fps, captions=speech_captions(_transcript(tiers)),
                      span_captions=functools.partial(_span_captions, tiers))


def _npz_arrays(raw: bytes):
    try:
        archive = load_npz(raw)  # member headers checked before their data (motionkit.io)
    except Exception as error:
        raise InputError(f"unreadable npz: {type(error).__name__}: {error}") from None
    with archive:
        missing = [key for key in ("poses", "trans") if key not in archive.files]
        if missing:
            raise InputError(f"missing keys: {', '.join(missing)} (has {', '.join(sorted(archive.files))})")
        try:
            poses = np.asarray(archive["poses"], dtype=np.float64)
            trans = np.asarray(archive["trans"], dtype=np.float64)
            betas = (np.asarray(archive["betas"], dtype=np.float64).reshape(-1) if "betas" in archive.files
                     else np.zeros(0))
            fps = (float(np.asarray(archive["mocap_frame_rate"]).reshape(-1)[0])
                   if "mocap_frame_rate" in archive.files else BEAT2_FPS)
        except (TypeError, ValueError) as error:
            raise InputError(f"non-numeric arrays: {error}") from None
    return poses, trans, betas, fps


def _checked(poses, trans, betas, fps):
    if poses.ndim == 3 and poses.shape[2] == 3:
        poses = poses.reshape(len(poses), -1)
    if poses.ndim != 2 or poses.shape[1] < 66 or poses.shape[1] % 3:
        raise InputError(f"poses must have shape (T, 165) (at least 66 columns), got {poses.shape}")
    if trans.shape != (len(poses), 3):
        raise InputError(f"trans must have shape ({len(poses)}, 3) to match poses, got {trans.shape}")
    if len(poses) == 0:
        raise InputError("zero frames")
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(f"mocap_frame_rate must be positive, got {fps}")
    for name, array in (("poses", poses[:, :66]), ("trans", trans), ("betas", betas)):
        if not np.all(np.isfinite(array)):
            raise InputError(f"{name} contains NaN or inf")
    return poses, trans, betas, fps


def _tiers(clip: Clip) -> list:
    textgrid = clip.extra.get("textgrid")
    if not textgrid or not Path(textgrid).is_file():
        raise InputError(f"missing transcript {textgrid or '(no .TextGrid)'}")
    try:
        return read_textgrid(textgrid)
    except MotionkitError as error:
        raise InputError(f"unreadable transcript: {error}") from None


def _transcript(tiers, start=None, end=None) -> str:
    try:
        return transcript(tiers, start=start, end=end)
    except MotionkitError as error:
        raise InputError(f"unreadable transcript: {error}") from None


def _span_captions(tiers, start_s: float, end_s: float) -> list:
    """The caption of a training slice: the words whose midpoint lies in ``[start_s, end_s)``."""
    return speech_captions(_transcript(tiers, start_s, end_s))


def _read_split_csv(path: Path) -> dict:
    splits = {}
    if not path.is_file():
        return splits
    from ..io import read_text_file

    # A regular UTF-8 file of at most 64 MiB, a spreadsheet's BOM dropped (motionkit.io).
    with io.StringIO(read_text_file(path), newline="") as handle:
        for row in csv.DictReader(handle):
            name = (row.get("id") or "").strip()
            kind = (row.get("type") or "").strip()
            if name:
                splits[name] = kind
    return splits


def _first_existing(*paths: Path) -> Path | None:
    return next((p for p in paths if p.is_file()), None)


def _motion_files(root: Path) -> list:
    if (root / "smplxflame_30").is_dir():
        files = sorted((root / "smplxflame_30").glob("*.npz"))
    else:
        files = sorted(root.glob("**/smplxflame_30/*.npz")) or sorted(root.glob("*.npz"))
    if not files:
        raise MotionkitError(f"no BEAT2 motions found: expected {root}/smplxflame_30/*.npz")
    return files


def _body(options: BeatOptions, inputs: dict, warnings: list):
    if options.body_model is None:
        warnings.append("no --body-model: BEAT2 joints use the embedded SMPL MALE rest skeleton; measured on a "
                        f"real BEAT2 clip, {NO_BODY_MODEL_ERROR}. Pass --body-model SMPLX_NEUTRAL_2020.npz")
        body = {"model": "embedded SMPL MALE, betas = 0 (approximation: pass --body-model SMPLX_NEUTRAL_2020.npz "
                         "for the SMPL-X rest skeleton of each sequence's betas)",
                "approximation_error": NO_BODY_MODEL_ERROR}
        return BeatLoader(SMPL_MALE_REST_JOINTS, np.asarray(SMPL_PARENTS_24[:22])), body
    model, body = body_model_file(options.body_model, betas="per sequence (npz betas); expressions taken as zero",
                                  inputs=inputs)
    if model.num_joints < 22:
        raise MotionkitError(f"{options.body_model} has {model.num_joints} joints; SMPL-X has 55")
    if model.model_type != "smplx":
        warnings.append(f"{options.body_model} is a {model.model_type} model; BEAT2 was fitted with SMPL-X 2020")
    return BeatLoader(np.asarray(model.template_joints, dtype=np.float64), np.asarray(model.parents[:22]),
                      body_model=model), body


def _clip(path: Path, root: Path, split_tables: dict, inputs: dict, audio: bool, tracks: dict) -> Clip:
    seq_id = path.stem
    base = path.parent.parent if path.parent.name == "smplxflame_30" else path.parent
    if base not in split_tables:
        split_tables[base] = _read_split_csv(base / "train_test_split.csv")
        record_input(inputs, base / "train_test_split.csv", root)
    parts = seq_id.split("_")
    textgrid = _first_existing(base / "textgrid" / f"{seq_id}.TextGrid", path.with_suffix(".TextGrid"))
    if textgrid is not None and textgrid.is_relative_to(root):
        record_input(inputs, textgrid, root)
    clip = Clip(seq_id=seq_id, input_path=str(path), input_name=path.relative_to(root).as_posix(),
                split=split_tables[base].get(seq_id, ""),
                info={"speaker": "_".join(parts[:2]) if len(parts) >= 2 else ""},
                extra={"textgrid": str(textgrid) if textgrid else str(base / "textgrid" / f"{seq_id}.TextGrid")})
    if audio:
        wav = _first_existing(base / "wave16k" / f"{seq_id}.wav", path.with_suffix(".wav")) \
            or base / "wave16k" / f"{seq_id}.wav"
        clip.track = seq_id
        tracks[seq_id] = AudioTrack(key=seq_id, path=str(wav), input_name=input_name(wav, root))
    return clip


def scan(root: Path, options: BeatOptions) -> DatasetScan:
    """Scan a BEAT2 folder: a language folder (``beat_english_v2.0.0/`` with ``smplxflame_30/``,
    ``wave16k/``, ``textgrid/``, ``train_test_split.csv``), a folder of several, or a flat folder
    of ``{id}.npz`` / ``.wav`` / ``.TextGrid``.
    """
    valid_choice(options.resample, ("auto", "stride", "linear"), name="resample")
    if options.resample == "stride":
        raise MotionkitError("BEAT2 is 30 FPS: 30 -> 20 FPS cannot be a stride; use --resample linear")
    files = _motion_files(root)
    inputs, warnings, split_tables, tracks = {}, [], {}, {}
    loader, body = _body(options, inputs, warnings)
    clips = [_clip(path, root, split_tables, inputs, options.audio, tracks) for path in files]
    tables = [name for name, table in split_tables.items() if table]
    source = "train_test_split.csv (id,type)" if tables else "absent: no train_test_split.csv"
    if not tables:
        warnings.append("no train_test_split.csv: no sequence has a split")
    manifest_options = {
        "source_fps": BEAT2_FPS,
        "resample": options.resample,
        "resample_30_to_20": "linear" if options.resample == "auto" else options.resample,
        "body_model": body,
        "axes": "y-up as stored",
        "joints": "first 22 SMPL-X joints (body), jaw/eyes/hands ignored",
        "texts": "spoken transcript of the TextGrid word tier (a slice: the words whose midpoint it spans)",
        "features": "motionkit.features.joints_to_hml263 (HumanML3D, feet threshold 0.002)",
        **audio_options(options.audio, "librosa 35-d baseline (EDGE) of the speech wav, one row per feature frame"),
    }
    layout = {}
    if options.hands:
        loader, layout = _with_hands(loader, options), _hands_layout(manifest_options)
    return DatasetScan(clips=clips, tracks=tracks, loader=loader, options=manifest_options, inputs=inputs,
                       input_folders=(root,), warnings=warnings, layout=layout, slicing=SLICE_PRESETS["default"],
                       split_sources={split: source for split in ("train", "val", "test")})


def _with_hands(loader: BeatLoader, options: BeatOptions):
    """``--hands``: the loader that adds the body + hands arrays (SMPL-X fingers need the model file)."""
    from .hands import BeatBodyHandsLoader

    if loader.body_model is None or loader.body_model.num_joints < 55:
        raise MotionkitError("--hands needs --body-model with the SMPL-X fingers (SMPLX_NEUTRAL_2020.npz, 55 joints); "
                             "the embedded SMPL skeleton has none")
    return BeatBodyHandsLoader(loader, options.resample)


def _hands_layout(manifest_options: dict) -> dict:
    from .hands import HANDS_LAYOUT, HANDS_OPTIONS

    manifest_options.update(HANDS_OPTIONS)
    return dict(HANDS_LAYOUT)


#: The BEAT2 dataset module's declaration (see :mod:`motionkit.convert.dataset`).
DATASET = Dataset(name="beat2", options=BeatOptions, scan=scan)


def beat_conversion(root, out, **options) -> Conversion:
    """Scan a BEAT2 folder and describe its conversion (keywords: :class:`BeatOptions`)."""
    return DATASET.conversion(root, out, **options)
