"""HumanML3D itself: AMASS SMPL-H + HumanAct12 + ``index.csv`` -> the HumanML3D folder.

Reproduces EricGuo5513/HumanML3D's three notebooks (data_formats.md §4.1, §5,
§5.5) with every quirk on by default and one option to fix each:

==========================================  ==========================  ==============================
reference behaviour (default)               option                      fixed behaviour
==========================================  ==========================  ==============================
``poses[::int(fps / 20)]`` (59.94 FPS ->    ``fix_downsampling``        20 FPS by time (linear); the
29.97 FPS, 250 -> 20.8, labelled 20)                                    same time windows are cut
male model only for the str ``'male'``      ``fix_gender``              bytes decoded; ``neutral`` used
(bytes ``b'male'``, ``neutral`` -> female)
scrambled finger pairs when mirroring 52    ``hands="fixed"``           finger k <-> finger k
==========================================  ==========================  ==============================

Kept as the reference has them (they define the dataset, not bugs):
sub-dataset trims at 20 FPS before the crop (``Eyes_Japan_Dataset`` and
``MPI_HDM05`` 3 s, ``TotalCapture`` and ``MPI_Limits`` 1 s, ``Transitions_mocap``
0.5 s, matched as substrings of ``source_path``), ``data[start_frame:end_frame]``
from ``index.csv`` (HumanAct12 rows are not cropped), ``p @ [[1,0,0],[0,0,1],
[0,1,0]]`` then ``x *= -1`` (AMASS only), mirror copies ``M{name}``, statistics
over every clip of the folder (test split included) leaving out NaN clips.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import MotionkitError
from ..features.mirror import mirror_caption_lines, mirror_joints, mirror_name
from .amass import SmplhModels, amass_joints, model_gender, read_amass
from ..io import read_text_file
from ..util import sha256_file
from .dataset import Clip, Conversion, Dataset, DatasetScan, InputError, Motion

__all__ = ["DATASET", "HumanML3DOptions", "HumanML3DLoader", "scan", "humanml3d_conversion", "REFERENCE_TRIMS",
           "IndexRow", "read_index_csv", "reference_trim_frames", "clip_source_frames", "amass_clip",
           "humanact12_clip", "resolve_source", "streamed_mean_std", "HUMANML3D_FPS"]

HUMANML3D_FPS = 20
#: Seconds cut from the start of every AMASS clip whose ``source_path``
#: contains the name (``raw_pose_processing.ipynb``); all matches apply.
REFERENCE_TRIMS = (("Eyes_Japan_Dataset", 3.0), ("MPI_HDM05", 3.0), ("TotalCapture", 1.0),
                   ("MPI_Limits", 1.0), ("Transitions_mocap", 0.5))
_INDEX_COLUMNS = ("source_path", "start_frame", "end_frame", "new_name")
_MAX_TEXT_BYTES = 1 << 20
#: Longest ``new_name`` (UTF-8 bytes): ``M{name}.npy`` and its temporaries must fit a file name (255 bytes).
_MAX_NAME_BYTES = 200


@dataclass(frozen=True)
class IndexRow:
    """One row of HumanML3D's ``index.csv`` (frames at 20 FPS, after the trims)."""

    line: int
    source_path: str
    start_frame: int
    end_frame: int
    name: str

    @property
    def is_humanact12(self) -> bool:
        return "humanact12" in self.source_path


def read_index_csv(path) -> list:
    """Rows of ``index.csv`` (``source_path,start_frame,end_frame,new_name``).

    Read with :func:`motionkit.io.read_text_file` (a regular file of at most
    64 MiB of UTF-8; a spreadsheet's byte-order mark is dropped).

    Raises
    ------
    motionkit.MotionkitError
        Not a readable text file, missing columns, a frame that is not an
        integer, an unsafe, over-long or duplicated ``new_name``.
    """
    path = Path(path)
    try:
        text = read_text_file(path)
    except OSError as error:
        raise MotionkitError(f"cannot read the index {path}: {error.strerror or error}") from None
    reader = csv.DictReader(io.StringIO(text))
    try:
        return _index_rows(path, reader)
    except csv.Error as error:
        raise MotionkitError(f"{path} line {reader.line_num}: not a readable CSV row ({error})") from None


