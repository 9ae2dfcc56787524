"""Frame-rate conversion of SMPL parameters: slerp of every joint's local rotation, linear translation.

Resampling *joints* linearly and fitting afterwards (what ``motionkit fit smpl``
did for its 60 FPS AIST++ output) asks the fit for bodies that do not exist:
between two frames of a fast turn the straight-line joints shorten every
bone (a 45-degree step shortens it by 8 % at the midpoint), so a real 20 FPS
break dance came back 66 mm off.  Fitting at the input's rate and
interpolating the fitted rotations instead keeps every output frame a body,
and the frames that coincide with input frames exact.

The time grid is :func:`motionkit.features.resample`'s (``method="linear"``):
output frame ``i`` sits at ``i / dst_fps`` seconds; ``20 -> 60`` FPS gives
``3 (T - 1) + 1`` frames whose every third one is an input frame.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..exceptions import ParameterError
from ..features.resample import resample

__all__ = ["resample_smpl_params"]


def resample_smpl_params(poses, translation, src_fps: float, dst_fps: float):
    """SMPL poses and translation at another frame rate.

    Parameters
    ----------
    poses : array_like, shape (T, 3 * J)
        Axis-angle poses (radians), e.g. ``(T, 72)``.
    translation : array_like, shape (T, 3)
        Metres.
    src_fps, dst_fps : float
        Frame rates of the input and of the output.

    Returns
    -------
    poses : np.ndarray, shape (T', 3 * J), float64
        Each joint's local rotation slerped (the shorter arc) between the two
        input frames around each output time; a frame at an input time is
        that frame.
    translation : np.ndarray, shape (T', 3), float64
        Linearly interpolated.

    >>> poses = np.zeros((2, 72)); poses[1, 1] = np.pi / 2  # the root turns a quarter about y
    >>> out, _ = resample_smpl_params(poses, np.zeros((2, 3)), 20, 60)
    >>> np.round(out[:, 1] / np.pi, 6).tolist()
    [0.0, 0.166667, 0.333333, 0.5]
    """
    poses = np.asarray(poses, dtype=np.float64)
    translation = np.asarray(translation, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] % 3 or not len(poses):
        raise ParameterError(f"poses must have shape (T, 3 * J), got {poses.shape}")
    if translation.shape != (len(poses), 3):
        raise ParameterError(f"translation must have shape ({len(poses)}, 3), got {translation.shape}")
    # The fractional input frame of every output frame, on resample's own time grid.
    where = resample(np.arange(len(poses), dtype=np.float64)[:, None], src_fps, dst_fps, method="linear")[:, 0]
    before = np.clip(np.floor(where).astype(np.int64), 0, len(poses) - 1)
    after = np.minimum(before + 1, len(poses) - 1)
    weight = np.repeat(where - before, poses.shape[1] // 3)
    rotvecs = poses.reshape(len(poses), -1, 3)
    first = Rotation.from_rotvec(rotvecs[before].reshape(-1, 3))
    turn = (first.inv() * Rotation.from_rotvec(rotvecs[after].reshape(-1, 3))).as_rotvec()
    slerped = (first * Rotation.from_rotvec(turn * weight[:, None])).as_rotvec()
    # Exactly the input on input frames (no rotation-vector round trip), and zero stays zero.
    on_input = np.repeat(where == before, poses.shape[1] // 3)
    slerped[on_input] = rotvecs[before].reshape(-1, 3)[on_input]
    moved = translation[before] + (translation[after] - translation[before]) * (where - before)[:, None]
    return slerped.reshape(len(where), poses.shape[1]), moved
