"""Geometric ("manual", Müller-style) features of a motion clip (the "g" of FID_g / Div_g).

32 boolean relations between body parts (a hand above the neck, a knee bent,
a foot moving fast, ...) are evaluated at every frame ``f = 1..T-1`` against
frame ``f - 1``; the feature vector is the fraction of frames where each holds.
The definitions, order and constants are those of the AIST++ API
``aist_plusplus/features/manual.py`` (after its joint-order fix 091f00b), which
Bailando ships as ``utils/features/manual_new.py``.

Reference quirks kept by ``variant="reference"`` (all published FID_g use them):

- velocity predicates divide per-frame displacements by a hard-coded frame
  time of **1/120 s**, whatever the frame rate (at 60 FPS every speed threshold
  is effectively halved);
- the "move" predicate ignores its fourth joint, so features #4 and #5 are
  always equal (the 32x32 covariance is singular);
- body-size thresholds come from fixed SMPL template lengths, not the subject.

``variant="corrected"`` only replaces 1/120 s by the true frame time ``1/fps``.

Joints are SMPL order, y-up, metres; the first 22 joints are enough (the hands
22/23 only enter through the lowest-joint height ``y_min``, which is why 22- and
24-joint inputs can differ on floor work).  Arithmetic is done in the input
dtype like the reference, so float32 SMPL joints give the reference's booleans.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_fps
from .bounds import valid_motion

__all__ = ["geometric_features", "GEOMETRIC_FEATURE_NAMES", "GEOMETRIC_VARIANTS"]

GEOMETRIC_VARIANTS = ("reference", "corrected")

# SMPL joint indices under the names the reference uses.
_J = {
    "root": 0,
    "lhip": 1,
    "rhip": 2,
    "belly": 3,
    "lknee": 4,
    "rknee": 5,
    "spine": 6,
    "lankle": 7,
    "rankle": 8,
    "chest": 9,
    "ltoes": 10,
    "rtoes": 11,
    "neck": 12,
    "linshoulder": 13,
    "rinshoulder": 14,
    "head": 15,
    "lshoulder": 16,
    "rshoulder": 17,
    "lelbow": 18,
    "relbow": 19,
    "lwrist": 20,
    "rwrist": 21,
    "lhand": 22,
    "rhand": 23,
}


def _distance(a, b) -> float:
    return float(np.linalg.norm(np.array(a) - np.array(b)))


# Body-size constants: distances between SMPL template joints (metres), exactly
# as the reference computes them.
_LSHOULDER = [1.99113488e-01, 2.36807942e-01, -1.80702247e-02]
_RSHOULDER = [-1.91692337e-01, 2.36928746e-01, -1.23055102e-02]
_LELBOW = [4.54445392e-01, 2.21158922e-01, -4.10167128e-02]
_LHIP = [5.64076714e-02, -3.23069185e-01, 1.09197125e-02]
_RHIP = [-6.24834076e-02, -3.31302464e-01, 1.50412619e-02]
HUMERUS_LENGTH = _distance(_LSHOULDER, _LELBOW)  # 0.2568 m
SHOULDER_WIDTH = _distance(_LSHOULDER, _RSHOULDER)  # 0.3908 m
HIP_WIDTH = _distance(_LHIP, _RHIP)  # 0.1192 m
_HL, _SW, _HW = HUMERUS_LENGTH, SHOULDER_WIDTH, HIP_WIDTH

# (kind, joint names, threshold or angle range), in output order.
_FEATURES = (
    ("nmove", ("neck", "rhip", "lhip", "rwrist"), 1.8 * _HL),
    ("nmove", ("neck", "lhip", "rhip", "lwrist"), 1.8 * _HL),
    ("nplane", ("chest", "neck", "neck", "rwrist"), 0.2 * _HL),
    ("nplane", ("chest", "neck", "neck", "lwrist"), 0.2 * _HL),
    ("move", ("belly", "chest", "chest", "rwrist"), 1.8 * _HL),
    ("move", ("belly", "chest", "chest", "lwrist"), 1.8 * _HL),
    ("angle", ("relbow", "rshoulder", "relbow", "rwrist"), (0, 110)),
    ("angle", ("lelbow", "lshoulder", "lelbow", "lwrist"), (0, 110)),
    ("nplane", ("lshoulder", "rshoulder", "lwrist", "rwrist"), 2.5 * _SW),
    ("move", ("lwrist", "rwrist", "rwrist", "lwrist"), 1.4 * _HL),
    ("move", ("rwrist", "root", "lwrist", "root"), 1.4 * _HL),
    ("move", ("lwrist", "root", "rwrist", "root"), 1.4 * _HL),
    ("fast", ("rwrist",), 2.5 * _HL),
    ("fast", ("lwrist",), 2.5 * _HL),
    ("plane", ("root", "lhip", "ltoes", "rankle"), 0.38 * _HL),
    ("plane", ("root", "rhip", "rtoes", "lankle"), 0.38 * _HL),
    ("nplane", ("zero", "y_unit", "y_min", "rankle"), 1.2 * _HL),
    ("nplane", ("zero", "y_unit", "y_min", "lankle"), 1.2 * _HL),
    ("nplane", ("lhip", "rhip", "lankle", "rankle"), 2.1 * _HW),
    ("angle", ("rknee", "rhip", "rknee", "rankle"), (0, 110)),
    ("angle", ("lknee", "lhip", "lknee", "lankle"), (0, 110)),
    ("fast", ("rankle",), 2.5 * _HL),
    ("fast", ("lankle",), 2.5 * _HL),
    ("angle", ("neck", "root", "rshoulder", "relbow"), (25, 180)),
    ("angle", ("neck", "root", "lshoulder", "lelbow"), (25, 180)),
    ("angle", ("neck", "root", "rhip", "rknee"), (50, 180)),
    ("angle", ("neck", "root", "lhip", "lknee"), (50, 180)),
    ("plane", ("rankle", "neck", "lankle", "root"), 0.5 * _HL),
    ("angle", ("neck", "root", "zero", "y_unit"), (70, 110)),
    ("nplane", ("zero", "minus_y_unit", "y_min", "rwrist"), -1.2 * _HL),
    ("nplane", ("zero", "minus_y_unit", "y_min", "lwrist"), -1.2 * _HL),
    ("fast", ("root",), 2.3 * _HL),
)

#: Short description of each of the 32 features, by index.
GEOMETRIC_FEATURE_NAMES = tuple(f"{kind}({', '.join(names)})" for kind, names, _ in _FEATURES)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def geometric_features(joints, *, fps: float = 60, variant: str = "reference") -> np.ndarray:
    """The 32 AIST++ geometric features of one clip.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3)
        Joint positions in metres, SMPL joint order, y-up, ``J >= 22``,
        ``T >= 2``.  float32 input is evaluated in float32, as the reference
        evaluates SMPL joints.
    fps : float
        Frame rate of ``joints``; only ``variant="corrected"`` uses it.
    variant : {"reference", "corrected"}
        ``"reference"``: velocities use the hard-coded 1/120 s frame time of the
        published code; ``"corrected"``: they use ``1 / fps``.

    Returns
    -------
    np.ndarray, shape (32,), float32
        Fraction of frames ``1..T-1`` where each relation holds (order:
        :data:`GEOMETRIC_FEATURE_NAMES`).

    Raises
    ------
    motionkit.ParameterError
        If ``joints`` is not ``(T, J, 3)`` with ``J >= 22`` and ``T >= 2``, is
        not finite, or ``variant`` is unknown.
    """
    if variant not in GEOMETRIC_VARIANTS:
        raise ParameterError(f"variant must be one of {GEOMETRIC_VARIANTS}, got {variant!r}")
    fps = valid_fps(fps)
    positions = valid_motion(joints, min_joints=22, min_frames=2)
    dtype = positions.dtype.type
    # The reference divides a float32 value by the Python float 1/120, which
    # NumPy evaluates in float32.
    time_per_frame = dtype(1 / 120 if variant == "reference" else 1.0 / fps)

    current = positions[1:]
    previous = positions[:-1]
    n = current.shape[0]
    # Virtual points are integer arrays (and y_min a float64 array) in the
    # reference; keeping their dtypes keeps NumPy's type promotion identical.
    y_min = np.zeros((n, 3), dtype=np.float64)
    y_min[:, 1] = current[..., 1].min(axis=1)
    virtual = {
        "zero": np.zeros((1, 3), dtype=np.int64),
        "y_unit": np.array([[0, 1, 0]], dtype=np.int64),
        "minus_y_unit": np.array([[0, -1, 0]], dtype=np.int64),
        "y_min": y_min,
    }

    def now(name):
        return virtual[name] if name in virtual else current[:, _J[name]]

    def before(name):
        return previous[:, _J[name]]

    flags = np.empty((n, len(_FEATURES)), dtype=bool)
    # Degenerate frames (coincident joints) give NaN, which compares False, as
    # in the reference; silence NumPy's warnings about them.
    with np.errstate(invalid="ignore", divide="ignore"):
        _evaluate(flags, now, before, time_per_frame)
    # The reference averages the float32 0/1 values: count / (T - 1) in float32.
    return flags.sum(axis=0).astype(np.float32) / np.float32(n)


def _evaluate(flags, now, before, time_per_frame) -> None:
    for index, (kind, names, limit) in enumerate(_FEATURES):
        if kind == "plane":
            a, b, c, p = (now(name) for name in names)
            normal = _cross(c - a, b - a)
            flags[:, index] = _dot(normal, p - a) / _norm(normal) > limit
        elif kind == "nplane":
            n1, n2, a, p = (now(name) for name in names)
            normal = n2 - n1
            flags[:, index] = _dot(normal, p - a) / _norm(normal) > limit
        elif kind == "move":
            # The fourth joint is ignored, as in the reference.
            j1, j2, moving = names[0], names[1], names[2]
            velocity = now(moving) - now(j1) - (before(moving) - before(j1))
            direction = now(j2) - now(j1)
            flags[:, index] = _dot(velocity, direction) / _norm(direction) / time_per_frame > limit
        elif kind == "nmove":
            j1, j2, j3, moving = names
            velocity = now(moving) - now(j1) - (before(moving) - before(j1))
            direction = _cross(now(j3) - now(j1), now(j2) - now(j1))
            flags[:, index] = _dot(velocity, direction) / _norm(direction) / time_per_frame > limit
        elif kind == "angle":
            j1, j2, k1, k2 = (now(name) for name in names)
            first, second = j2 - j1, k2 - k1
            # A cosine rounded above 1 gives NaN, and NaN is outside any range.
            angle = np.degrees(np.arccos(_dot(first, second) / (_norm(first) * _norm(second))))
            flags[:, index] = (angle > limit[0]) & (angle < limit[1])
        else:  # fast
            (name,) = names
            flags[:, index] = _norm(now(name) - before(name)) / time_per_frame > limit
