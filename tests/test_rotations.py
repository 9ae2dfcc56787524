"""Rotation helpers against scipy's Rotation (an independent implementation).

scipy orders quaternions (x, y, z, w); motionkit (w, x, y, z).  The conversion
is a roll of the last axis, so the test runs on every SciPy the project allows
(``as_quat(scalar_first=True)`` needs SciPy >= 1.14).
"""

import numpy as np
from scipy.spatial.transform import Rotation

from motionkit import rotations as R


def _wxyz(rotation: Rotation) -> np.ndarray:
    return np.roll(rotation.as_quat(), 1, axis=-1)


def _scipy(quat: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.roll(quat, -1, axis=-1))


def test_axis_angle_and_matrix_agree_with_scipy(rng):
    axis_angle = rng.normal(size=(500, 3))
    reference = Rotation.from_rotvec(axis_angle)
    quat = R.axis_angle_to_quat(axis_angle)
    np.testing.assert_allclose(np.abs((quat * _wxyz(reference)).sum(-1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(R.quat_to_matrix(quat), reference.as_matrix(), atol=1e-12)
    # Non-unit quaternions are normalised implicitly.
    np.testing.assert_allclose(R.quat_to_matrix(3.0 * quat), reference.as_matrix(), atol=1e-12)


def test_product_and_inverse(rng):
    a, b = Rotation.random(200, random_state=1), Rotation.random(200, random_state=2)
    qa, qb = _wxyz(a), _wxyz(b)
    np.testing.assert_allclose(R.quat_to_matrix(R.qmul(qa, qb)), (a * b).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(R.quat_to_matrix(R.qinv(qa)), a.inv().as_matrix(), atol=1e-12)
    # The component kernel is the same product.
    parts = R.qmul_parts(np.moveaxis(qa, -1, 0), np.moveaxis(qb, -1, 0))
    np.testing.assert_array_equal(np.stack(parts, axis=-1), R.qmul(qa, qb))


def test_qbetween_shortest_arc_including_opposite_vectors(rng):
    u, v = rng.normal(size=(300, 3)), rng.normal(size=(300, 3))
    q = R.qbetween(u, v)
    unit = lambda x: x / np.linalg.norm(x, axis=-1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(_scipy(q).apply(unit(u)), unit(v), atol=1e-12)
    angle = 2 * np.arccos(np.clip(q[:, 0], -1, 1))
    np.testing.assert_allclose(angle, np.arccos(np.clip((unit(u) * unit(v)).sum(-1), -1, 1)), atol=1e-7)
    start = np.array([[0.0, 0.0, 1.0], [1.0, 2.0, 3.0]])
    opposite = R.qbetween(start, np.array([[0.0, 0.0, -2.0], [-1.0, -2.0, -3.0]]))
    assert np.all(np.isfinite(opposite))
    np.testing.assert_allclose(_scipy(opposite).apply(start), -start, atol=1e-12)


def test_cont6d_is_the_first_two_matrix_columns():
    rotations = Rotation.random(100, random_state=3)
    matrices = rotations.as_matrix()
    six_d = np.concatenate([matrices[:, :, 0], matrices[:, :, 1]], axis=-1)
    np.testing.assert_allclose(R.quat_to_cont6d(_wxyz(rotations)), six_d, atol=1e-12)
    np.testing.assert_allclose(R.quat_to_cont6d(2.0 * _wxyz(rotations)), six_d, atol=1e-12)


def test_cont6d_to_matrix_inverts_the_6d_of_scipy_matrices(rng):
    reference = Rotation.random(300, random_state=3).as_matrix()
    six = np.concatenate([reference[..., :, 0], reference[..., :, 1]], axis=-1)
    np.testing.assert_allclose(R.cont6d_to_matrix(six), reference, atol=1e-12)
    # Gram-Schmidt: a scaled, slightly skewed 6D vector gives the same proper rotation.
    skewed = np.concatenate([3.0 * six[:, :3], 0.5 * six[:, 3:] + 0.1 * six[:, :3]], axis=-1)
    np.testing.assert_allclose(R.cont6d_to_matrix(skewed), reference, atol=1e-12)
