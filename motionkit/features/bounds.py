"""Magnitude bounds of motion inputs and the finiteness guard of computed results.

Finite is not enough: joints of 1e30 m are finite, yet their kinetic energy
overflows to inf and a metric of them is meaningless.  Positions are metres of
a human body moving in a capture volume or a city, so anything beyond
:data:`MAX_ABS_POSITION` is refused with a message saying so (not reported
later as "NaN or inf").  :func:`finite_result` is the last line: a result that
still overflowed (an extreme ``fps``) raises instead of being returned.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_joints

__all__ = ["MAX_ABS_POSITION", "valid_motion", "valid_position_range", "finite_result"]

#: Largest accepted absolute joint coordinate, metres (100 km).
MAX_ABS_POSITION = 1e5


def valid_position_range(positions: np.ndarray, name: str = "joints") -> np.ndarray:
    """Return ``positions`` if every coordinate is within ``±MAX_ABS_POSITION`` metres, else raise."""
    if positions.size:
        largest = float(np.max(np.abs(positions)))
        if largest > MAX_ABS_POSITION:
            raise ParameterError(
                f"{name} has coordinates up to {largest:.3g}; expected joint positions in metres "
                f"(|x| <= {MAX_ABS_POSITION:g})"
            )
    return positions


def valid_motion(joints, *, name: str = "joints", min_joints: int = 1, min_frames: int = 1) -> np.ndarray:
    """:func:`motionkit.util.valid_joints`, plus: positions within ``±MAX_ABS_POSITION`` m, half floats widened.

    float32 stays float32 (the references compute float32 SMPL joints in
    float32); float16 becomes float64 like every other non-float32 input
    (its 65504 ceiling would overflow velocities of ordinary motion).
    """
    positions = valid_joints(joints, name=name, min_joints=min_joints, min_frames=min_frames)
    if positions.dtype not in (np.float32, np.float64):
        positions = positions.astype(np.float64)
    return valid_position_range(positions, name)


def finite_result(value, what: str):
    """Return ``value`` if it is finite everywhere, else raise a ParameterError naming the overflow."""
    if not np.all(np.isfinite(value)):
        raise ParameterError(
            f"{what} overflowed to a non-finite value; the inputs are too large (or the frame rate too high) "
            "for float arithmetic"
        )
    return value