def _index_rows(path: Path, reader: csv.DictReader) -> list:
    missing = [c for c in _INDEX_COLUMNS if c not in (reader.fieldnames or ())]
    if missing:
        raise MotionkitError(f"{path}: expected columns {','.join(_INDEX_COLUMNS)}, missing {', '.join(missing)}")
    rows, seen = [], set()
    for line, record in enumerate(reader, start=2):
        name = (record["new_name"] or "").strip()
        name = name[:-4] if name.endswith(".npy") else name
        if not name or "/" in name or "\\" in name or name.startswith(".") or name in seen:
            raise MotionkitError(f"{path} line {line}: bad or duplicated new_name {record['new_name']!r}")
        if len(name.encode("utf-8")) > _MAX_NAME_BYTES:
            raise MotionkitError(
                f"{path} line {line}: new_name of {len(name)} characters is too long (at most "
                f"{_MAX_NAME_BYTES} bytes: the output file names M{{name}}.npy are built from it)")
        try:
            start, end = int(record["start_frame"]), int(record["end_frame"])
        except (TypeError, ValueError):
            raise MotionkitError(f"{path} line {line}: start_frame/end_frame must be integers") from None
        seen.add(name)
        rows.append(IndexRow(line, (record["source_path"] or "").strip(), start, end, name))
    return rows


def reference_trim_frames(source_path: str, fps: float = HUMANML3D_FPS) -> int:
    """20-FPS frames the reference cuts from the start (``int(seconds * fps)`` per match)."""
    return sum(int(seconds * fps) for name, seconds in REFERENCE_TRIMS if name in source_path)


def _crop_bounds(row: IndexRow, length: int, path: str):
    start = row.start_frame + length if row.start_frame < 0 else row.start_frame
    end = row.end_frame + length if row.end_frame < 0 else row.end_frame
    if not 0 <= start < end <= length:
        raise InputError(
            f"{path}: index.csv line {row.line} ({row.name}) crops frames {row.start_frame}:{row.end_frame} "
            f"but the source has {length} frames at 20 FPS after the trim"
        )
    return start, end


def clip_source_frames(row: IndexRow, num_frames: int, fps: float, *, fix_downsampling: bool, path: str = ""):
    """Which source instants a clip keeps.

    Returns
    -------
    np.ndarray
        Reference (``fix_downsampling=False``): integer source frame indices
        ``arange(0, T, int(fps / 20))[trim + start : trim + end]``.
        Fixed: float source frame positions of the 20-FPS instants that cover
        the same time window (``(trim + start) * step / fps`` s to
        ``(trim + end) * step / fps`` s), for linear interpolation.
    """
    step = int(fps / HUMANML3D_FPS)
    if step < 1:
        raise InputError(f"{path}: frame rate {fps:g} FPS is below 20 FPS (the reference's int(fps / 20) is 0)")
    trim = reference_trim_frames(row.source_path)
    kept = np.arange(0, num_frames, step)
    start, end = _crop_bounds(row, len(kept) - trim, path)
    if not fix_downsampling:
        return kept[trim + start: trim + end]
    seconds_start, seconds_end = (trim + start) * step / fps, (trim + end) * step / fps
    count = int(round((seconds_end - seconds_start) * HUMANML3D_FPS))
    positions = (seconds_start + np.arange(count) / HUMANML3D_FPS) * fps
    return positions[positions <= num_frames - 1]


def _interpolated_joints(motion, model, positions: np.ndarray, num_joints: int) -> np.ndarray:
    from scipy.interpolate import interp1d

    needed = np.arange(int(np.floor(positions[0])), min(int(np.ceil(positions[-1])) + 1, len(motion.poses)))
    joints = amass_joints(motion, model, frames=needed, num_joints=num_joints)
    if len(needed) == 1:
        return joints
    return interp1d(needed.astype(np.float64), joints, axis=0, assume_sorted=True)(positions)


def amass_clip(motion, model, row: IndexRow, *, fix_downsampling: bool = False, num_joints: int = 52,
               path: str = "") -> np.ndarray:
    """One HumanML3D clip of an AMASS motion: joints (T, num_joints, 3), y-up, 20 FPS, ``x *= -1`` applied.

    Equal to the reference's ``joints/{new_name}.npy`` (before ``[:, :22]``).
    """
    frames = clip_source_frames(row, len(motion.poses), motion.fps, fix_downsampling=fix_downsampling, path=path)
    if len(frames) < 2:
        raise InputError(f"{path}: index.csv line {row.line} ({row.name}) keeps {len(frames)} frame(s); need 2")
    if fix_downsampling:
        joints = _interpolated_joints(motion, model, frames, num_joints)
    else:
        joints = amass_joints(motion, model, frames=frames, num_joints=num_joints)
    joints[..., 0] *= -1  # with the (x, z, y) swap: a proper rotation z-up -> y-up
    return joints


