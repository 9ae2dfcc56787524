"""Vectorised rotation helpers on numpy arrays.

Quaternions are ``(w, x, y, z)`` (scalar first, as in HumanML3D and smplx) and
every function broadcasts over leading axes: ``(..., 4)``, ``(..., 3)``,
``(..., 3, 3)``.  Rotation matrices act on column vectors (``R @ v``).  The 6D
representation is the first two *columns* of the matrix, concatenated
(``[R[:, 0], R[:, 1]]``, Zhou et al. 2019 as used by HumanML3D).
"""

from __future__ import annotations

import numpy as np

__all__ = ["qmul", "qinv", "qbetween", "quat_to_matrix", "axis_angle_to_quat", "quat_to_cont6d", "cont6d_to_matrix"]


def qmul_parts(q, r):
    """Hamilton product of quaternions given as components ``(w, x, y, z)``.

    The kernel of :func:`qmul` for arrays that hold each component separately
    (the component-major layout of :mod:`motionkit.features.humanml3d`).
    Returns the four components of ``q * r``.
    """
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = r
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


def qmul_conj_parts(q, r):
    """Components of ``conj(q) * r``, without forming ``conj(q)``.

    The same roundings as :func:`qmul_parts` of the negated vector part
    (``a - (-b)`` is ``a + b`` exactly), one negation pass fewer.
    """
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = r
    return (
        w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2,
        w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2,
        w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2,
        w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2,
    )


def cont6d_parts(q, two_s=2.0):
    """6D rotation (first two matrix columns) of quaternion components ``(w, x, y, z)``.

    ``two_s`` is ``2 / |q|^2``; the default 2 is exact for unit quaternions.
    Returns the six components ``R[0, 0], R[1, 0], R[2, 0], R[0, 1], R[1, 1], R[2, 1]``.
    """
    w, x, y, z = q
    xy, zw, zz = x * y, z * w, z * z
    return (
        1.0 - two_s * (y * y + zz),
        two_s * (xy + zw),
        two_s * (x * z - y * w),
        two_s * (xy - zw),
        1.0 - two_s * (x * x + zz),
        two_s * (y * z + x * w),
    )


def qmul(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Hamilton product ``q * r`` (apply ``r`` first, then ``q``)."""
    q = np.asarray(q)
    r = np.asarray(r)
    out = np.empty(np.broadcast_shapes(q.shape, r.shape), dtype=np.result_type(q, r, np.float32))
    for index, component in enumerate(qmul_parts(np.moveaxis(q, -1, 0), np.moveaxis(r, -1, 0))):
        out[..., index] = component
    return out


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis."""
    return np.einsum("...i,...i->...", a, b)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # Component-wise cross product: several times faster than np.cross on the
    # small trailing axis of motion arrays.
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b, np.float32))
    out[..., 0] = ay * bz - az * by
    out[..., 1] = az * bx - ax * bz
    out[..., 2] = ax * by - ay * bx
    return out


def qinv(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions (the conjugate)."""
    q = np.asarray(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0], dtype=q.dtype if q.dtype.kind == "f" else None)


def qbetween(v0: np.ndarray, v1: np.ndarray) -> np.ndarray:
    """Shortest-arc unit quaternion rotating direction ``v0`` onto ``v1``.

    Unlike the HumanML3D helper (which returns NaN), exactly opposite vectors
    get a half turn about an axis orthogonal to ``v0``.
    """
    v0 = np.asarray(v0, dtype=np.float64)
    v1 = np.asarray(v1, dtype=np.float64)
    v0, v1 = np.broadcast_arrays(v0, v1)
    quat = np.empty(v0.shape[:-1] + (4,))
    quat[..., 1:] = _cross(v0, v1)
    quat[..., 0] = np.sqrt(_dot(v0, v0) * _dot(v1, v1)) + _dot(v0, v1)
    norm = np.atleast_1d(np.sqrt(_dot(quat, quat)))
    opposite = norm < 1e-12 * np.maximum(1.0, np.atleast_1d(_dot(v0, v0)))
    if np.any(opposite):
        # Half turn about any axis orthogonal to v0: cross with the basis axis
        # least aligned with v0.
        quat = quat.reshape(norm.shape + (4,))
        v0o = v0.reshape(norm.shape + (3,))[opposite]
        basis = np.eye(3)[np.argmin(np.abs(v0o), axis=-1)]
        ortho = _cross(v0o, basis)
        ortho /= np.sqrt(_dot(ortho, ortho))[..., None]
        quat[opposite] = np.concatenate([np.zeros((len(v0o), 1)), ortho], axis=-1)
        norm[opposite] = 1.0
    quat = quat / norm[..., None]
    return quat.reshape(v0.shape[:-1] + (4,))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit (or non-unit: normalised implicitly) quaternions to rotation matrices."""
    q = np.asarray(q)
    r, i, j, k = np.moveaxis(q, -1, 0)
    two_s = 2.0 / (q * q).sum(-1)
    matrix = np.stack(
        (
            1 - two_s * (j * j + k * k), two_s * (i * j - k * r), two_s * (i * k + j * r),
            two_s * (i * j + k * r), 1 - two_s * (i * i + k * k), two_s * (j * k - i * r),
            two_s * (i * k - j * r), two_s * (j * k + i * r), 1 - two_s * (i * i + j * j),
        ),
        axis=-1,
    )
    return matrix.reshape(q.shape[:-1] + (3, 3))


def axis_angle_to_quat(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle vectors ``(..., 3)`` to unit quaternions ``(..., 4)``."""
    aa = np.asarray(axis_angle, dtype=np.float64)
    theta = np.linalg.norm(aa, axis=-1, keepdims=True)
    half = 0.5 * theta
    # sin(theta/2)/theta -> 1/2 as theta -> 0
    scale = np.where(theta < 1e-8, 0.5 - theta ** 2 / 48.0, np.sin(half) / np.where(theta < 1e-8, 1.0, theta))
    return np.concatenate([np.cos(half), aa * scale], axis=-1)


def quat_to_cont6d(q: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` to the 6D representation ``(..., 6)`` (first two matrix columns)."""
    q = np.asarray(q)
    out = np.empty(q.shape[:-1] + (6,), dtype=np.result_type(q, np.float32))
    for index, component in enumerate(cont6d_parts(np.moveaxis(q, -1, 0), 2.0 / (q * q).sum(-1))):
        out[..., index] = component
    return out


def cont6d_to_matrix(cont6d: np.ndarray) -> np.ndarray:
    """6D vectors ``(..., 6)`` back to rotation matrices ``(..., 3, 3)`` by Gram-Schmidt.

    The inverse of :func:`quat_to_cont6d` (up to the 6D vector's scale): the
    first column is the normalised first half, the third is orthogonal to both
    halves, the second completes the right-handed frame.
    """
    cont6d = np.asarray(cont6d)
    x_raw, y_raw = cont6d[..., 0:3], cont6d[..., 3:6]
    x = x_raw / np.linalg.norm(x_raw, axis=-1, keepdims=True)
    z = _cross(x, y_raw)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    y = _cross(z, x)
    return np.stack([x, y, z], axis=-1)
