"""What a picture draws: joints, foot contacts, a caption, optional overlay points.

A file holds HumanML3D features ``(T, 263)`` or joints ``(T, 22|24, 3)`` /
``(T, 66|72)`` (detected by shape, like ``motionkit eval --input auto``), or
another skeleton's (:mod:`motionkit.skeleton_spec`): body + hands features
``(T, 623)`` or joints ``(T, 52, 3)`` (fingers drawn), KIT-ML features
``(T, 251)`` or joints ``(T, 21, 3)`` (millimetres, drawn in metres).  Foot
contacts come from the features' contact channels when the file has them,
otherwise they are computed from the joints with HumanML3D's rule
(:func:`motionkit.features.foot_contacts`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

import numpy as np

from ..exceptions import ParameterError
from ..features.layout import FOOT_CONTACTS, HML263_DIM
from ..skeleton_spec import BODY_HANDS52, HML22, KIT21, SkeletonSpec

__all__ = ["MotionToDraw", "motion_from_array", "load_motion", "caption_of", "read_keypoints"]

InputKind = Literal["auto", "hml263", "joints"]
#: HumanML3D's contact threshold (m^2 per frame) is defined at 20 FPS.
_CONTACT_THRESHOLD_20FPS = 0.002
#: Frame rates a picture is drawn at (a video of 1e-300 FPS is no video).
_MIN_FPS, _MAX_FPS = 1e-3, 1e5


@dataclass(frozen=True)
class MotionToDraw:
    """One motion ready to draw.

    Attributes
    ----------
    joints : np.ndarray, shape (T, J, 3)
        Metres, y-up, SMPL order (J >= 22).
    contacts : np.ndarray of bool, shape (T, 4)
        Left ankle, left toe, right ankle, right toe in contact with the floor.
    title : str
        Caption drawn above the panel.
    overlay : np.ndarray, shape (T, K, 3), optional
        Extra points (e.g. triangulated keypoints, metres, y-up), NaN allowed.
    spec : SkeletonSpec
        Whose kinematic chains are drawn (HumanML3D's 5 by default; the body +
        hands spec adds 10 finger chains) and whose joints the contacts mark.
    """

    joints: np.ndarray
    contacts: np.ndarray
    title: str = ""
    overlay: Optional[np.ndarray] = None
    spec: SkeletonSpec = HML22


#: Skeletons recognised by the channel count of a feature file / the joint count of a joint file.
_FEATURE_SPECS = {spec.dim: spec for spec in (BODY_HANDS52, KIT21)}
_JOINT_SPECS = {52: BODY_HANDS52, 21: KIT21}


def _other_skeleton(array: np.ndarray, kind: str):
    """(joints in metres, contacts or None, spec) of a body + hands / KIT-ML file, or None."""
    from ..features import features_to_joints

    if array.ndim == 2 and array.shape[1] in _FEATURE_SPECS and kind != "joints":
        spec = _FEATURE_SPECS[array.shape[1]]
        joints = np.asarray(features_to_joints(array.astype(np.float32), spec), dtype=np.float64)
        contacts = np.asarray(array[:, -4:]) > 0.5
        return joints * spec.metres_per_unit, contacts, spec
    if array.ndim == 3 and array.shape[1] in _JOINT_SPECS and array.shape[2] == 3 and kind != "hml263":
        spec = _JOINT_SPECS[array.shape[1]]
        return array.astype(np.float64) * spec.metres_per_unit, None, spec
    return None


def _joints_of(array: np.ndarray, kind: str, source: str) -> tuple:
    is_263 = array.ndim == 2 and array.shape[1] == HML263_DIM
    is_joints = array.ndim == 3 and array.shape[1] in (22, 24) and array.shape[2] == 3
    is_flat = array.ndim == 2 and array.shape[1] in (66, 72)
    if kind not in ("auto", "hml263", "joints"):
        raise ParameterError(f"input kind must be 'auto', 'hml263' or 'joints', got {kind!r}")
    if is_263 and kind != "joints":
        from ..features import hml263_to_joints

        contacts = np.asarray(array[:, FOOT_CONTACTS]) > 0.5
        return np.asarray(hml263_to_joints(array.astype(np.float32)), dtype=np.float64), contacts, HML22
    if (is_joints or is_flat) and kind != "hml263":
        return array.reshape(array.shape[0], -1, 3).astype(np.float64), None, HML22
    other = _other_skeleton(array, kind)
    if other is not None:
        return other
    raise ParameterError(
        f"{source}: cannot draw shape {array.shape} as {kind}; expected HumanML3D features (T, 263), "
        "joints (T, 22|24, 3) or flat joints (T, 66|72), body + hands (T, 623) / (T, 52, 3), "
        "KIT-ML (T, 251) / (T, 21, 3)"
    )


def computed_contacts(joints: np.ndarray, fps: float, spec: SkeletonSpec = HML22) -> np.ndarray:
    """HumanML3D foot contacts ``(T, 4)`` of joints (metres) at ``fps`` (last frame repeats the one before)."""
    from ..features import foot_contacts

    threshold = _CONTACT_THRESHOLD_20FPS * (20.0 / fps) ** 2  # same speed limit at any rate
    contacts = foot_contacts(joints, threshold=threshold, spec=spec) > 0.5
    return np.concatenate([contacts, contacts[-1:]], axis=0)


def motion_from_array(
    array, *, fps: float = 20.0, kind: InputKind = "auto", title: str = "", overlay=None, source: str = "array"
) -> MotionToDraw:
    """A :class:`MotionToDraw` from features or joints (see the module docstring)."""
    from ..features.bounds import valid_position_range
    from ..util import valid_fps

    fps = valid_fps(fps)
    if not _MIN_FPS <= fps <= _MAX_FPS:  # (20 / 1e-300) ** 2 overflows the contact threshold
        raise ParameterError(f"fps must be between {_MIN_FPS:g} and {_MAX_FPS:g} to draw a motion, got {fps!r}")
    array = np.asarray(array)
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise ParameterError(f"{source}: expected a numeric array, got dtype {array.dtype}")
    if array.ndim >= 1 and array.shape[0] < 2:
        raise ParameterError(f"{source}: a motion to draw needs at least 2 frames, got shape {array.shape}")
    if array.dtype.kind == "f" and not np.all(np.isfinite(array)):
        raise ParameterError(f"{source}: contains NaN or inf values")
    joints, contacts, spec = _joints_of(array, kind, source)
    if not np.all(np.isfinite(joints)):
        raise ParameterError(f"{source}: contains NaN or inf joint positions")
    valid_position_range(joints, source)  # 1e30 m is finite, but no picture
    if contacts is None:
        contacts = computed_contacts(joints, fps, spec)
    overlay = None if overlay is None else valid_overlay(overlay)
    return MotionToDraw(joints=joints, contacts=contacts, title=title, overlay=overlay, spec=spec)


def valid_overlay(points, source: str = "overlay points") -> np.ndarray:
    """Overlay points as float64 ``(T, K, 3)``: numeric, NaN allowed (a missed detection), no inf or huge values."""
    from ..features.bounds import valid_position_range

    points = np.asarray(points)
    if points.dtype.kind not in "biuf":
        raise ParameterError(f"{source} must be numeric, got dtype {points.dtype}")
    points = points.astype(np.float64)
    if points.ndim != 3 or points.shape[2] != 3 or points.shape[0] < 1:
        raise ParameterError(f"{source} must have shape (T, K, 3), got {points.shape}")
    if np.any(np.isinf(points)):
        raise ParameterError(f"{source} contain inf values (NaN marks a missing point)")
    valid_position_range(np.nan_to_num(points, nan=0.0), source)
    return points


def caption_of(texts_dir: Path, clip_id: str) -> str:
    """First caption of ``texts_dir/{clip_id}.txt`` (HumanML3D ``caption#tokens#start#end`` lines), or ''."""
    from ..io import read_text_file

    path = Path(texts_dir) / f"{clip_id}.txt"
    try:  # a caption is decoration: an unreadable, special or huge file gives none
        text = read_text_file(path, max_bytes=1 << 20)
    except (OSError, ParameterError):
        return ""
    for line in text.splitlines():
        caption = line.split("#", 1)[0].strip()
        if caption:
            return caption
    return ""


def load_motion(path, *, fps: float = 20.0, kind: InputKind = "auto", title: Optional[str] = None) -> MotionToDraw:
    """Read one ``.npy`` motion; a file inside a converted folder's ``new_joint_vecs/`` or
    ``new_joints/`` gets its caption from the sibling ``texts/`` folder."""
    from ..io import load_npy

    path = Path(path)
    if not path.exists():  # a special file is refused by load_npy, which says what it is
        raise ParameterError(f"motion file not found: {path}")
    try:
        array = load_npy(path)
    except (OSError, ValueError) as error:
        raise ParameterError(f"{path}: not a readable .npy array ({error})") from None
    if title is None:
        title = caption_of(path.parent.parent / "texts", path.name.split(".", 1)[0]) or path.stem
    return motion_from_array(array, fps=fps, kind=kind, title=title, source=str(path))


def read_keypoints(path, *, scale: float = 1.0) -> np.ndarray:
    """Overlay points ``(T, K, 3)`` times ``scale``: an ``.npy``, or an AIST++
    ``keypoints3d/*.pkl`` (COCO-17 in centimetres; ``keypoints3d_optim``, else ``keypoints3d``).

    AIST++ world units are ``smpl_scaling * SMPL + smpl_trans`` (cm); the converter's
    joints are ``SMPL + smpl_trans / smpl_scaling``, so ``scale = 1 / smpl_scaling``
    puts the keypoints on the converted skeleton (``0.01``: plain metres)."""
    from ..io import InputFileError, load_npy

    path = Path(path)
    try:
        if path.suffix == ".pkl":
            from ..body.safe_pickle import safe_load_pickle

            data = safe_load_pickle(path)  # a regular file, bounded: a FIFO or /dev/zero is refused
            if not isinstance(data, dict) or not ({"keypoints3d_optim", "keypoints3d"} & set(data)):
                raise ParameterError(f"{path}: expected an AIST++ keypoints3d pickle (keys keypoints3d[_optim])")
            points = data.get("keypoints3d_optim", data.get("keypoints3d"))
        else:
            points = load_npy(path)
    except (ParameterError, InputFileError):
        raise
    except OSError as error:
        raise ParameterError(f"{path}: cannot read ({error.strerror or error})") from None
    except Exception as error:  # a damaged pickle: one line
        raise ParameterError(f"{path}: not a readable keypoint file ({type(error).__name__}: {error})") from None
    return valid_overlay(np.asarray(points) * float(scale), f"{path}: overlay points")