def humanact12_clip(raw: bytes, *, path: str = "") -> np.ndarray:
    """A HumanAct12 joint file as the reference takes it: (T, J, 3), y-up, 20 FPS, no crop, no flip."""
    from numpy.lib import format as npy_format

    buffer = io.BytesIO(raw)
    try:
        version = npy_format.read_magic(buffer)
        header = npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0
        shape, _, dtype = header(buffer)
        if dtype.kind != "f" or len(shape) != 3 or shape[1] < 22 or shape[2] != 3:
            raise InputError(f"{path}: expected float joints (T, J >= 22, 3), got {dtype} {shape}")
        buffer.seek(0)
        joints = np.load(buffer, allow_pickle=False)
    except InputError:
        raise
    except Exception as error:
        raise InputError(f"{path}: not a readable .npy file ({type(error).__name__}: {error})") from None
    if not np.all(np.isfinite(joints)):
        raise InputError(f"{path}: joints contain NaN or inf values")
    return np.asarray(joints, dtype=np.float64)


def _read_captions(path) -> list:
    path = Path(path)
    if not os.path.lexists(path):
        raise InputError(f"missing caption file {path}")
    try:  # a link to a regular file is read like the file; a FIFO or a folder is named as such
        text = read_text_file(path, max_bytes=_MAX_TEXT_BYTES)
    except OSError as error:
        raise InputError(f"cannot read the caption file {path}: {error.strerror or error}") from None
    return [line.rstrip("\r") for line in text.split("\n") if line.strip()]


def _captions(extra: dict) -> list:
    if extra["mirror"] and extra.get("mirror_text") and os.path.lexists(extra["mirror_text"]):
        return _read_captions(extra["mirror_text"])  # HumanML3D ships M*.txt itself
    lines = _read_captions(extra["text"])
    return mirror_caption_lines(lines) if extra["mirror"] else lines


@dataclass(frozen=True)
class HumanML3DOptions:
    """Options of a HumanML3D build (the dataset root is the AMASS folder).

    Attributes
    ----------
    index, texts : path
        HumanML3D's ``index.csv`` and ``texts/``.
    body_models : path
        SMPL-H files: ``{male,female}/model.npz`` or ``SMPLH_{MALE,FEMALE}.pkl``.
    humanact12 : path, optional
        HumanAct12 joint files (``*.npy``, (T, 24, 3), y-up, 20 FPS).
    splits : path, optional
        Folder of ``train.txt`` / ``val.txt`` / ``test.txt``.
    fix_downsampling, fix_gender : bool
        The fixes of the module docstring (``False`` reproduces the reference).
    hands : {"humanml3d", "fixed"}
        Finger pairing when mirroring 52-joint ``joints/``.
    mirror : bool
        Also write the mirrored copies ``M{name}``.
    raw_joints : bool
        Also write ``joints/{name}.npy``: the 52 SMPL-H joints (the reference's
        intermediate ``joints/`` folder).
    hand_features : bool
        ``--hands``: also write the 52-joint body + hands features of AMASS
        clips (:mod:`.hands`; HumanAct12 files have no fingers).
    """

    index: Path
    texts: Path
    body_models: Path
    humanact12: Path | None = None
    splits: Path | None = None
    fix_downsampling: bool = False
    fix_gender: bool = False
    hands: Literal["humanml3d", "fixed"] = "humanml3d"
    mirror: bool = True
    raw_joints: bool = False
    hand_features: bool = False


