"""Pins of the 263 representation's public API (issue 16, round 3): checks, boundaries, fallbacks, dtypes.

Expectations are closed forms: a T-pose built from the HumanML3D rest
directions (``T2M_RAW_OFFSETS``, axis-aligned unit vectors) and the target
bone lengths is its own retargeting, so its canonical positions, RIC
positions and rotations are known exactly; boundary inputs are built so that
the checked quantity is an exact binary tie (``0.2 - 0.1 == 0.1``,
``0.375 / 0.625 == 0.6``).
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motionkit import ParameterError
from motionkit.features import canonical_positions, foot_contacts, hml263_to_joints, joints_to_hml263, recover_root
from motionkit.skeleton import HML_TARGET_BONE_LENGTHS, T2M_PARENTS, T2M_RAW_OFFSETS

torch = pytest.importorskip("torch")


def _t_pose(lengths=HML_TARGET_BONE_LENGTHS, root=(0.0, 1.0, 0.0)) -> np.ndarray:
    """(22, 3) rest pose facing +Z: every bone along its rest direction with the given length."""
    joints = np.zeros((22, 3))
    joints[0] = root
    for child in range(1, 22):
        joints[child] = joints[T2M_PARENTS[child]] + T2M_RAW_OFFSETS[child] * lengths[child]
    return joints


def _on_floor(pose: np.ndarray) -> np.ndarray:
    """The canonical placement of a pose facing +Z: lowest joint at y = 0, root at x = z = 0."""
    return pose - [pose[0, 0], pose[:, 1].min(), pose[0, 2]]


def _clip(pose: np.ndarray, frames: int) -> np.ndarray:
    return np.repeat(pose[None], frames, axis=0)


def _rotation_from_6d(six: np.ndarray) -> np.ndarray:
    first, second = six[:3].astype(np.float64), six[3:].astype(np.float64)
    return np.stack([first, second, np.cross(first, second)], axis=1)


# --- a T-pose facing -Z: the no-shortest-arc fallback of the heading -------------------------------------------


@pytest.mark.parametrize("variant", ["humanml3d", "fixed"])
def test_a_t_pose_facing_minus_z_is_turned_half_way_round(variant):
    # Facing exactly -Z, the turn onto +Z has no shortest arc: a half turn about +y.
    backwards = _t_pose() * [-1.0, 1.0, -1.0]
    np.testing.assert_allclose(canonical_positions(_clip(backwards, 4), variant=variant),
                               _clip(_on_floor(_t_pose()), 4), atol=1e-12)


def test_a_static_t_pose_has_closed_form_features():
    pose = _on_floor(_t_pose())
    features = joints_to_hml263(_clip(_t_pose() * [-1.0, 1.0, -1.0], 5))
    assert features.shape == (4, 263) and features.dtype == np.float32
    np.testing.assert_array_equal(features[:, :3], 0.0)                      # no turn, no root motion
    np.testing.assert_allclose(features[:, 3], pose[0, 1], atol=1e-6)         # root height above the floor
    np.testing.assert_allclose(features[:, 4:67], np.tile((pose[1:] - [0, 0, 0]).ravel(), (4, 1)), atol=1e-6)
    for bone in range(21):                                                   # every bone along its rest direction
        for frame in range(4):
            np.testing.assert_allclose(_rotation_from_6d(features[frame, 67 + 6 * bone: 73 + 6 * bone]), np.eye(3),
                                       atol=1e-6)
    np.testing.assert_array_equal(features[:, 193:259], 0.0)                 # joints at rest
    np.testing.assert_array_equal(features[:, 259:], 1.0)                    # feet in contact


# --- a bone exactly against its rest direction on a few frames --------------------------------------------------


def _heading_frame_direction(features: np.ndarray, frame: int, child: int) -> np.ndarray:
    """Unit direction of the bone ending at ``child`` in the heading frame, from the RIC block (root at x = z = 0)."""
    ric = np.concatenate([[[0.0, features[frame, 3], 0.0]], features[frame, 4:67].reshape(21, 3)]).astype(np.float64)
    bone = ric[child] - ric[T2M_PARENTS[child]]
    return bone / np.linalg.norm(bone)


_CHAINS = {15: (3, 6, 9, 12, 15), 1: (1,), 21: (14, 17, 19, 21)}   # reference variant: each chain starts at the root


@pytest.mark.parametrize("facing_x", [False, True])
def test_bones_against_their_rest_direction_on_a_few_frames_keep_their_directions(facing_x):
    # A T-pose facing +Z with, on a few frames, a bone exactly against its rest
    # direction: the head (rest +z) along -z on frames 2 and 3, the left hip
    # (rest +x) along -x on frame 1, the right wrist (rest -y) along +y on
    # frame 4.  The product of the local rotations down a chain maps the rest
    # direction of its last bone to that bone's direction in the heading frame,
    # which the RIC block gives independently.  The clip faces +Z, or +X (a
    # quarter turn about +y that the canonicalisation undoes).
    joints = _clip(_t_pose(), 6)
    joints[2:4, 15] = joints[2:4, 12] - [0.0, 0.0, HML_TARGET_BONE_LENGTHS[15]]
    joints[1, [1, 4, 7, 10]] -= [2.0 * HML_TARGET_BONE_LENGTHS[1], 0.0, 0.0]
    joints[4, 21] = joints[4, 19] + [0.0, HML_TARGET_BONE_LENGTHS[21], 0.0]
    if facing_x:
        joints = joints[..., [2, 1, 0]] * [1.0, 1.0, -1.0]
    features = joints_to_hml263(joints)
    assert np.isfinite(features).all()
    for frame in range(5):
        for child, chain in _CHAINS.items():
            rotation = np.eye(3)
            for joint in chain:
                rotation = rotation @ _rotation_from_6d(features[frame, 67 + 6 * (joint - 1): 73 + 6 * (joint - 1)])
            np.testing.assert_allclose(rotation @ T2M_RAW_OFFSETS[child], _heading_frame_direction(features, frame, child),
                                       atol=1e-5, err_msg=f"frame {frame}, joint {child}")
    # The RIC block itself: on frames 2 and 3 the head lies behind the neck.
    np.testing.assert_allclose(_heading_frame_direction(features, 2, 15), [0.0, 0.0, -1.0], atol=1e-3)


# --- the facing check of hips and shoulders ---------------------------------------------------------------------


def _lying_on_side(pose: np.ndarray, tilt: float) -> np.ndarray:
    """The pose turned about its root so that its left-right vector (hips + shoulders) is vertical, then tilted."""
    across = pose[2] - pose[1] + pose[17] - pose[16]
    align = Rotation.align_vectors([[0.0, 1.0, 0.0]], [across])[0]
    tilt_rotation = Rotation.from_rotvec(tilt * np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0))
    return (tilt_rotation * align).apply(pose - pose[0]) + pose[0]


def test_a_frame_without_facing_direction_is_reported_by_number():
    # Frame 2: left-right vector 2e-4 rad off vertical (horizontal part ~1e-4 m, enough);
    # frame 4: 2e-7 rad off (horizontal part ~1e-7 m: below the 1e-6 m the check needs).
    joints = _clip(_t_pose(), 7)
    joints[2] = _lying_on_side(_t_pose(), 2e-4)
    joints[4] = _lying_on_side(_t_pose(), 2e-7)
    message = ("hips and shoulders (joints 1, 2, 16, 17) give no facing direction on frame 4: their left-right "
               "vector is vertical or zero; expected a body with distinct left and right hips and shoulders")
    with pytest.raises(ParameterError, match=re.escape(message)):
        joints_to_hml263(joints, variant="fixed")


def test_a_left_right_vector_a_tenth_of_a_millimetre_off_vertical_still_has_a_facing_direction():
    joints = _clip(_t_pose(), 7)
    joints[2] = _lying_on_side(_t_pose(), 2e-4)
    features = joints_to_hml263(joints, variant="fixed")
    assert features.shape == (6, 263) and np.isfinite(features).all()
    np.testing.assert_allclose(features[0, 4:67], (_on_floor(_t_pose())[1:]).ravel(), atol=1e-5)


# --- bones too short to have a direction ------------------------------------------------------------------------


def test_a_bone_shorter_than_a_micrometre_is_reported(humanml3d_dir):
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:20, :22].astype(np.float64)
    joints[5, 7] = joints[5, 4] + [3e-7, 3e-7, 3e-7]                         # 0.52 um, no zero component
    message = ("joint 7 (left_ankle) coincides with its parent 4 (left_knee) on frame 5: a bone shorter than "
               "1e-06 m has no direction; expected distinct joint positions")
    with pytest.raises(ParameterError, match=re.escape(message)):
        joints_to_hml263(joints)


def _with_micrometre_bone(joints: np.ndarray, frame: int) -> None:
    """Left ankle exactly 1e-6 m (+x) from the left knee on ``frame``."""
    joints[frame] -= [joints[frame, 4, 0], 0.0, 0.0]                          # knee x = 0 exactly
    joints[frame, 7] = joints[frame, 4] + [1e-6, 0.0, 0.0]
    assert np.sqrt(np.sum((joints[frame, 7] - joints[frame, 4]) ** 2)) == 1e-6


def test_a_bone_of_exactly_one_micrometre_has_a_direction(humanml3d_dir):
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:20, :22].astype(np.float64)
    _with_micrometre_bone(joints, 3)
    features = joints_to_hml263(joints)
    assert features.shape == (19, 263) and np.isfinite(features).all()


def test_the_first_bone_below_one_micrometre_is_reported_not_one_of_exactly_one(humanml3d_dir):
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:20, :22].astype(np.float64)
    _with_micrometre_bone(joints, 3)
    joints[5, 7] = joints[5, 4]
    message = ("joint 7 (left_ankle) coincides with its parent 4 (left_knee) on frame 5: a bone shorter than "
               "1e-06 m has no direction")
    with pytest.raises(ParameterError, match=re.escape(message)):
        joints_to_hml263(joints)


# --- plausible leg lengths --------------------------------------------------------------------------------------


def _right_leg_pose(thigh: float, shin: float, hip_height: float) -> np.ndarray:
    lengths = HML_TARGET_BONE_LENGTHS.copy()
    lengths[5], lengths[8] = thigh, shin
    return _t_pose(lengths, root=(0.0, hip_height, 0.0))


@pytest.mark.parametrize(("thigh", "shin", "hip_height"), [(1.5, 1.5, 4.0), (0.1, 0.1, 0.2)])
def test_right_legs_of_exactly_3_m_and_0_2_m_are_accepted(thigh, shin, hip_height):
    pose = _right_leg_pose(thigh, shin, hip_height)
    assert (pose[2, 1] - pose[5, 1]) + (pose[5, 1] - pose[8, 1]) == thigh + shin  # an exact tie with the range
    np.testing.assert_allclose(canonical_positions(_clip(pose, 3)), _clip(_on_floor(_t_pose()), 3), atol=1e-12)


def test_the_leg_length_of_frame_0_is_reported():
    joints = np.stack([_right_leg_pose(40.0, 40.0, 100.0), _right_leg_pose(45.0, 45.0, 100.0)])
    message = ("implausible bone lengths: right leg (hip-knee-ankle) is 80 long on frame 0, expected about 0.8 m; "
               "joints must be in metres (centimetres? divide by 100)")
    with pytest.raises(ParameterError, match=re.escape(message)):
        joints_to_hml263(joints)


def test_the_leg_length_check_reads_only_frame_0():
    joints = np.stack([_t_pose(), _right_leg_pose(4.0, 4.0, 10.0), _t_pose()])
    np.testing.assert_allclose(canonical_positions(joints)[0], _on_floor(_t_pose()), atol=1e-12)


# --- the z-up check: thresholds 0.8 and 0.3 of the mean pelvis-to-neck direction -------------------------------


def _with_spines(*spines) -> np.ndarray:
    joints = _clip(_t_pose(), len(spines))
    for frame, spine in enumerate(spines):
        joints[frame, 12] = joints[frame, 0] + spine
    return joints


_ZUP = ("joints look z-up (the pelvis-to-neck direction points along z in most frames); expected y-up: convert "
        "with joints[..., [0, 2, 1]] * [1, 1, -1] (or pass check_up_axis=False for a clip that really lies on the floor)")


def test_a_mean_spine_z_of_exactly_0_8_is_not_z_up():
    # (+-0.375, 0, 0.5) / 0.625 = (+-0.6, 0, 0.8): the mean is (0, 0, 0.8), a tie with the threshold.
    joints = _with_spines([0.375, 0.0, 0.5], [-0.375, 0.0, 0.5])
    assert joints_to_hml263(joints).shape == (1, 263)
    with pytest.raises(ParameterError, match=re.escape(_ZUP)):
        joints_to_hml263(_with_spines([0.37, 0.0, 0.5], [-0.37, 0.0, 0.5]))


def test_a_mean_spine_y_of_exactly_0_3_is_not_z_up():
    # (0, 0.6, 0.8) and (0, 0, 1): the mean is (0, 0.3, 0.9), y a tie with the threshold.
    joints = _with_spines([0.0, 0.375, 0.5], [0.0, 0.0, 0.625])
    assert joints_to_hml263(joints).shape == (1, 263)
    with pytest.raises(ParameterError, match=re.escape(_ZUP)):
        joints_to_hml263(_with_spines([0.0, 0.37, 0.5], [0.0, 0.0, 0.625]))


def test_canonical_positions_refuses_z_up_input_by_default():
    z_up = _clip(_t_pose(), 3)[..., [0, 2, 1]] * [1.0, -1.0, 1.0]
    with pytest.raises(ParameterError, match=re.escape(_ZUP)):
        canonical_positions(z_up)


def test_a_zero_or_underflowing_spine_raises_no_floating_point_warning():
    # Frame 1: neck on the pelvis (0 / 0); frame 2: a spine of 1e-170 m whose squared length underflows (x / 0).
    joints = _with_spines([0.0, 0.5, 0.0], [0.0, 0.0, 0.0], [1e-170, 0.0, 0.0], [0.0, 0.5, 0.0])
    joints[2] -= [joints[2, 0, 0], 0.0, 0.0]
    joints[2, 12, 0] = 1e-170
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        features = joints_to_hml263(joints)
    assert features.shape == (3, 263) and np.isfinite(features).all()


# --- dtypes the compiled loops do not read ----------------------------------------------------------------------


def test_float16_joints_are_read_as_float64():
    pose = _t_pose().astype(np.float16)
    np.testing.assert_allclose(canonical_positions(_clip(pose, 3)), _clip(_on_floor(_t_pose()), 3), atol=1e-12)


def _standing_features(frames: int, dtype) -> np.ndarray:
    """Features of a body that does not move: root 1 m high, joint j at RIC (j / 8, 1 - j / 32, -j / 16)."""
    features = np.zeros((frames, 263), dtype=dtype)
    features[:, 3] = 1.0
    j = np.arange(1, 22)
    features[:, 4:67] = np.stack([j / 8, 1 - j / 32, -j / 16], axis=1).ravel()
    return features


def _standing_joints(frames: int) -> np.ndarray:
    j = np.arange(1, 22)
    body = np.stack([j / 8, 1 - j / 32, -j / 16], axis=1)
    return _clip(np.concatenate([[[0.0, 1.0, 0.0]], body]), frames)


def test_float16_features_are_decoded_in_float64():
    joints = hml263_to_joints(_standing_features(3, np.float16))
    assert joints.dtype == np.float64
    np.testing.assert_array_equal(joints, _standing_joints(3))


def test_float32_features_decode_to_float32_joints():
    joints = hml263_to_joints(_standing_features(3, np.float32))
    assert joints.dtype == np.float32
    np.testing.assert_array_equal(joints, _standing_joints(3))


# --- recover_root dtypes ----------------------------------------------------------------------------------------


def _walking_forward(frames: int, dtype) -> np.ndarray:
    features = np.zeros((frames, 263), dtype=dtype)
    features[:, 2] = 0.125                                                   # +z step in the heading frame
    features[:, 3] = 0.75
    return features


def test_recover_root_of_float32_numpy_features_is_float64():
    heading, root = recover_root(_walking_forward(4, np.float32))
    assert heading.dtype == np.float64 and root.dtype == np.float64
    np.testing.assert_array_equal(heading, 0.0)
    np.testing.assert_array_equal(root, [[0, 0.75, 0], [0, 0.75, 0.125], [0, 0.75, 0.25], [0, 0.75, 0.375]])


def test_recover_root_of_a_float32_tensor_stays_float32():
    heading, root = recover_root(torch.from_numpy(_walking_forward(4, np.float32)))
    assert heading.dtype == torch.float32 and root.dtype == torch.float32
    np.testing.assert_array_equal(root.numpy(), [[0, 0.75, 0], [0, 0.75, 0.125], [0, 0.75, 0.25], [0, 0.75, 0.375]])


# --- messages of the input checks -------------------------------------------------------------------------------


@pytest.mark.parametrize("threshold", [0.0, -0.002])
def test_a_non_positive_feet_threshold_is_refused_by_name(threshold):
    with pytest.raises(ParameterError, match=re.escape(f"feet_threshold must be a positive number, got {threshold!r}")):
        joints_to_hml263(_clip(_t_pose(), 3), feet_threshold=threshold)


@pytest.mark.parametrize("function", [hml263_to_joints, recover_root])
def test_a_tensor_of_the_wrong_width_is_refused_by_name(function):
    with pytest.raises(ParameterError, match=re.escape("features must have shape (..., T, 263), got (4, 262)")):
        function(torch.zeros(4, 262))


def test_foot_contacts_refuses_a_tensor_without_xyz_by_name():
    with pytest.raises(ParameterError, match=re.escape("positions must have shape (..., T, 3), got (4, 22, 2)")):
        foot_contacts(torch.zeros(4, 22, 2))


# --- foot contacts of a batch -----------------------------------------------------------------------------------


def test_foot_contacts_of_a_numpy_batch_are_float32_labels():
    # Sequence 0 stands still; sequence 1 moves every joint 0.05 m along x per frame (0.0025 m^2 > 0.002).
    still = _clip(_t_pose(), 4)
    moving = still + np.arange(4)[:, None, None] * [0.05, 0.0, 0.0]
    contacts = foot_contacts(np.stack([still, moving]).astype(np.float32))
    assert contacts.dtype == np.float32 and contacts.shape == (2, 3, 4)
    np.testing.assert_array_equal(contacts[0], 1.0)
    np.testing.assert_array_equal(contacts[1], 0.0)


# --- frame 0's turn reads frame 0 only --------------------------------------------------------------------------


def test_frame_0_is_turned_with_frame_0_alone():
    # Frame 1 crosses the arms at the collars so that the shoulders' left-right
    # vector cancels that of the hips: hips + shoulders has no horizontal part
    # (no facing direction for the correctly ordered heading), while the
    # reference's IK heading, shoulders minus hips, still has one.  Frame 0, a
    # T-pose, alone sets the canonical turn, so frame 0 stays the T-pose.
    lengths = HML_TARGET_BONE_LENGTHS
    frame1 = _t_pose()
    cos = (lengths[1] + lengths[2] - lengths[14]) / lengths[13]
    directions = {13: [-cos, np.sqrt(1.0 - cos * cos), 0.0], 14: [1.0, 0.0, 0.0]}
    for child in range(13, 22):
        direction = directions.get(child, T2M_RAW_OFFSETS[child])
        frame1[child] = frame1[T2M_PARENTS[child]] + np.asarray(direction) * lengths[child]
    across = frame1[2] - frame1[1] + frame1[17] - frame1[16]
    assert np.hypot(across[0], across[2]) < 1e-12
    joints = np.stack([_t_pose(), frame1, _t_pose()])
    np.testing.assert_allclose(canonical_positions(joints)[0], _on_floor(_t_pose()), atol=1e-12)
    assert np.isfinite(joints_to_hml263(joints)).all()


# --- the last check: non-finite features ------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore:invalid value encountered in divide:RuntimeWarning")
def test_a_smoothed_heading_that_cancels_out_is_reported_as_non_finite_features(monkeypatch):
    # A smoothed heading can only vanish by an exact cancellation of the Gaussian
    # sum, which no clip here produces; the smoothing is patched to give it on
    # frame 3.  Frame t's root channels use the headings of t and t + 1, so the
    # first non-finite frame is 2.
    import motionkit.features.humanml3d as humanml3d

    smooth = humanml3d.gaussian_filter1d

    def cancelling(values, *args, **kwargs):
        out = smooth(values, *args, **kwargs)
        if out.shape[-1] == 6:
            out[:, 3] = 0.0
        return out

    monkeypatch.setattr(humanml3d, "gaussian_filter1d", cancelling)
    message = "joints_to_hml263 produced non-finite features from frame 2: degenerate input"
    with pytest.raises(ParameterError, match=f"^{re.escape(message)}$"):
        joints_to_hml263(_clip(_t_pose(), 6))
