"""Forward kinematics and the embedded SMPL MALE rest skeleton, against independent computations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motionkit.body import (
    SMPL_MALE_REST_JOINTS,
    SMPL_PARENTS_24,
    forward_kinematics,
    smpl_joints,
    smplx_body_joints,
)
from motionkit.exceptions import ParameterError
from independent_fk import reference_fk


def test_embedded_rest_skeleton_is_the_documented_smpl_male_one():
    # data_formats.md §3.5a: J_0 and EDGE's offsets J_i - J_parent(i) (metres).
    np.testing.assert_allclose(SMPL_MALE_REST_JOINTS[0], [-0.00217368, -0.24078918, 0.02858379], atol=1e-9)
    documented = {
        1: [0.05858135, -0.08228004, -0.01766408],
        4: [0.04345142, -0.38646945, 0.008037],
        12: [-0.0133902, 0.21163553, -0.03346758],
        18: [0.2553319, -0.01564902, -0.02294649],
        23: [-0.0887537, -0.00865157, -0.01010708],
    }
    for joint, offset in documented.items():
        parent = SMPL_PARENTS_24[joint]
        np.testing.assert_allclose(SMPL_MALE_REST_JOINTS[joint] - SMPL_MALE_REST_JOINTS[parent], offset, atol=1e-9)
    # Leg length used by HumanML3D's retargeting (§5.1: SMPL MALE 0.8080 m).
    leg = np.linalg.norm(SMPL_MALE_REST_JOINTS[5] - SMPL_MALE_REST_JOINTS[2]) + np.linalg.norm(
        SMPL_MALE_REST_JOINTS[8] - SMPL_MALE_REST_JOINTS[5]
    )
    assert leg == pytest.approx(0.8080, abs=5e-4)
    assert not SMPL_MALE_REST_JOINTS.flags.writeable


def test_smpl_joints_match_a_per_joint_scipy_loop(rng):
    poses = rng.normal(0, 0.6, (50, 72))
    transl = rng.normal(0, 1, (50, 3))
    expected = reference_fk(poses.reshape(50, 24, 3), SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, transl)
    np.testing.assert_allclose(smpl_joints(poses, translation=transl), expected, atol=1e-12)
    # (N, 24, 3) input and matrices give the same joints.
    np.testing.assert_allclose(smpl_joints(poses.reshape(50, 24, 3), translation=transl), expected, atol=1e-12)
    matrices = Rotation.from_rotvec(poses.reshape(-1, 3)).as_matrix().reshape(50, 24, 3, 3)
    fk = forward_kinematics(matrices, rest_joints=SMPL_MALE_REST_JOINTS, parents=SMPL_PARENTS_24, translation=transl)
    np.testing.assert_allclose(fk, expected, atol=1e-12)


def test_zero_pose_gives_rest_joints_and_pelvis_ignores_root_rotation(rng):
    np.testing.assert_allclose(smpl_joints(np.zeros((3, 72)))[1], SMPL_MALE_REST_JOINTS, atol=1e-15)
    poses = np.zeros((4, 72))
    poses[:, :3] = rng.normal(size=(4, 3))
    joints = smpl_joints(poses)
    np.testing.assert_allclose(joints[:, 0], np.broadcast_to(SMPL_MALE_REST_JOINTS[0], (4, 3)), atol=1e-15)
    # A pure root rotation rotates the body rigidly about the pelvis.
    rotation = Rotation.from_rotvec(poses[:, :3]).as_matrix()
    expected = np.einsum("tij,kj->tki", rotation, SMPL_MALE_REST_JOINTS - SMPL_MALE_REST_JOINTS[0]) + SMPL_MALE_REST_JOINTS[0]
    np.testing.assert_allclose(joints, expected, atol=1e-12)


def test_tiny_rotations_are_exact():
    poses = np.zeros((2, 72))
    poses[:, 3 * 4] = 1e-10  # left knee
    joints = smpl_joints(poses)
    np.testing.assert_allclose(joints[0], SMPL_MALE_REST_JOINTS, atol=1e-9)


def test_smplx_body_joints_use_the_first_22_rotations(rng):
    rest = SMPL_MALE_REST_JOINTS[:22] + rng.normal(0, 0.01, (22, 3))
    poses = rng.normal(0, 0.5, (20, 165))
    transl = rng.normal(size=(20, 3))
    expected = reference_fk(poses[:, :66].reshape(20, 22, 3), rest, SMPL_PARENTS_24[:22], transl)
    np.testing.assert_allclose(smplx_body_joints(poses, rest_joints=rest, translation=transl), expected, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"rotations": np.zeros((5, 24, 4))}, "rotations must have shape"),
        ({"rest_joints": np.zeros((10, 3))}, "rest_joints"),
        ({"parents": [0] * 24}, "parents"),
        ({"translation": np.zeros((4, 3))}, "translation"),
        ({"rotations": np.full((5, 24, 3), np.nan)}, "NaN"),
    ],
)
def test_forward_kinematics_rejects_bad_arguments(kwargs, message):
    arguments = {"rotations": np.zeros((5, 24, 3)), "rest_joints": SMPL_MALE_REST_JOINTS, "parents": SMPL_PARENTS_24}
    arguments.update(kwargs)
    rotations = arguments.pop("rotations")
    with pytest.raises(ParameterError, match=message):
        forward_kinematics(rotations, **arguments)


def test_smpl_joints_rejects_wrong_pose_width():
    with pytest.raises(ParameterError, match=r"\(T, 72\)"):
        smpl_joints(np.zeros((5, 70)))