@dataclass(eq=False)
class HumanML3DLoader:
    """``loader(clip, raw) -> Motion`` of one clip (or its mirror ``M{name}``); picklable."""

    models: SmplhModels
    fix_downsampling: bool
    fix_gender: bool
    raw_joints: bool
    hands: str
    hand_features: bool = False

    def __call__(self, clip: Clip, raw: bytes) -> Motion:
        row = clip.extra["row"]
        if row.is_humanact12:
            joints = humanact12_clip(raw, path=clip.input_name)
        else:
            motion = read_amass(raw, path=clip.input_name)
            gender = model_gender(motion.gender, rule="fixed" if self.fix_gender else "humanml3d")
            joints = amass_clip(motion, self.models.get(gender), row, fix_downsampling=self.fix_downsampling,
                                num_joints=52 if (self.raw_joints or self.hand_features) else 22,
                                path=clip.input_name)
        hand_extra = self._hand_arrays(joints, clip) if self.hand_features and joints.shape[1] >= 52 else {}
        if clip.extra["mirror"]:
            joints = mirror_joints(joints, hands=self.hands)
        extra = {"joints": joints} if self.raw_joints else {}
        extra.update(hand_extra)
        return Motion(joints=joints, fps=float(HUMANML3D_FPS), captions=_captions(clip.extra), extra_arrays=extra)

    @staticmethod
    def _hand_arrays(joints: np.ndarray, clip: Clip) -> dict:
        """``--hands`` arrays of the clip (its mirror: every finger paired with the same finger)."""
        from .hands import hand_arrays

        source = mirror_joints(joints, hands="fixed") if clip.extra["mirror"] else joints
        return hand_arrays(source, float(HUMANML3D_FPS))


def resolve_source(source_path: str, *, amass: Path, humanact12: Path | None):
    """The input file of an ``index.csv`` ``source_path`` (``./pose_data/...npy``).

    AMASS rows map to ``AMASS_ROOT/<sub-dataset>/<subject>/<name>.npz``;
    HumanAct12 rows (``./pose_data/humanact12/humanact12/X.npy``) to
    ``HUMANACT12_DIR/X.npy`` (or ``HUMANACT12_DIR/humanact12/X.npy``).
    Returns ``(path or None, relative input name)``.
    """
    relative = source_path.replace("\\", "/")
    for prefix in ("./", "pose_data/"):
        relative = relative[len(prefix):] if relative.startswith(prefix) else relative
    parts = [part for part in relative.split("/") if part not in ("", ".")]
    if not parts or ".." in parts:
        return None, relative
    if parts[0] == "humanact12":
        if humanact12 is None:
            return None, relative
        tail = parts[2:] if len(parts) > 2 and parts[1] == "humanact12" else parts[1:]
        for candidate in (humanact12.joinpath(*tail), humanact12.joinpath("humanact12", *tail)):
            if os.path.lexists(candidate):
                return candidate, "humanact12/" + "/".join(tail)
        return None, "humanact12/" + "/".join(tail)
    stem = parts[-1][:-4] if parts[-1].endswith(".npy") else parts[-1]
    candidate = amass.joinpath(*parts[:-1], stem + ".npz")
    # Anything at that name is the input: the reader says what is wrong with a FIFO,
    # a device or a folder (they are not "not found").
    return (candidate if os.path.lexists(candidate) else None), "/".join(parts[:-1] + [stem + ".npz"])


def _read_splits(splits: Path | None) -> tuple:
    membership, inputs, warnings = {}, {}, []
    if splits is None:
        return membership, inputs, ["no --splits folder: the clips get no train/val/test split"]
    for split in ("train", "val", "test"):
        path = splits / f"{split}.txt"
        if not os.path.lexists(path):
            warnings.append(f"no {split}.txt in {splits}: its clips get no split")
            continue
        try:
            text = read_text_file(path)
        except OSError as error:
            raise MotionkitError(f"cannot read the split list {path}: {error.strerror or error}") from None
        for line in text.split():
            membership.setdefault(line.strip(), split)
        inputs[f"splits/{split}.txt"] = sha256_file(path)
    return membership, inputs, warnings


def _row_sequences(row: IndexRow, dirs: dict, membership: dict, mirror: bool) -> list:
    path, relative = resolve_source(row.source_path, amass=dirs["amass"], humanact12=dirs["humanact12"])
    text = dirs["texts"] / f"{row.name}.txt"
    mirror_text = dirs["texts"] / f"{mirror_name(row.name)}.txt"
    error = None if path is not None else (
        f"index.csv line {row.line} ({row.name}): source {row.source_path} not found "
        f"(looked for {relative} under {dirs['humanact12'] if row.is_humanact12 else dirs['amass']})")
    sequences = []
    for is_mirror in (False, True) if mirror else (False,):
        name = mirror_name(row.name) if is_mirror else row.name
        sequences.append(Clip(
            seq_id=name, input_path=str(path or ""), input_name=relative, split=membership.get(name, ""),
            extra={"row": row, "mirror": is_mirror, "text": str(text), "mirror_text": str(mirror_text)},
            error=error))
    return sequences


