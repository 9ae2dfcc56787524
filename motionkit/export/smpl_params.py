"""SMPL parameter files in and out: the AIST++ pickle layout, BEAT2 / AMASS ``.npz``, a fit's ``.npz``.

Written files are plain dicts of float64 arrays (``smpl_poses`` (T, 72),
``smpl_trans`` (T, 3), ``smpl_scaling`` (1,), plus ``betas`` and ``fps`` in
the ``.npz``), so that motionkit's restricted unpickler, ``np.load(...,
allow_pickle=False)`` and ``motionkit convert aist++`` read them back.
Writes are atomic (temporary file + rename).
"""

from __future__ import annotations

import io
import os
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..body.safe_pickle import safe_load_pickle
from ..exceptions import MotionkitError
from ..io import atomic_write, load_npz

__all__ = ["SmplParams", "load_smpl_params", "save_smpl_params"]


@dataclass(frozen=True)
class SmplParams:
    """SMPL-family parameters of one motion.

    Attributes
    ----------
    poses : np.ndarray, shape (T, 3 J)
        Axis-angle (radians), J = 24 (SMPL), 52 (SMPL-H) or 55 (SMPL-X).
    translation : np.ndarray, shape (T, 3)
        ``transl`` in metres (AIST++: ``smpl_trans / smpl_scaling``).
    betas : np.ndarray, shape (B,)
    fps : float or None
        Frame rate when the file records it.
    """

    poses: np.ndarray
    translation: np.ndarray
    betas: np.ndarray
    fps: float | None = None


def save_smpl_params(path, params: SmplParams) -> None:
    """Write ``.pkl`` (AIST++ layout) or ``.npz`` (the same keys + ``betas``, ``fps``) atomically."""
    path = Path(path)
    arrays = {
        "smpl_poses": np.asarray(params.poses, dtype=np.float64),
        "smpl_trans": np.asarray(params.translation, dtype=np.float64),
        "smpl_scaling": np.ones(1),
    }
    if path.suffix == ".pkl":
        payload = pickle.dumps(arrays, protocol=4)
        atomic_write(path, lambda handle: handle.write(payload))
    elif path.suffix == ".npz":
        extra = {"betas": np.asarray(params.betas, dtype=np.float64),
                 "fps": np.array([np.nan if params.fps is None else params.fps])}
        buffer = io.BytesIO()
        np.savez(buffer, **arrays, **extra)
        atomic_write(path, lambda handle: handle.write(buffer.getvalue()))
    else:
        raise MotionkitError(f"{path}: SMPL parameters are written as .pkl (AIST++) or .npz")


#: Largest accepted axis-angle component (radians): real rotations are within a few turns;
#: 1e30 "radians" are finite but their sine and cosine are noise, and their meshes NaN.
MAX_ABS_ANGLE = 1e4
#: The members a parameter file is read for (other members, e.g. a string ``gender``, are not read).
_KNOWN_KEYS = ("smpl_poses", "smpl_trans", "smpl_scaling", "fps", "betas", "poses", "trans",
               "mocap_frame_rate", "mocap_framerate")


def _recorded_fps(path: Path, value, name: str):
    """A recorded frame rate: None when absent or NaN (our files' "not recorded"), else a positive number."""
    if value is None:
        return None
    rate = np.asarray(value, dtype=np.float64).reshape(-1)
    if rate.size != 1:
        raise MotionkitError(f"{path}: {name} must be one number, got shape {np.shape(value)}")
    if np.isnan(rate[0]):
        return None
    if not (np.isfinite(rate[0]) and rate[0] > 0):
        raise MotionkitError(f"{path}: {name} is {rate[0]:g}; a frame rate must be a positive number")
    return float(rate[0])


