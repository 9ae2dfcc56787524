"""Rotation helpers against scipy's Rotation (an independent implementation)."""

import numpy as np
from scipy.spatial.transform import Rotation

from motionkit import rotations as R


def wxyz(rotation) -> np.ndarray:
    """Scalar-first quaternions of a scipy Rotation (``as_quat(scalar_first=True)`` needs SciPy >= 1.14)."""
    return np.roll(rotation.as_quat(), 1, axis=-1)


def test_conversions_agree_with_scipy(rng):
    axis_angle = rng.normal(size=(500, 3))
    reference = Rotation.from_rotvec(axis_angle)
    np.testing.assert_allclose(R.axis_angle_to_matrix(axis_angle), reference.as_matrix(), atol=1e-12)
    quat = R.axis_angle_to_quat(axis_angle)
    expected_quat = wxyz(reference)
    np.testing.assert_allclose(np.abs((quat * expected_quat).sum(-1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(R.quat_to_matrix(quat), reference.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(R.matrix_to_quat(reference.as_matrix()), R.qnormalize(np.where(expected_quat[:, :1] < 0, -expected_quat, expected_quat)), atol=1e-10)
    np.testing.assert_allclose(R.quat_to_axis_angle(quat), reference.as_rotvec(), atol=1e-10)


def test_products_and_rotation_of_vectors(rng):
    a, b = Rotation.random(200, random_state=1), Rotation.random(200, random_state=2)
    qa, qb = wxyz(a), wxyz(b)
    vectors = rng.normal(size=(200, 3))
    np.testing.assert_allclose(R.quat_to_matrix(R.qmul(qa, qb)), (a * b).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(R.qrot(qa, vectors), a.apply(vectors), atol=1e-12)
    np.testing.assert_allclose(R.qrot(R.qinv(qa), R.qrot(qa, vectors)), vectors, atol=1e-12)


def test_qbetween_shortest_arc_including_opposite_vectors(rng):
    u, v = rng.normal(size=(300, 3)), rng.normal(size=(300, 3))
    q = R.qbetween(u, v)
    unit = lambda x: x / np.linalg.norm(x, axis=-1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(R.qrot(q, unit(u)), unit(v), atol=1e-12)
    angle = 2 * np.arccos(np.clip(q[:, 0], -1, 1))
    np.testing.assert_allclose(angle, np.arccos(np.clip((unit(u) * unit(v)).sum(-1), -1, 1)), atol=1e-7)
    opposite = R.qbetween(np.array([[0.0, 0.0, 1.0], [1.0, 2.0, 3.0]]), np.array([[0.0, 0.0, -2.0], [-1.0, -2.0, -3.0]]))
    assert np.all(np.isfinite(opposite))
    np.testing.assert_allclose(R.qrot(opposite, np.array([[0.0, 0.0, 1.0], [1.0, 2.0, 3.0]])), [[0, 0, -1], [-1, -2, -3]], atol=1e-12)


def test_cont6d_round_trip_and_slerp():
    rotations = Rotation.random(100, random_state=3)
    matrices = rotations.as_matrix()
    six_d = R.matrix_to_cont6d(matrices)
    np.testing.assert_allclose(six_d[:, :3], matrices[:, :, 0])
    np.testing.assert_allclose(R.cont6d_to_matrix(six_d), matrices, atol=1e-12)
    np.testing.assert_allclose(R.quat_to_cont6d(wxyz(rotations)), six_d, atol=1e-12)
    q0, q1 = wxyz(Rotation.random(2, random_state=4))
    half = R.qslerp(q0, q1, 0.5)
    from scipy.spatial.transform import Slerp

    expected = Slerp([0, 1], Rotation.from_quat(np.roll(np.stack([q0, q1]), -1, axis=-1)))([0.5])
    np.testing.assert_allclose(R.quat_to_matrix(half), expected.as_matrix()[0], atol=1e-12)


def test_tiny_angles_are_exact():
    tiny = np.array([[1e-12, -2e-12, 3e-12]])
    np.testing.assert_allclose(R.axis_angle_to_matrix(tiny), Rotation.from_rotvec(tiny).as_matrix(), atol=1e-20)
    np.testing.assert_allclose(R.axis_angle_to_quat(tiny)[0, 1:], tiny[0] / 2, rtol=1e-9)
