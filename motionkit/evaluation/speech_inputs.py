"""Reading the inputs of the co-speech evaluation: predictions, BEAT2 ground truth, audio, labels.

Predictions (``pred_dir``), one file per clip, named by the BEAT2 clip id
(``2_scott_0_1_1.npz``; anything after the first dot is ignored):

- ``{id}.npz`` -- SMPL-X parameters as BEAT2 and EMAGE write them
  (``poses`` (T, 165) axis-angle, optional ``betas``, ``expressions`` (T, 100),
  ``trans``, ``mocap_frame_rate`` = 30): every metric;
- ``{id}.npy`` -- joint positions ``(T, J, 3)`` / ``(T, 3 J)`` (J >= 22, the
  first 22 being the SMPL-X body joints) or HumanML3D features ``(T, 263)``
  (decoded to 22 joints), at ``fps`` (20 for HumanML3D-style models), resampled
  to 30 FPS by time-aligned linear interpolation: the position metrics (BC,
  L1div, SRGR) only.

Ground truth (``gt_dir``):

- a BEAT2 language folder (``smplxflame_30/{id}.npz``, ``wave16k/{id}.wav``,
  ``train_test_split.csv`` with ``id,type``, optional ``sem/{id}.txt``);
- or a folder written by ``motionkit convert beat`` (``new_joints/{id}.npy`` at
  20 FPS, resampled to 30, and the split lists ``test.txt`` ...): positions of
  22 joints, no rotations (no FGD, no face metrics) and no audio (give ``audio_dir``).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..features.resample import resample
from ..folder_layout import HML_FPS, JOINTS_DIR, full_list
from ..io import InputFileError, load_npy, load_npz, read_regular_file
from ..util import valid_finite
from .speech_protocol import SPEECH_FPS

__all__ = ["SpeechMotion", "prediction_files", "read_prediction", "gt_layout", "split_clips", "read_gt",
           "find_audio", "semantic_weights", "read_mean_velocity"]

SMPLX_POSE_COLUMNS = 165
_MOTION_DIR = "smplxflame_30"


@dataclass
class SpeechMotion:
    """One clip at 30 FPS: SMPL-X parameters, or joint positions only.

    ``poses`` (T, 165), ``betas`` (B,), ``expressions`` (T, E), ``trans`` (T, 3)
    for SMPL-X inputs; ``joints`` (T, J, 3) metres for joint inputs.
    """

    source: str
    frames: int
    poses: np.ndarray | None = None
    betas: np.ndarray | None = None
    expressions: np.ndarray | None = None
    trans: np.ndarray | None = None
    joints: np.ndarray | None = None

    @property
    def kind(self) -> str:
        return "smplx" if self.poses is not None else "joints"

    def cut(self, frames: int) -> "SpeechMotion":
        """The first ``frames`` frames (the protocol cuts prediction and ground truth to the shorter)."""
        def head(array):
            return None if array is None else array[:frames]
        return SpeechMotion(self.source, min(frames, self.frames), head(self.poses), self.betas,
                            head(self.expressions), head(self.trans), head(self.joints))


def _clip_id(path: Path) -> str:
    return path.name.split(".", 1)[0]


def prediction_files(pred_dir) -> dict:
    """Clip id -> prediction file (``.npz`` or ``.npy``) of a folder, sorted by id."""
    root = Path(pred_dir)
    if not root.is_dir():
        raise ParameterError(f"prediction folder not found: {root}")
    files = {}
    for path in sorted(root.glob("*.np[yz]")):
        clip = _clip_id(path)
        if clip in files:
            raise ParameterError(f"two predictions are named {clip!r} in {root}: {files[clip].name}, {path.name}")
        files[clip] = path
    if not files:
        raise ParameterError(f"no .npz / .npy predictions in {root}")
    return files


def _array(archive, key: str, source: str, ndim=None) -> np.ndarray:
    try:
        array = np.asarray(archive[key], dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ParameterError(f"{source}: {key} is not numeric ({error})") from None
    if ndim is not None and array.ndim != ndim:
        raise ParameterError(f"{source}: {key} must be {ndim}-d, got shape {array.shape}")
    valid_finite(array, f"{source}: {key}")
    return array


def read_smplx(path) -> SpeechMotion:
    """A BEAT2 / EMAGE ``.npz`` of SMPL-X parameters at 30 FPS (checked reader, no pickles)."""
    source = str(path)
    try:
        archive = load_npz(path)
    except OSError as error:
        raise ParameterError(f"{source}: cannot read ({error.strerror or error})") from None
    with archive:
        if "poses" not in archive:
            raise ParameterError(f"{source}: no 'poses' array (has {', '.join(sorted(archive.files))})")
        poses = _array(archive, "poses", source)
        poses = poses.reshape(len(poses), -1) if poses.ndim == 3 else poses
        if poses.ndim != 2 or poses.shape[1] != SMPLX_POSE_COLUMNS or len(poses) < 2:
            raise ParameterError(f"{source}: poses must have shape (T >= 2, 165) (55 SMPL-X joints), "
                                 f"got {poses.shape}")
        fps = float(_array(archive, "mocap_frame_rate", source).reshape(-1)[0]) \
            if "mocap_frame_rate" in archive else SPEECH_FPS
        if fps != SPEECH_FPS:
            raise ParameterError(f"{source}: mocap_frame_rate is {fps:g}; BEAT2 metrics are at 30 FPS "
                                 "(write 30-FPS SMPL-X parameters)")
        optional = {key: _array(archive, key, source) for key in ("betas", "expressions", "trans") if key in archive}
    for key in ("expressions", "trans"):
        if key in optional and (optional[key].ndim != 2 or len(optional[key]) != len(poses)):
            raise ParameterError(f"{source}: {key} must have one row per frame ({len(poses)}), "
                                 f"got {optional[key].shape}")
    betas = optional.get("betas")
    return SpeechMotion(source, len(poses), poses, None if betas is None else betas.reshape(-1),
                        optional.get("expressions"), optional.get("trans"))


def _joints_of(array: np.ndarray, source: str) -> np.ndarray:
    if array.ndim == 2 and array.shape[1] == 263:
        from ..features import hml263_to_joints

        return np.asarray(hml263_to_joints(array.astype(np.float32)), dtype=np.float64)
    if array.ndim == 2 and array.shape[1] % 3 == 0 and array.shape[1] >= 66:
        array = array.reshape(len(array), -1, 3)
    if array.ndim != 3 or array.shape[2] != 3 or array.shape[1] < 22:
        raise ParameterError(f"{source}: expected joints (T, J >= 22, 3), flat joints (T, 3 J) or HumanML3D "
                             f"features (T, 263), got shape {array.shape}")
    return array.astype(np.float64)


def read_joints(path, *, fps: float) -> SpeechMotion:
    """A ``.npy`` of joint positions or 263-d features at ``fps``, as 30-FPS joints."""
    source = str(path)
    try:
        array = load_npy(path)
    except InputFileError:
        raise
    except (OSError, ValueError) as error:
        raise ParameterError(f"{source}: not a readable .npy array ({error})") from None
    if array.dtype.kind not in "iuf":
        raise ParameterError(f"{source}: expected a real numeric array, got dtype {array.dtype}")
    valid_finite(array, source)
    joints = _joints_of(array, source)
    if len(joints) < 2:
        raise ParameterError(f"{source}: a clip needs at least 2 frames, got {len(joints)}")
    if fps != SPEECH_FPS:
        joints = resample(joints, fps, SPEECH_FPS, method="linear")
    return SpeechMotion(source, len(joints), joints=joints)


def read_prediction(path, *, fps: float) -> SpeechMotion:
    """A prediction file: ``.npz`` SMPL-X parameters (30 FPS) or ``.npy`` joints / features at ``fps``."""
    return read_smplx(path) if Path(path).suffix == ".npz" else read_joints(path, fps=fps)


def gt_layout(gt_dir) -> str:
    """``"beat2"`` (a BEAT2 language folder) or ``"converted"`` (a ``motionkit convert beat`` folder)."""
    root = Path(gt_dir)
    if (root / _MOTION_DIR).is_dir():
        return "beat2"
    if (root / JOINTS_DIR).is_dir():
        return "converted"
    raise ParameterError(f"{root}: not a BEAT2 folder ({_MOTION_DIR}/) nor a converted one ({JOINTS_DIR}/)")


def _text(path) -> str:
    """A small text file through the checked reader (regular files only, size-limited)."""
    try:
        return read_regular_file(path).decode("utf-8")
    except UnicodeDecodeError as error:
        raise ParameterError(f"{path}: not UTF-8 text ({error})") from None


def _split_table(root: Path) -> dict:
    path = root / "train_test_split.csv"
    if not path.is_file():
        raise ParameterError(f"{path} not found: the BEAT2 split table (id,type) says which clips are test clips")
    rows = csv.DictReader(_text(path).splitlines())
    return {(row.get("id") or "").strip(): (row.get("type") or "").strip() for row in rows}


def split_clips(gt_dir, split: str = "test") -> list:
    """Clip ids of ``split`` (``"test"``, ``"val"``, several joined by ``+``, or ``"all"``), in list order.

    A converted folder's whole sequences (``full_{split}.txt``; ``{split}.txt``
    lists the training slices there), or ``{split}.txt`` where there is no
    ``full_`` list, as ``mcm eval aist`` reads them.
    """
    root = Path(gt_dir)
    names = split.split("+")
    if gt_layout(root) == "beat2":
        table = _split_table(root)
        clips = [clip for clip, kind in table.items() if clip and (split == "all" or kind in names)]
    else:
        clips = []
        for name in names:
            # The whole sequences: a converted folder's {name}.txt lists the training slices.
            path = root / full_list(name)
            if not path.is_file():
                path = root / f"{name}.txt"
            if not path.is_file():
                raise ParameterError(f"split list not found: {path}")
            clips += [line.strip() for line in _text(path).splitlines() if line.strip()]
    if not clips:
        raise ParameterError(f"{root}: the split {split!r} lists no clips")
    return list(dict.fromkeys(clips))


def read_gt(gt_dir, clip: str) -> SpeechMotion:
    """The ground truth of ``clip``: SMPL-X parameters (BEAT2 folder) or 30-FPS joints (converted folder)."""
    root = Path(gt_dir)
    if gt_layout(root) == "beat2":
        path = root / _MOTION_DIR / f"{clip}.npz"
        if not path.is_file():
            raise ParameterError(f"no ground truth for {clip!r}: {path} not found")
        return read_smplx(path)
    path = root / JOINTS_DIR / f"{clip}.npy"
    if not path.is_file():
        raise ParameterError(f"no ground truth for {clip!r}: {path} not found")
    return read_joints(path, fps=HML_FPS)


def find_audio(clip: str, *, audio_dir=None, gt_dir=None) -> Path:
    """The speech of ``clip``: ``audio_dir/{id}.wav``, else the BEAT2 folder's ``wave16k/{id}.wav``."""
    candidates = []
    if audio_dir is not None:
        candidates.append(Path(audio_dir) / f"{clip}.wav")
    if gt_dir is not None:
        candidates.append(Path(gt_dir) / "wave16k" / f"{clip}.wav")
    for path in candidates:
        if path.is_file():
            return path
    raise ParameterError(f"no speech for {clip!r} (looked for {', '.join(map(str, candidates)) or 'nothing'})")