def _from_mapping(path: Path, data, keys) -> SmplParams:
    if {"smpl_poses", "smpl_trans"} <= keys:  # AIST++ layout (and ours)
        scaling = np.asarray(data.get("smpl_scaling", [1.0]), dtype=np.float64).reshape(-1)
        if scaling.size < 1 or not (np.isfinite(scaling[0]) and scaling[0] > 0):
            raise MotionkitError(f"{path}: smpl_scaling must be a positive number, got {scaling[:1]}")
        poses, trans = data["smpl_poses"], np.asarray(data["smpl_trans"], dtype=np.float64) / scaling[0]
        fps = _recorded_fps(path, data["fps"], "fps") if "fps" in keys else 60.0  # AIST++ is 60 FPS
        betas = data.get("betas", np.zeros(0))
    elif {"poses", "trans"} <= keys:  # BEAT2 / AMASS
        poses, trans, betas = data["poses"], data["trans"], data.get("betas", np.zeros(0))
        name = next((key for key in ("mocap_frame_rate", "mocap_framerate") if key in data), "mocap_frame_rate")
        fps = _recorded_fps(path, data.get(name), name)
    else:
        raise MotionkitError(
            f"{path}: expected SMPL parameters (smpl_poses, smpl_trans[, smpl_scaling]) or (poses, trans[, betas]), "
            f"found keys {sorted(map(str, keys))}"
        )
    poses = np.asarray(poses, dtype=np.float64)
    trans = np.asarray(trans, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] % 3 or poses.shape[1] == 0 or trans.shape != (len(poses), 3):
        raise MotionkitError(f"{path}: poses {poses.shape} and translation {trans.shape} do not fit (T, 3J), (T, 3)")
    if len(poses) == 0:
        raise MotionkitError(f"{path}: no frames (poses {poses.shape})")
    if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(trans))):
        raise MotionkitError(f"{path}: poses or translation contain NaN or inf")
    _check_magnitudes(path, poses, trans)
    return SmplParams(poses, trans, np.asarray(betas, dtype=np.float64).reshape(-1), fps)


def _check_magnitudes(path: Path, poses: np.ndarray, trans: np.ndarray) -> None:
    from ..features.bounds import MAX_ABS_POSITION

    largest_angle, largest_position = float(np.max(np.abs(poses))), float(np.max(np.abs(trans)))
    if largest_angle > MAX_ABS_ANGLE:
        raise MotionkitError(f"{path}: poses have components up to {largest_angle:.3g}; expected axis-angle "
                             f"rotations in radians (|x| <= {MAX_ABS_ANGLE:g})")
    if largest_position > MAX_ABS_POSITION:
        raise MotionkitError(f"{path}: translation has coordinates up to {largest_position:.3g}; expected metres "
                             f"(|x| <= {MAX_ABS_POSITION:g})")


def load_smpl_params(path) -> SmplParams:
    """Read SMPL parameters from an AIST++ ``.pkl``, a BEAT2/AMASS ``.npz`` or a fit's ``.npz``.

    ``.npz`` files go through :func:`motionkit.io.load_npz` (headers, frame and
    byte limits checked before any member is decompressed), pickles through the
    restricted unpickler.  A recorded frame rate must be a positive number
    (``NaN``, what :func:`save_smpl_params` writes for "unknown", reads as None).

    Raises
    ------
    motionkit.MotionkitError
        Missing, unreadable, unsafe or special file, no frames, NaN / huge
        values, a frame rate that is not positive, or unknown keys (the
        message names the file and the keys expected).
    """
    path = Path(path)
    if not os.path.lexists(path):  # anything else is named by the reader (a FIFO is not "not found")
        raise MotionkitError(f"SMPL parameter file not found: {path}")
    try:
        if path.suffix == ".npz":
            with load_npz(path) as archive:
                keys = set(archive.files)
                data = {name: archive[name] for name in _KNOWN_KEYS if name in keys}
        else:
            data = safe_load_pickle(path)
            keys = set(data) if isinstance(data, dict) else set()
    except MotionkitError:
        raise
    except Exception as error:  # corrupt files, permission denied: one clear message
        raise MotionkitError(f"cannot read SMPL parameters from {path}: {error}") from error
    if not isinstance(data, dict):
        raise MotionkitError(f"{path}: expected a dict of arrays, got {type(data).__name__}")
    return _from_mapping(path, data, keys)