def _record_inputs(options: HumanML3DOptions, rows: list, models: SmplhModels, inputs: dict) -> None:
    inputs["index.csv"] = sha256_file(options.index)
    for gender in ("male", "female", "neutral"):
        path = models.path(gender)
        if path is not None:
            inputs[f"body_models/{path.relative_to(models.folder).as_posix()}"] = sha256_file(path)
    for row in rows:
        for name in (row.name, mirror_name(row.name)):
            text = Path(options.texts) / f"{name}.txt"
            if text.is_file():
                inputs[f"texts/{name}.txt"] = sha256_file(text)


def scan(root: Path, options: HumanML3DOptions) -> DatasetScan:
    """Scan an AMASS root and HumanML3D's ``index.csv``: one clip per row (+ its mirror)."""
    dirs = {"amass": Path(root), "humanact12": Path(options.humanact12) if options.humanact12 else None,
            "texts": Path(options.texts)}
    for label, folder in (("texts", dirs["texts"]), ("body models", Path(options.body_models))):
        if not folder.is_dir():
            raise MotionkitError(f"the {label} folder {folder} does not exist")
    if options.hands not in ("humanml3d", "fixed"):
        raise MotionkitError(f"hands must be 'humanml3d' or 'fixed', got {options.hands!r}")
    rows = read_index_csv(options.index)
    membership, inputs, warnings = _read_splits(Path(options.splits) if options.splits else None)
    models = SmplhModels(options.body_models)
    _record_inputs(options, rows, models, inputs)
    clips = [clip for row in rows for clip in _row_sequences(row, dirs, membership, options.mirror)]
    recorded = {"fix_downsampling": options.fix_downsampling, "fix_gender": options.fix_gender,
                "hands": options.hands, "mirror": options.mirror, "raw_joints": options.raw_joints,
                "resample": "stride", "statistics": "all clips (cal_mean_variance)"}
    loader = HumanML3DLoader(models, options.fix_downsampling, options.fix_gender, options.raw_joints,
                             options.hands, options.hand_features)
    folders = tuple(p for p in (dirs["amass"], dirs["humanact12"], dirs["texts"], Path(options.body_models)) if p)
    layout = {"joints": "(T, 52, 3) float32 SMPL-H joints at 20 FPS, the reference's joints/ (--raw-joints)"} \
        if options.raw_joints else {}
    if options.hand_features:
        from .hands import HANDS_LAYOUT, HANDS_OPTIONS

        recorded.update(HANDS_OPTIONS)  # only then: older folders keep their resume fingerprint
        layout.update(HANDS_LAYOUT)
    return DatasetScan(clips=clips, tracks={}, loader=loader, options=recorded, inputs=inputs,
                       input_folders=folders, warnings=warnings, layout=layout, statistics_split="all")


DATASET = Dataset(name="humanml3d", options=HumanML3DOptions, scan=scan)


def humanml3d_conversion(amass, out, **options) -> Conversion:
    """Scan an AMASS root + HumanML3D's index and describe the build (keywords: :class:`HumanML3DOptions`)."""
    return DATASET.conversion(amass, out, **options)


def streamed_mean_std(paths):
    """``cal_mean_variance``'s Mean/Std over ``.npy`` files, one file in memory at a time.

    Same rule as :func:`motionkit.features.mean_std` (files with NaN left
    out, each channel group's Std replaced by its mean), accumulated in
    float64 about the first file's mean (no cancellation), returned as float32.
    """
    from ..features.layout import HML263_LAYOUT
    from ..io import load_npy

    count, shift, total, squares = 0, None, None, None
    for path in paths:
        data = load_npy(path)
        if data.ndim != 2 or data.shape[1] != 263:
            raise MotionkitError(f"{path}: expected (T, 263) features, got {data.shape}")
        if np.isnan(data).any():
            continue
        data = data.astype(np.float64)
        if shift is None:
            shift = data.mean(axis=0)
            total, squares = np.zeros(263), np.zeros(263)
        centred = data - shift
        total += centred.sum(axis=0)
        squares += np.einsum("ij,ij->j", centred, centred)
        count += len(data)
    if count == 0:
        raise MotionkitError("no feature file without NaN for the statistics")
    mean_centred = total / count
    std = np.sqrt(np.maximum(squares / count - mean_centred**2, 0.0))
    for group in HML263_LAYOUT.values():
        std[group] = std[group].mean()
    return (shift + mean_centred).astype(np.float32), std.astype(np.float32)
