"""How much a clip moves: the guard that keeps a frozen pose from scoring beats.

Kinematic beats are local minima of the body's speed.  A clip that does not
move still has a speed curve -- float rounding of an interpolation (~4e-8 m at
float32), sensor noise -- and every wiggle of it is a "minimum": a frozen pose
resampled from 20 to 60 FPS scored BAS 0.93 (issue 10 #4), above real dances
(~0.25).  Beats mean nothing when the speed hardly changes, so
:func:`motionkit.features.kinematic_beats` returns none when the **range**
(max - min) of its speed curve, expressed as a mean joint speed in m/s, is below
:data:`MIN_BEAT_SPEED_RANGE`.

The threshold, 0.01 m/s (1 cm/s), is two orders of magnitude below real
dancing: the smoothed mean joint speed of the two real AIST++ fits shipped with
the test data ranges over 1.0 and 2.6 m/s, and that of the synthetic reference
fixtures over 0.56 to 2.9 m/s (``tests/test_dance_beats.py``), so every
published protocol number is unchanged.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_fps
from .bounds import finite_result, valid_motion

__all__ = ["MIN_BEAT_SPEED_RANGE", "speed_range", "is_too_still", "still_note"]

#: Smallest range (max - min) of the mean joint speed, in m/s, for which
#: kinematic beats are computed.
MIN_BEAT_SPEED_RANGE = 0.01


def curve_range_m_per_s(speed: np.ndarray, *, fps: float, per_joint_divisor: int = 1) -> float:
    """Range of a per-frame speed curve (metres per frame, summed over ``per_joint_divisor`` joints) in m/s."""
    return float(np.ptp(speed.astype(np.float64))) * float(fps) / per_joint_divisor


def speed_range(joints, *, fps: float = 60, sigma: float = 5.0) -> float:
    """Range of the smoothed mean joint speed of a clip, in m/s.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3)
        Joint positions in metres, ``T >= 2``.
    fps : float
        Frame rate of ``joints``.
    sigma : float
        Gaussian smoothing of the speed curve in frames (5: Bailando's motion
        beats); 0 for none.

    Returns
    -------
    float
        ``max(s) - min(s)`` of ``s[t] = fps * mean_j |p[t+1, j] - p[t, j]|``,
        smoothed.  0.0 for a frozen pose.
    """
    fps = valid_fps(fps)
    try:
        sigma = float(sigma)
    except (TypeError, ValueError):
        raise ParameterError(f"sigma must be a non-negative number of frames, got {sigma!r}") from None
    if not np.isfinite(sigma) or sigma < 0:
        raise ParameterError(f"sigma must be a non-negative number of frames, got {sigma!r}")
    positions = valid_motion(joints, min_frames=2).astype(np.float64)
    speed = np.mean(np.linalg.norm(np.diff(positions, axis=0), axis=2), axis=1)
    if sigma > 0:
        from scipy.ndimage import gaussian_filter

        speed = gaussian_filter(speed, sigma)
    return float(finite_result(curve_range_m_per_s(speed, fps=fps), "speed_range"))


def is_too_still(joints, *, fps: float = 60, threshold: float = MIN_BEAT_SPEED_RANGE) -> bool:
    """Whether a clip moves too little for kinematic beats to mean anything (see the module docstring)."""
    return speed_range(joints, fps=fps) < float(threshold)


def still_note(clip_ids, total: int) -> str:
    """One line for reports: which predictions are too still for BAS to mean anything."""
    shown = ", ".join(clip_ids[:5]) + (", ..." if len(clip_ids) > 5 else "")
    return (
        f"{len(clip_ids)} of {total} predictions barely move (speed range < {MIN_BEAT_SPEED_RANGE} m/s): "
        f"no kinematic beats, BAS 0 ({shown})"
    )
