"""Vectorised rotation helpers on numpy arrays.

Quaternions are ``(w, x, y, z)`` (scalar first, as in HumanML3D and smplx) and
every function broadcasts over leading axes: ``(..., 4)``, ``(..., 3)``,
``(..., 3, 3)``.  Rotation matrices act on column vectors (``R @ v``).  The 6D
representation is the first two *columns* of the matrix, concatenated
(``[R[:, 0], R[:, 1]]``, Zhou et al. 2019 as used by HumanML3D).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "qmul", "qinv", "qnormalize", "qrot", "qbetween", "qslerp",
    "quat_to_matrix", "matrix_to_quat", "axis_angle_to_matrix", "axis_angle_to_quat",
    "quat_to_axis_angle", "matrix_to_cont6d", "cont6d_to_matrix", "quat_to_cont6d",
    "yaw_to_quat",
]


def qmul(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Hamilton product ``q * r`` (apply ``r`` first, then ``q``)."""
    q = np.asarray(q)
    r = np.asarray(r)
    w1, x1, y1, z1 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    w2, x2, y2, z2 = r[..., 0], r[..., 1], r[..., 2], r[..., 3]
    out = np.empty(np.broadcast_shapes(q.shape, r.shape), dtype=np.result_type(q, r, np.float32))
    out[..., 0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    out[..., 1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    out[..., 2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    out[..., 3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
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


def qnormalize(q: np.ndarray) -> np.ndarray:
    """Scale quaternions to unit norm."""
    q = np.asarray(q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``."""
    q = np.asarray(q)
    v = np.asarray(v)
    qvec = q[..., 1:]
    uv = _cross(qvec, v)
    uuv = _cross(qvec, uv)
    return v + 2.0 * (q[..., :1] * uv + uuv)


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


def qslerp(q0: np.ndarray, q1: np.ndarray, t) -> np.ndarray:
    """Spherical linear interpolation from ``q0`` (t=0) to ``q1`` (t=1), shortest path."""
    q0 = qnormalize(np.asarray(q0, dtype=np.float64))
    q1 = qnormalize(np.asarray(q1, dtype=np.float64))
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = (q0 * q1).sum(-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-8
    safe = np.where(near, 1.0, sin_theta)
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w1 = np.where(near, t, np.sin(t * theta) / safe)
    return qnormalize(w0 * q0 + w1 * q1)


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


def matrix_to_quat(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrices to unit quaternions with ``w >= 0`` (numerically stable)."""
    m = np.asarray(matrix, dtype=np.float64)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    # Four candidate solutions; pick per element the one with the largest
    # denominator (Shepperd's method) to avoid cancellation.
    candidates = np.stack(
        (
            1.0 + m00 + m11 + m22,
            1.0 + m00 - m11 - m22,
            1.0 - m00 + m11 - m22,
            1.0 - m00 - m11 + m22,
        ),
        axis=-1,
    )
    best = np.argmax(candidates, axis=-1)
    root = np.sqrt(np.maximum(np.take_along_axis(candidates, best[..., None], -1)[..., 0], 1e-300))
    quat = np.empty(m.shape[:-2] + (4,))
    w_ = (m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1])
    forms = [
        (root * root, w_[0], w_[1], w_[2]),
        (w_[0], root * root, m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]),
        (w_[1], m[..., 0, 1] + m[..., 1, 0], root * root, m[..., 1, 2] + m[..., 2, 1]),
        (w_[2], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], root * root),
    ]
    for index, form in enumerate(forms):
        mask = best == index
        if np.any(mask):
            quat[mask] = np.stack([component[mask] for component in form], axis=-1) / (2.0 * root[mask, None])
    quat = qnormalize(quat)
    return np.where(quat[..., :1] < 0, -quat, quat)


def axis_angle_to_matrix(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle vectors ``(..., 3)`` (radians) to rotation matrices ``(..., 3, 3)`` (Rodrigues)."""
    aa = np.asarray(axis_angle, dtype=np.float64)
    theta = np.linalg.norm(aa, axis=-1)
    small = theta < 1e-8
    safe_theta = np.where(small, 1.0, theta)
    k = aa / safe_theta[..., None]
    kx, ky, kz = np.moveaxis(k, -1, 0)
    zero = np.zeros_like(kx)
    skew = np.stack((zero, -kz, ky, kz, zero, -kx, -ky, kx, zero), axis=-1).reshape(aa.shape[:-1] + (3, 3))
    sin = np.where(small, 0.0, np.sin(theta))[..., None, None]
    one_minus_cos = np.where(small, 0.0, 1.0 - np.cos(theta))[..., None, None]
    eye = np.broadcast_to(np.eye(3), skew.shape)
    matrix = eye + sin * skew + one_minus_cos * (skew @ skew)
    if np.any(small):
        # First-order expansion keeps tiny rotations exact to O(theta^2).
        ax, ay, az = np.moveaxis(aa, -1, 0)
        first_order = np.stack(
            (np.ones_like(ax), -az, ay, az, np.ones_like(ax), -ax, -ay, ax, np.ones_like(ax)), axis=-1
        ).reshape(aa.shape[:-1] + (3, 3))
        matrix = np.where(small[..., None, None], first_order, matrix)
    return matrix


def axis_angle_to_quat(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle vectors ``(..., 3)`` to unit quaternions ``(..., 4)``."""
    aa = np.asarray(axis_angle, dtype=np.float64)
    theta = np.linalg.norm(aa, axis=-1, keepdims=True)
    half = 0.5 * theta
    # sin(theta/2)/theta -> 1/2 as theta -> 0
    scale = np.where(theta < 1e-8, 0.5 - theta ** 2 / 48.0, np.sin(half) / np.where(theta < 1e-8, 1.0, theta))
    return np.concatenate([np.cos(half), aa * scale], axis=-1)


def quat_to_axis_angle(q: np.ndarray) -> np.ndarray:
    """Unit quaternions to axis-angle vectors with angle in [0, pi]."""
    q = qnormalize(np.asarray(q, dtype=np.float64))
    q = np.where(q[..., :1] < 0, -q, q)
    sin_half = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, q[..., :1])
    scale = np.where(sin_half < 1e-8, 2.0, angle / np.where(sin_half < 1e-8, 1.0, sin_half))
    return q[..., 1:] * scale


def matrix_to_cont6d(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` to 6D: first two columns ``(..., 6)``."""
    matrix = np.asarray(matrix)
    return np.concatenate([matrix[..., :, 0], matrix[..., :, 1]], axis=-1)


def quat_to_cont6d(q: np.ndarray) -> np.ndarray:
    """Unit quaternions to the 6D representation (first two matrix columns)."""
    q = np.asarray(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    two_s = 2.0 / (q * q).sum(-1)
    out = np.empty(q.shape[:-1] + (6,), dtype=np.result_type(q, np.float32))
    out[..., 0] = 1 - two_s * (y * y + z * z)
    out[..., 1] = two_s * (x * y + z * w)
    out[..., 2] = two_s * (x * z - y * w)
    out[..., 3] = two_s * (x * y - z * w)
    out[..., 4] = 1 - two_s * (x * x + z * z)
    out[..., 5] = two_s * (y * z + x * w)
    return out


def cont6d_to_matrix(cont6d: np.ndarray) -> np.ndarray:
    """6D vectors ``(..., 6)`` back to rotation matrices by Gram-Schmidt."""
    cont6d = np.asarray(cont6d)
    x_raw, y_raw = cont6d[..., 0:3], cont6d[..., 3:6]
    x = x_raw / np.linalg.norm(x_raw, axis=-1, keepdims=True)
    z = _cross(x, y_raw)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    y = _cross(z, x)
    return np.stack([x, y, z], axis=-1)


def yaw_to_quat(angle: np.ndarray) -> np.ndarray:
    """Rotations by ``angle`` radians about +y as quaternions ``(..., 4)``."""
    angle = np.asarray(angle, dtype=np.float64)
    zero = np.zeros_like(angle)
    return np.stack([np.cos(angle / 2), zero, np.sin(angle / 2), zero], axis=-1)