def semantic_weights(path, frames: int, *, fps: float = SPEECH_FPS) -> np.ndarray:
    """Per-frame semantic relevance of a BEAT ``sem`` file (BEAT's loader, ``time_offset`` 0).

    The file is tab-separated ``name, start_time, end_time, duration, score,
    keywords``; frame ``i`` (at ``i / fps`` s) gets the score of the first
    labelled interval with ``start <= i / fps <= end``, else 0.
    """
    times = np.arange(frames) / fps
    weights = np.zeros(frames)
    assigned = np.zeros(frames, dtype=bool)
    try:
        rows = list(csv.reader(_text(path).splitlines(), delimiter="\t"))
        intervals = [(float(row[1]), float(row[2]), float(row[4])) for row in rows if len(row) >= 5]
    except (OSError, ValueError, UnicodeDecodeError) as error:
        raise ParameterError(f"{path}: not a BEAT semantic label file ({error})") from None
    for start, end, score in intervals:  # over labelled intervals, not frames
        inside = ~assigned & (times >= start) & (times <= end)
        weights[inside] = score
        assigned |= inside
    valid_finite(weights, str(path))
    return weights


def read_mean_velocity(path) -> np.ndarray:
    """The dataset's mean joint speed per SMPL-X joint (``mean_vel_smplxflame_30.npy``, shape (55,))."""
    try:
        array = load_npy(path)
    except InputFileError:
        raise
    except (OSError, ValueError) as error:
        raise ParameterError(f"{path}: not a readable .npy array ({error})") from None
    array = np.asarray(array, dtype=np.float64).reshape(-1) if array.dtype.kind in "iuf" else None
    if array is None or array.size < 22 or not np.all(np.isfinite(array)) or np.any(array <= 0):
        raise ParameterError(f"{path}: expected positive mean joint speeds, one per SMPL-X joint (55,)")
    return array
