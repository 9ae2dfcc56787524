"""Physical foot contact score (PFC) of EDGE (``eval/eval_pfc.py``).

PFC penalises feet that slide while the root accelerates: per frame, the
smaller horizontal displacement of each foot (ankle or toe, whichever moves
less), left times right, times the root acceleration normalised by its maximum
over the clip; averaged over frames.  Lower is better.

EDGE computes it on 5-second clips at **30 FPS, z-up**, and reports
``10^4 x`` the mean over clips; :func:`pfc` returns the per-clip value already
multiplied by ``10^4``, so the mean of :func:`pfc` over clips is EDGE's
number.  The score depends on the frame rate (foot displacements are per frame,
accelerations per second squared) and on the up axis: values are comparable
only at equal ``fps``; state both with any number.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..exceptions import ParameterError
from ..features.bounds import finite_result, valid_motion
from ..util import valid_fps

__all__ = ["pfc", "PFC_SCALE"]

#: EDGE's display scale: the reported PFC is 10^4 x the mean per-clip score.
PFC_SCALE = 1e4
_UP = {"x": 0, "y": 1, "z": 2}
# Left ankle, left foot, right ankle, right foot (SMPL order).
_FEET = (7, 10, 8, 11)


def pfc(joints, *, fps: float, up_axis: str) -> float:
    """EDGE's physical foot contact score of one clip, times 10^4.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3)
        SMPL-order joint positions in metres (``J >= 12``; root, ankles 7/8 and
        feet 10/11 are used), ``T >= 3``.
    fps : float
        Frame rate of ``joints`` (EDGE: 30).
    up_axis : {"x", "y", "z"}
        Vertical axis (EDGE: "z"; AIST++ and HumanML3D joints: "y").

    Returns
    -------
    float
        ``1e4 * mean_t(min(|dL_ankle|, |dL_foot|) * min(|dR_ankle|, |dR_foot|) * a_t / max a)``
        where ``d`` are horizontal per-frame displacements and ``a_t`` the norm
        of the root acceleration with its upward component clamped at >= 0.
        NaN (with a warning) when the root never accelerates.

    Raises
    ------
    motionkit.ParameterError
        If ``joints`` has fewer than 12 joints or 3 frames, or an option is invalid.
    """
    if up_axis not in _UP:
        raise ParameterError(f"up_axis must be one of 'x', 'y', 'z', got {up_axis!r}")
    frame_time = 1.0 / valid_fps(fps)
    positions = valid_motion(joints, min_joints=12, min_frames=3)
    up = _UP[up_axis]
    flat = [axis for axis in range(3) if axis != up]

    root = positions[:, 0, :]
    root_velocity = (root[1:] - root[:-1]) / frame_time
    root_accel = (root_velocity[1:] - root_velocity[:-1]) / frame_time
    # Upward acceleration is allowed (jumping); only its downward part is clamped away.
    root_accel[:, up] = np.maximum(root_accel[:, up], 0)
    accel_norm = np.linalg.norm(root_accel, axis=-1)
    peak = finite_result(accel_norm.max(), "pfc root acceleration")
    if not peak > 0:
        warnings.warn("the root never accelerates: PFC is undefined (NaN)", RuntimeWarning, stacklevel=2)
        return float("nan")
    accel_norm = accel_norm / peak

    feet = positions[:, list(_FEET)]
    foot_step = np.linalg.norm(feet[2:][:, :, flat] - feet[1:-1][:, :, flat], axis=-1)
    # float64 like the reference's np.zeros buffer of per-foot minima.
    left = np.minimum(foot_step[:, 0], foot_step[:, 1]).astype(np.float64)
    right = np.minimum(foot_step[:, 2], foot_step[:, 3]).astype(np.float64)
    return float(finite_result(np.mean(left * right * accel_norm) * PFC_SCALE, "pfc"))
