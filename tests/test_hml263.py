"""The HumanML3D 263 representation against the reference code and the real release files.

Expected arrays in ``tests/data/humanml3d/reference_263.npz`` were produced by
running the HumanML3D reference code (see ``tests/data/humanml3d/README.md``).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import synthetic_motions
from motionkit import ParameterError
from motionkit.features import (
    HML263_LAYOUT,
    canonical_positions,
    hml263_to_joints,
    joints_to_hml263,
)
from motionkit.skeleton import FACE_JOINTS, HML_TARGET_BONE_LENGTHS, T2M_PARENTS, bone_lengths

SYNTHETIC = ["walking", "turning", "standing", "jumping", "short2", "short4"]


@pytest.fixture(scope="module")
def reference(test_data_dir):
    with np.load(test_data_dir / "humanml3d" / "reference_263.npz") as data:
        return dict(data)


def _max_error_by_group(ours, theirs):
    return {name: float(np.abs(ours[:, group] - theirs[:, group]).max()) for name, group in HML263_LAYOUT.items()}


# --- parity with the released files and the reference code ---------------------------------


def test_recover_matches_released_new_joints(humanml3d_dir):
    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    expected = np.load(humanml3d_dir / "new_joints" / "012314.npy")
    joints = hml263_to_joints(features)
    assert joints.shape == expected.shape == (170, 22, 3)
    assert joints.dtype == np.float32
    np.testing.assert_allclose(joints, expected, atol=1e-5, rtol=0)


def test_recover_is_batched(humanml3d_dir):
    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    batch = np.stack([features, features[::-1].copy()])
    joints = hml263_to_joints(batch)
    assert joints.shape == (2, 170, 22, 3)
    np.testing.assert_array_equal(joints[0], hml263_to_joints(features))
    np.testing.assert_array_equal(joints[1], hml263_to_joints(features[::-1].copy()))
    # A batch larger than one internal block (4096 frames), with two leading axes.
    big = np.stack([np.roll(features, shift, axis=0) for shift in range(30)]).reshape(5, 6, 170, 263)
    recovered = hml263_to_joints(big)
    assert recovered.shape == (5, 6, 170, 22, 3)
    np.testing.assert_array_equal(recovered[4, 5], hml263_to_joints(np.roll(features, 29, axis=0)))
    np.testing.assert_array_equal(recovered[0, 3], hml263_to_joints(np.roll(features, 3, axis=0)))


def test_real_clip_000021_matches_reference(humanml3d_dir, reference):
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")  # (180, 52, 3): only 22 are used
    features = joints_to_hml263(joints)
    expected = reference["amass000021_features"]
    assert features.shape == expected.shape == (179, 263)
    errors = _max_error_by_group(features, expected)
    assert max(errors.values()) < 2e-4, errors
    np.testing.assert_array_equal(features[:, HML263_LAYOUT["foot_contacts"]], expected[:, 259:])
    np.testing.assert_allclose(hml263_to_joints(expected), reference["amass000021_joints"], atol=1e-5)


@pytest.mark.parametrize("name", SYNTHETIC)
def test_synthetic_motion_matches_reference(name, reference):
    features = joints_to_hml263(reference[f"{name}_input"])
    expected = reference[f"{name}_features"]
    assert features.shape == expected.shape
    errors = _max_error_by_group(features, expected)
    assert max(errors.values()) < 2e-4, errors
    np.testing.assert_array_equal(features[:, 259:], expected[:, 259:])


@pytest.mark.parametrize("name", SYNTHETIC)
def test_stored_inputs_come_from_the_generators(name, reference):
    # The stored inputs are float32 copies of tests/synthetic_motions.py output.
    regenerated = synthetic_motions.all_motions()[name]
    np.testing.assert_allclose(regenerated, reference[f"{name}_input"], atol=1e-6)


def test_refeaturising_released_joints_is_close(humanml3d_dir):
    # new_joints are already processed positions; re-featurising them gives
    # back the released features up to the reference's own float32 noise
    # (the figures measured in the reference notes: <= 1.3e-2 on rotations).
    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    joints = np.load(humanml3d_dir / "new_joints" / "012314.npy")
    again = joints_to_hml263(joints)
    errors = _max_error_by_group(again, features[:-1])
    assert errors["root_height"] < 1e-5
    assert errors["root_linear_velocity"] < 1e-3
    assert errors["ric_positions"] < 1e-2
    assert errors["rotations_6d"] < 2e-2
    assert errors["foot_contacts"] == 0.0


# --- properties -------------------------------------------------------------------------


def _yaw(angle):
    return Rotation.from_euler("y", angle).as_matrix()


@pytest.mark.parametrize("variant", ["humanml3d", "fixed"])
def test_invariant_to_translation_and_yaw(variant):
    joints = synthetic_motions.turning()
    moved = joints @ _yaw(1.234).T + np.array([3.0, 0.4, -7.5])
    np.testing.assert_allclose(
        joints_to_hml263(moved, variant=variant), joints_to_hml263(joints, variant=variant), atol=2e-5
    )


@pytest.mark.parametrize("variant", ["humanml3d", "fixed"])
def test_foot_contacts_are_binary_and_match_speed(variant):
    joints = synthetic_motions.jumping()
    features = joints_to_hml263(joints, variant=variant)
    contacts = features[:, 259:]
    assert set(np.unique(contacts)) <= {0.0, 1.0}
    # Independent check: displacement of the retargeted feet, threshold 0.002.
    canonical = canonical_positions(joints, variant=variant)
    feet = canonical[:, [7, 10, 8, 11]]
    expected = (((feet[1:] - feet[:-1]) ** 2).sum(-1) < 0.002).astype(np.float32)
    np.testing.assert_array_equal(contacts, expected)
    still = joints_to_hml263(synthetic_motions.standing(), variant=variant)
    assert still[:, 259:].min() == 1.0


@pytest.mark.parametrize("variant", ["humanml3d", "fixed"])
@pytest.mark.parametrize("name", ["walking", "turning", "jumping", "short4"])
def test_recovered_joints_are_the_processed_input(variant, name):
    joints = synthetic_motions.all_motions()[name]
    recovered = hml263_to_joints(joints_to_hml263(joints, variant=variant), variant=variant).astype(np.float64)
    # Target skeleton: every bone has the target length.
    np.testing.assert_allclose(
        bone_lengths(recovered)[:, 1:], np.broadcast_to(HML_TARGET_BONE_LENGTHS[1:], (len(recovered), 21)), atol=1e-5
    )
    # Bone directions are the input's, up to one rotation about +y.
    def unit_bones(positions):
        bones = positions[:, 1:] - positions[:, T2M_PARENTS[1:]]
        return bones / np.linalg.norm(bones, axis=-1, keepdims=True)

    source, target = unit_bones(joints[:-1]), unit_bones(recovered)
    rotation, _ = Rotation.align_vectors(target.reshape(-1, 3), source.reshape(-1, 3))
    euler = rotation.as_euler("yxz")
    assert abs(euler[1]) < 1e-6 and abs(euler[2]) < 1e-6, euler
    np.testing.assert_allclose(rotation.apply(source.reshape(-1, 3)), target.reshape(-1, 3), atol=1e-5)
    # Floor at y = 0 (over all T frames; the last frame is dropped), frame-0 root at the origin.
    assert recovered[..., 1].min() >= -1e-6
    np.testing.assert_allclose(recovered[0, 0, [0, 2]], 0.0, atol=1e-7)
    # And it is what canonical_positions says is encoded.
    np.testing.assert_allclose(recovered, canonical_positions(joints, variant=variant)[:-1], atol=2e-5)


def test_frame0_faces_plus_z():
    recovered = hml263_to_joints(joints_to_hml263(synthetic_motions.walking()))
    r_hip, l_hip, r_shoulder, l_shoulder = FACE_JOINTS
    across = recovered[0, r_hip] - recovered[0, l_hip] + recovered[0, r_shoulder] - recovered[0, l_shoulder]
    forward = np.cross([0.0, 1.0, 0.0], across)
    np.testing.assert_allclose(forward / np.linalg.norm(forward), [0.0, 0.0, 1.0], atol=1e-5)


@pytest.mark.parametrize("variant", ["humanml3d", "fixed"])
def test_rotations_are_ik_swings(variant):
    # Independent computation with scipy: swing of a bone = shortest arc from
    # its rest direction; local = inverse(parent swing or root) * swing.
    from motionkit.skeleton import T2M_RAW_OFFSETS

    joints = synthetic_motions.walking()
    canonical = canonical_positions(joints, variant=variant)
    frame = 30
    bones = canonical[frame, 1:] - canonical[frame, T2M_PARENTS[1:]]

    def swing(joint):
        rest, bone = T2M_RAW_OFFSETS[joint], bones[joint - 1] / np.linalg.norm(bones[joint - 1])
        axis = np.cross(rest, bone)
        angle = np.arctan2(np.linalg.norm(axis), rest @ bone)
        return Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle)

    def six_d(rotation):
        matrix = rotation.as_matrix()
        return np.r_[matrix[:, 0], matrix[:, 1]]

    rot6d = joints_to_hml263(joints, variant=variant)[frame, 67:193].reshape(21, 6)
    for joint, parent in [(5, 2), (12, 9), (18, 16)]:  # ordinary children: same rule in both variants
        np.testing.assert_allclose(rot6d[joint - 1], six_d(swing(parent).inv() * swing(joint)), atol=1e-5)
    # The arm chains' first bones (13, 14): relative to the root rotation in the
    # reference, relative to spine3 (joint 9) in the fixed variant.
    spine3_relative = six_d(swing(9).inv() * swing(14))
    if variant == "fixed":
        np.testing.assert_allclose(rot6d[13], spine3_relative, atol=1e-5)
    else:
        assert np.abs(rot6d[13] - spine3_relative).max() > 1e-2


# --- the quirks of the reference and their fixes ------------------------------------------


def _spinning(n_frames=80, turns=1.0):
    """Stand in place while turning about +y at a constant rate."""
    pose = synthetic_motions.standing(n_frames=1)[0]
    pose = pose - pose[0] * np.array([1.0, 0.0, 1.0])
    angles = np.linspace(0.0, 2 * np.pi * turns, n_frames)
    return np.stack([pose @ _yaw(a).T for a in angles])


def test_heading_change_sign_flip_quirk_and_fix():
    joints = _spinning()
    reference = joints_to_hml263(joints)[:, 0]
    fixed = joints_to_hml263(joints, variant="fixed")[:, 0]
    # Fixed: a steady turn gives a smooth half-angle of one sign, frame 0 included.
    assert np.all(np.sign(fixed) == np.sign(fixed[0]))
    assert np.abs(np.diff(fixed)).max() < 2e-3
    # Reference: where the heading wraps past 180 degrees the quaternion has
    # w < 0 and arcsin returns the opposite sign (HumanML3D #156) ...
    flipped = np.flatnonzero(np.sign(reference[1:]) != np.sign(fixed[1:])) + 1
    assert len(flipped) == 1
    np.testing.assert_allclose(reference[flipped], -fixed[flipped], atol=1e-6)
    others = np.setdiff1d(np.arange(1, len(fixed)), flipped)
    np.testing.assert_allclose(reference[others], fixed[others], atol=1e-6)
    # ... and frame 0 is forced to the identity, so its heading change jumps.
    assert abs(reference[0]) > 5 * abs(fixed[0])


def test_velocity_frame_quirk_and_fix():
    joints = synthetic_motions.turning()
    for variant in ("humanml3d", "fixed"):
        features = joints_to_hml263(joints, variant=variant)
        canonical = canonical_positions(joints, variant=variant)[:-1]
        np.testing.assert_allclose(hml263_to_joints(features, variant=variant), canonical, atol=2e-5)
        other = "fixed" if variant == "humanml3d" else "humanml3d"
        # Decoding with the other convention drifts while turning.
        assert np.abs(hml263_to_joints(features, variant=other) - canonical).max() > 1e-3


def test_hip_order_quirk_and_fix():
    # A standing pose with the shoulders twisted 30 degrees against the hips.
    pose = synthetic_motions.standing(n_frames=1)[0].copy()
    upper = [3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21]
    pose[upper] = (pose[upper] - pose[3]) @ _yaw(np.radians(30)).T + pose[3]
    joints = np.repeat(pose[None], 40, axis=0)
    fixed = joints_to_hml263(joints, variant="fixed")
    reference = joints_to_hml263(joints)
    # Fixed: one heading everywhere, so a still pose has identical frames and
    # no heading change at all.
    np.testing.assert_allclose(fixed[:, 4:67], np.broadcast_to(fixed[:1, 4:67], fixed[:, 4:67].shape), atol=1e-6)
    np.testing.assert_allclose(fixed[:, 0], 0.0, atol=1e-7)
    # Reference: frame 0 is turned with the correct heading, the IK heading
    # uses the swapped hips, so frame 0 -> 1 shows a spurious turn.
    assert abs(reference[0, 0]) > np.radians(2)
    np.testing.assert_allclose(reference[1:, 0], 0.0, atol=1e-7)


def test_three_frame_clip():
    # The reference returns the rest pose for exactly 3 frames (torch.cross's
    # default dim picks the frame axis); motionkit treats 3 frames like any other.
    joints = synthetic_motions.walking(n_frames=3)
    recovered = hml263_to_joints(joints_to_hml263(joints))
    np.testing.assert_allclose(recovered, canonical_positions(joints)[:-1], atol=1e-5)


# --- bad input ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((10, 66)), r"\(T, J, 3\)"),
        (np.zeros((10, 21, 3)), "at least 22 joints"),
        (synthetic_motions.walking()[:1], "at least 2 frames"),
        (np.full((10, 22, 3), np.nan), "NaN"),
        (synthetic_motions.walking() * 100.0, "centimetres"),
        (synthetic_motions.walking()[..., [0, 2, 1]] * np.array([1, -1, 1]), "z-up"),
        (np.array([["a"] * 3] * 22), "numeric"),
    ],
)
def test_bad_input_is_a_clear_error(bad, message):
    with pytest.raises(ParameterError, match=message):
        joints_to_hml263(bad)


def test_inf_and_bad_variant():
    joints = synthetic_motions.walking()
    joints[5, 3, 1] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        joints_to_hml263(joints)
    with pytest.raises(ParameterError, match="variant"):
        joints_to_hml263(synthetic_motions.walking(), variant="nope")


@pytest.mark.parametrize("bad", [np.zeros((10, 262)), np.zeros((263,)), np.full((4, 263), np.nan)])
def test_bad_features_are_a_clear_error(bad):
    with pytest.raises(ParameterError):
        hml263_to_joints(bad)
