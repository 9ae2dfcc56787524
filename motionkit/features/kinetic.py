"""Kinetic features of a motion clip (the "k" of FID_k / Div_k on AIST++).

For each joint three numbers, in the order ``[E_h, E_v, E_a]`` (feature index
``3 * joint + channel``):

- ``E_h``: mean over frames of the squared horizontal speed,
- ``E_v``: mean over frames of the squared vertical speed,
- ``E_a``: mean over frames of the norm of the "acceleration",

where velocities are averaged over a sliding window of +-2 displacements
(truncated at the ends) and everything is divided by ``T - 1``.  This is
fairmotion's ``KineticFeatures`` as used by the AIST++ API, FACT, Bailando and
their successors (``extract_kinetic_features``).

Variants
--------
``variant="reference"`` reproduces the published code, bug included: the
second difference is written ``v1 = p[k] - p[k-1] / dt`` (operator precedence),
so the third channel is about ``(1/dt^2 - 1/dt) * |p|``, a function of the
joint's distance from the origin, not an acceleration.  Every published FID_k
depends on it, so it is the default.  ``variant="corrected"`` uses the true
second difference ``(p[k+1] - 2 p[k] + p[k-1]) / dt^2``.  The two
velocity channels are identical in both variants.

The vectorised arithmetic follows the reference's order of operations (window
sums added in the same order in float64, acceleration terms in the input dtype,
sequential sums over frames), so the float32 outputs agree with the loop code
to the last bit in the cases tested (``tests/test_dance_features.py``).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_fps
from .bounds import finite_result, valid_motion

__all__ = ["kinetic_features", "KINETIC_VARIANTS"]

KINETIC_VARIANTS = ("reference", "corrected")
#: Half-width of the velocity / acceleration window, in displacements.
_WINDOW = 2
_AXES = {"y": ((0, 2), 1), "z": ((0, 1), 2)}


def _window_mean(terms: np.ndarray, n_centres: int, first: int, last: int):
    """Sum of ``terms[k]`` for ``k`` in ``[i - W, i + W] ∩ [first, last]``, per centre ``i = 1..n_centres``.

    ``terms[k]`` is indexed by the reference's frame index ``k`` (entries outside
    ``[first, last]`` are never read).  Returns the float64 sums, accumulated
    term by term from zero in the reference's order (out-of-range terms add an
    exact zero), and the number of terms in each window.
    """
    centres = np.arange(1, n_centres + 1)
    padded = np.zeros((last + 2 * _WINDOW + 1,) + terms.shape[1:], dtype=np.float64)
    padded[first + _WINDOW : last + _WINDOW + 1] = terms[first : last + 1]
    total = np.zeros((n_centres,) + terms.shape[1:], dtype=np.float64)
    for offset in range(-_WINDOW, _WINDOW + 1):
        # padded[k + W] holds terms[k]; the zero padding stands for skipped k.
        index = np.clip(centres + offset, -_WINDOW, last + _WINDOW) + _WINDOW
        total += padded[index]
    count = np.minimum(centres + _WINDOW, last) - np.maximum(centres - _WINDOW, first) + 1
    return total, count


def _norm3(vectors: np.ndarray) -> np.ndarray:
    squares = vectors * vectors
    return np.sqrt(squares[..., 0] + squares[..., 1] + squares[..., 2])


def kinetic_features(joints, *, fps: float = 60, up_axis: str = "y", variant: str = "reference") -> np.ndarray:
    """Kinetic features ``[E_h, E_v, E_a]`` per joint of one clip.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3)
        Joint positions in metres, ``T >= 3``.  AIST++ protocols use the 24 SMPL
        joints at 60 FPS (72 features; HumanML3D-style 22 joints give 66), after
        subtracting the first frame's root position (Bailando; see
        :func:`motionkit.evaluation.dance.zero_start`).  float32 input is
        computed like the reference computes float32 SMPL joints.
    fps : float
        Frame rate of ``joints``; the frame time is ``1 / fps`` (the reference
        hard-codes 1/60).
    up_axis : {"y", "z"}
        Vertical axis (AIST++ is y-up).
    variant : {"reference", "corrected"}
        ``"reference"`` keeps the operator-precedence bug of the energy channel
        (published numbers); ``"corrected"`` uses the true second difference.

    Returns
    -------
    np.ndarray, shape (3 * J,), float32
        ``features[3 * j + c]`` with channels ``c`` = horizontal energy (m²/s²),
        vertical energy (m²/s²), energy expenditure (m/s² for ``"corrected"``).

    Raises
    ------
    motionkit.ParameterError
        If ``joints`` is not ``(T, J, 3)`` with ``T >= 3``, is not finite, or an
        option is unknown.
    """
    if variant not in KINETIC_VARIANTS:
        raise ParameterError(f"variant must be one of {KINETIC_VARIANTS}, got {variant!r}")
    if up_axis not in _AXES:
        raise ParameterError(f"up_axis must be 'y' or 'z', got {up_axis!r}")
    frame_time = 1.0 / valid_fps(fps)
    positions = valid_motion(joints, min_frames=3)
    n_frames = positions.shape[0]
    horizontal_axes, vertical_axis = _AXES[up_axis]

    # Velocity: displacements d[k] = p[k] - p[k-1] (input dtype), k = 1..T-1,
    # summed over the window in float64 and divided by (count * dt).
    displacement = np.empty_like(positions)
    displacement[1:] = positions[1:] - positions[:-1]
    velocity_sum, velocity_count = _window_mean(displacement, n_frames - 1, 1, n_frames - 1)
    velocity = velocity_sum / (velocity_count * frame_time)[:, None, None]
    horizontal = velocity[..., horizontal_axes]
    # The reference squares the norm of the 2-vector, not the sum of squares.
    speed_h = np.sqrt(horizontal[..., 0] * horizontal[..., 0] + horizontal[..., 1] * horizontal[..., 1])
    speed_v = np.sqrt(velocity[..., vertical_axis] * velocity[..., vertical_axis])
    energy_h = np.cumsum(speed_h**2, axis=0)[-1] / (n_frames - 1.0)
    energy_v = np.cumsum(speed_v**2, axis=0)[-1] / (n_frames - 1.0)

    # "Acceleration" terms q[k], k = 1..T-2.
    accel_terms = np.zeros_like(positions)
    if variant == "reference":
        # Same dtype as the reference: a float32 array divided by a Python float
        # stays float32, so these terms are rounded to the input precision.
        dt = positions.dtype.type(frame_time)
        forward = (positions[2:] - positions[1:-1]) / dt
        buggy_backward = positions[1:-1] - positions[:-2] / dt
        accel_terms[1:-1] = (forward - buggy_backward) / dt
    else:
        p = positions.astype(np.float64)
        accel_terms = np.zeros(p.shape, dtype=np.float64)
        accel_terms[1:-1] = ((p[2:] - p[1:-1]) / frame_time - (p[1:-1] - p[:-2]) / frame_time) / frame_time
    accel_sum, accel_count = _window_mean(accel_terms, n_frames - 1, 1, n_frames - 2)
    accel_norm = _norm3(accel_sum / accel_count[:, None, None])
    energy_a = np.cumsum(accel_norm, axis=0)[-1] / (n_frames - 1.0)

    result = np.stack([energy_h, energy_v, energy_a], axis=-1).reshape(-1).astype(np.float32)
    return finite_result(result, "kinetic_features")
