"""SMPL parameter files in and out: the AIST++ pickle layout, BEAT2 / AMASS ``.npz``, a fit's ``.npz``.

Written files are plain dicts of float64 arrays (``smpl_poses`` (T, 72),
``smpl_trans`` (T, 3), ``smpl_scaling`` (1,), plus ``betas`` and ``fps`` in
the ``.npz``), so that motionkit's restricted unpickler, ``np.load(...,
allow_pickle=False)`` and ``motionkit convert aist++`` read them back.
Writes are atomic (temporary file + rename).
"""

from __future__ import annotations

import io
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..body.safe_pickle import safe_load_pickle
from ..exceptions import MotionkitError
from ..io import atomic_write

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


def _from_mapping(path: Path, data) -> SmplParams:
    keys = set(data)
    if {"smpl_poses", "smpl_trans"} <= keys:  # AIST++ layout (and ours)
        scaling = float(np.asarray(data.get("smpl_scaling", [1.0]), dtype=np.float64).reshape(-1)[0])
        poses, trans = data["smpl_poses"], np.asarray(data["smpl_trans"], dtype=np.float64) / scaling
        fps = float(np.asarray(data["fps"]).reshape(-1)[0]) if "fps" in keys else 60.0  # AIST++ is 60 FPS
        betas = data.get("betas", np.zeros(0))
    elif {"poses", "trans"} <= keys:  # BEAT2 / AMASS
        poses, trans, betas = data["poses"], data["trans"], data.get("betas", np.zeros(0))
        rate = data.get("mocap_frame_rate", data.get("mocap_framerate"))
        fps = None if rate is None else float(np.asarray(rate).reshape(-1)[0])
    else:
        raise MotionkitError(
            f"{path}: expected SMPL parameters (smpl_poses, smpl_trans[, smpl_scaling]) or (poses, trans[, betas]), "
            f"found keys {sorted(map(str, keys))}"
        )
    poses = np.asarray(poses, dtype=np.float64)
    trans = np.asarray(trans, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] % 3 or trans.shape != (len(poses), 3):
        raise MotionkitError(f"{path}: poses {poses.shape} and translation {trans.shape} do not fit (T, 3J), (T, 3)")
    if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(trans))):
        raise MotionkitError(f"{path}: poses or translation contain NaN or inf")
    fps = None if fps is None or not np.isfinite(fps) else fps
    return SmplParams(poses, trans, np.asarray(betas, dtype=np.float64).reshape(-1), fps)


def load_smpl_params(path) -> SmplParams:
    """Read SMPL parameters from an AIST++ ``.pkl``, a BEAT2/AMASS ``.npz`` or a fit's ``.npz``.

    Raises
    ------
    motionkit.MotionkitError
        Missing, unreadable or unsafe file, or unknown keys (the message
        names the file and the keys expected).
    """
    path = Path(path)
    if not path.is_file():
        raise MotionkitError(f"SMPL parameter file not found: {path}")
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as archive:
                data = {name: archive[name] for name in archive.files}
        else:
            data = safe_load_pickle(path)
    except MotionkitError:
        raise
    except Exception as error:  # corrupt or object-array files: one clear message
        raise MotionkitError(f"cannot read SMPL parameters from {path}: {error}") from error
    if not isinstance(data, dict):
        raise MotionkitError(f"{path}: expected a dict of arrays, got {type(data).__name__}")
    return _from_mapping(path, data)
