"""Pinned behaviours of the feature code that survived mutation testing (issue 16).

Every expectation here comes from a closed form, a stored reference output of
HumanML3D, or an independent computation written out in the test -- never from
the function under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError as ParameterError_
from motionkit.features import canonical_positions, foot_contacts, joints_to_hml263, kinetic_features

#: SMPL kinematic tree (first 22 joints), written out here so the tests do not
#: borrow the implementation's table.
SMPL22_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
#: HumanML3D 263 layout: the last four channels are the foot contacts.
CONTACT_CHANNELS = slice(259, 263)
#: Left ankle, left toe, right ankle, right toe (HumanML3D ``fid_l``, ``fid_r``).
FOOT_JOINTS = [7, 10, 8, 11]


# --- kinetic_features honours fps ---------------------------------------------------------------

def _frame_times(n_frames: int, fps: float) -> np.ndarray:
    return np.arange(n_frames, dtype=np.float64) / fps


@pytest.mark.parametrize("fps", [20.0, 60.0])
def test_kinetic_velocity_energies_of_constant_velocity_at_any_fps(fps):
    # p(t) = p0 + v t sampled at the stated rate: every windowed velocity is v,
    # so E_h = vx^2 + vz^2 and E_v = vy^2 whatever the frame rate.
    velocity = np.array([[0.6, -0.4, 1.1], [0.0, 2.0, 0.0], [-1.5, 0.3, 0.2]])
    start = np.array([[0.1, 0.9, -0.2], [0.0, 1.2, 0.0], [0.3, 0.5, 0.7]])
    t = _frame_times(31, fps)
    joints = start[None] + t[:, None, None] * velocity[None]
    features = kinetic_features(joints, fps=fps, variant="corrected").reshape(-1, 3)
    np.testing.assert_allclose(features[:, 0], velocity[:, 0] ** 2 + velocity[:, 2] ** 2, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(features[:, 1], velocity[:, 1] ** 2, rtol=1e-5, atol=1e-6)
    # No acceleration: the corrected third channel is zero.
    np.testing.assert_allclose(features[:, 2], 0.0, atol=1e-4)


@pytest.mark.parametrize("fps", [20.0, 60.0])
def test_kinetic_corrected_energy_of_constant_acceleration_at_any_fps(fps):
    # p(t) = a t^2 / 2: the true second difference is a at every frame, so the
    # corrected E_a is |a| (m/s^2); a fixed 1/60 s frame time would give 9 |a| at 20 FPS.
    acceleration = np.array([[0.0, -9.81, 0.0], [1.0, 2.0, -2.0]])
    t = _frame_times(25, fps)
    joints = 0.5 * t[:, None, None] ** 2 * acceleration[None]
    features = kinetic_features(joints, fps=fps, variant="corrected").reshape(-1, 3)
    np.testing.assert_allclose(features[:, 2], np.linalg.norm(acceleration, axis=1), rtol=1e-6)


@pytest.mark.parametrize("fps", [20.0, 60.0])
def test_kinetic_reference_energy_of_a_static_joint_is_the_precedence_bug_closed_form(fps):
    # The reference computes ((p[k+1]-p[k])/dt - (p[k] - p[k-1]/dt)) / dt; for a
    # joint at rest at p this is p (1/dt^2 - 1/dt), so E_a = |p| (fps^2 - fps).
    position = np.array([[0.3, 1.2, -0.4], [0.0, 0.0, 2.0]])
    joints = np.broadcast_to(position, (12, 2, 3)).copy()
    features = kinetic_features(joints, fps=fps).reshape(-1, 3)
    np.testing.assert_allclose(features[:, 2], np.linalg.norm(position, axis=1) * (fps**2 - fps), rtol=1e-6)
    np.testing.assert_array_equal(features[:, :2], 0.0)


# --- foot contacts --------------------------------------------------------------------------------

def test_foot_contacts_default_threshold_reproduces_released_humanml3d_contacts(humanml3d_dir):
    # new_joints/012314.npy is the released (canonical, retargeted) motion and
    # new_joint_vecs/012314.npy its released features, made by the reference
    # code with feet_thre = 0.002.  The last contact row needs a frame that
    # new_joints does not keep.
    positions = np.load(humanml3d_dir / "new_joints" / "012314.npy")
    released = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")[:, CONTACT_CHANNELS]
    contacts = foot_contacts(positions)
    assert contacts.shape == (len(positions) - 1, 4)
    np.testing.assert_array_equal(contacts, released[: len(positions) - 1])
    assert 0 < contacts.sum() < contacts.size


def test_foot_contacts_default_threshold_matches_joints_to_hml263(humanml3d_dir):
    # The public helper with its defaults labels the positions that
    # joints_to_hml263 encodes exactly as the 263 vector's contact channels
    # (on this walking clip a threshold of 0.003 would change 19 labels).
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:, :22]
    features = joints_to_hml263(joints)
    contacts = foot_contacts(canonical_positions(joints))
    np.testing.assert_array_equal(contacts, features[:, CONTACT_CHANNELS])
    # Independent count of the squared per-frame displacements below 0.002.
    positions = canonical_positions(joints)[:, FOOT_JOINTS]
    squared_step = np.einsum("tjc,tjc->tj", np.diff(positions, axis=0), np.diff(positions, axis=0))
    np.testing.assert_array_equal(contacts, (squared_step < 0.002).astype(np.float32))


def test_foot_contact_threshold_is_strict():
    # Steps of exactly sqrt(threshold) are moving (HumanML3D: ``< feet_thre``).
    threshold = 0.25  # 0.5 ** 2, exact in binary
    x_steps = np.array([0.5, 0.25, 0.0, -0.5, 0.5])
    joints = np.zeros((len(x_steps) + 1, 22, 3))
    joints[1:, :, 0] = np.cumsum(x_steps)[:, None]
    contacts = foot_contacts(joints, threshold=threshold)
    expected = np.array([0.0, 1.0, 1.0, 0.0, 0.0], dtype=np.float32)
    np.testing.assert_array_equal(contacts, np.repeat(expected[:, None], 4, axis=1))


# --- float64 input keeps float64 precision --------------------------------------------------------

def _bones(positions: np.ndarray) -> np.ndarray:
    return positions[:, 1:] - positions[:, SMPL22_PARENTS[1:]]


def test_canonical_positions_keep_float64_precision(humanml3d_dir, rng):
    # Real joints plus a 1e-9 m perturbation, so the input is not float32-representable.
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:, :22].astype(np.float64)
    joints += rng.normal(scale=1e-9, size=joints.shape)
    canonical = canonical_positions(joints)
    assert canonical.dtype == np.float64

    # Retargeting keeps every bone direction; the canonical frame is a yaw
    # about +y, which leaves the y component of each unit direction unchanged.
    bones_in, bones_out = _bones(joints), _bones(canonical)
    dir_in = bones_in / np.linalg.norm(bones_in, axis=-1, keepdims=True)
    lengths_out = np.linalg.norm(bones_out, axis=-1)
    np.testing.assert_allclose(bones_out[..., 1] / lengths_out, dir_in[..., 1], rtol=0, atol=1e-12)
    # ... and gives every bone one length for the whole clip.
    np.testing.assert_allclose(lengths_out, np.broadcast_to(lengths_out[:1], lengths_out.shape), rtol=1e-12)
    # Those lengths are the target skeleton of the released data (float32 there).
    released = np.load(humanml3d_dir / "new_joints" / "012314.npy").astype(np.float64)
    np.testing.assert_allclose(lengths_out[0], np.linalg.norm(_bones(released[:1]), axis=-1)[0], rtol=1e-5)
    # Floor and frame-0 root placement are exact.
    assert canonical[..., 1].min() == 0.0
    np.testing.assert_array_equal(canonical[0, 0, [0, 2]], 0.0)



def test_split_hml263_names_the_expected_shape():
    from motionkit.features import split_hml263

    with pytest.raises(ValueError, match=r"263.*\(4, 262\)"):
        split_hml263(np.zeros((4, 262)))


def test_kinetic_accepts_the_three_frame_minimum():
    # Three frames of constant velocity (1, 0, 2) m/s at 30 FPS: E_h = 1 + 4, E_v = 0.
    t = _frame_times(3, 30.0)
    joints = (t[:, None] * np.array([1.0, 0.0, 2.0]))[:, None, :]
    np.testing.assert_allclose(kinetic_features(joints, fps=30.0, variant="corrected"), [5.0, 0.0, 0.0], atol=1e-5)


def test_kinetic_z_up_axis_swaps_vertical_channel():
    # The same constant velocity read with z up: vertical speed is v_z.
    t = _frame_times(10, 20.0)
    joints = (t[:, None] * np.array([1.0, 3.0, 2.0]))[:, None, :]
    np.testing.assert_allclose(kinetic_features(joints, fps=20.0, up_axis="z", variant="corrected")[:2],
                               [1.0 + 9.0, 4.0], rtol=1e-5)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"variant": "fast"}, r"\bvariant\b.*'fast'"),
        ({"up_axis": "x"}, r"\bup_axis\b.*'x'"),
    ],
)
def test_kinetic_bad_options_are_named(options, message):
    from motionkit import ParameterError

    with pytest.raises(ParameterError, match=message):
        kinetic_features(np.zeros((5, 2, 3)), **options)


# --- joints_to_hml263 input checks ----------------------------------------------------------------

@pytest.fixture(scope="module")
def walking(humanml3d_dir):
    return np.load(humanml3d_dir / "joints" / "000021.npy")[:40, :22]


@pytest.mark.parametrize(
    ("transform", "message"),
    [
        (lambda j: j * 100.0, r"centimetres"),
        (lambda j: j * 0.1, r"joint order"),
        (lambda j: j[..., [0, 2, 1]],
         r"z-up.*in most frames\); expected y-up: convert with joints\[\.\.\., \[0, 2, 1\]\] \* \[1, 1, -1\] "
         r"\(or pass check_up_axis=False for a clip"),
        (lambda j: j[:, :21], r"\b22\b"),
        (lambda j: j[:1], r"\b2\b"),
    ],
)
def test_joints_to_hml263_refuses_implausible_input(walking, transform, message):
    from motionkit import ParameterError

    with pytest.raises(ParameterError, match=message):
        joints_to_hml263(transform(walking))


def test_legs_between_the_bounds_are_accepted(walking):
    # Leg lengths (hip-knee-ankle) of 0.25 m and 2.5 m are inside the plausible 0.2-3 m range.
    right_leg = sum(np.linalg.norm(walking[0, c] - walking[0, p]) for p, c in ((2, 5), (5, 8)))
    for leg in (0.25, 2.5):
        assert joints_to_hml263(walking * (leg / right_leg)).shape == (39, 263)
    from motionkit import ParameterError

    for leg in (0.15, 3.5):
        with pytest.raises(ParameterError, match="implausible bone lengths"):
            joints_to_hml263(walking * (leg / right_leg))


def test_z_up_check_can_be_switched_off(walking):
    lying = walking[..., [0, 2, 1]]
    assert joints_to_hml263(lying, check_up_axis=False).shape == (39, 263)
    assert canonical_positions(lying, check_up_axis=False).shape == (40, 22, 3)


@pytest.mark.parametrize("function", [joints_to_hml263, canonical_positions])
def test_unknown_variant_is_named(walking, function):
    from motionkit import ParameterError

    with pytest.raises(ParameterError, match=r"\bvariant\b.*'mdm'"):
        function(walking, variant="mdm")


# --- foot_contacts input handling ---------------------------------------------------------------

def test_foot_contacts_of_float32_input_are_decided_in_float64():
    # A float32 step whose squared length is above 0.002 in exact (float64)
    # arithmetic but below it when summed in float32.
    step = np.array([0.035474542528390884, 0.0140796834602952, 0.023309212177991867], dtype=np.float32)
    assert float(np.sum(step.astype(np.float64) ** 2)) > 0.002 and np.sum(step * step) < np.float32(0.002)
    joints = np.zeros((2, 12, 3), dtype=np.float32)
    joints[1, FOOT_JOINTS] = step
    np.testing.assert_array_equal(foot_contacts(joints), [[0.0, 0.0, 0.0, 0.0]])


def test_foot_contacts_need_twelve_joints_and_two_frames():
    from motionkit import ParameterError

    assert foot_contacts(np.zeros((2, 12, 3))).shape == (1, 4)
    with pytest.raises(ParameterError, match=r"\b12\b"):
        foot_contacts(np.zeros((5, 11, 3)))
    with pytest.raises(ParameterError, match=r"\b2\b"):
        foot_contacts(np.zeros((1, 12, 3)))


# --- recover_root ---------------------------------------------------------------------------------

def test_recover_root_reproduces_released_root_trajectory(humanml3d_dir):
    from motionkit.features import recover_root

    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    released = np.load(humanml3d_dir / "new_joints" / "012314.npy")  # recover_from_ric of the features
    heading, root = recover_root(features)
    assert heading.shape == (170,) and root.shape == (170, 3)
    np.testing.assert_allclose(root, released[:, 0], atol=2e-5)
    # The heading is the running sum of the stored rotation velocities.
    np.testing.assert_allclose(heading[1:], np.cumsum(features[:-1, 0].astype(np.float64)), atol=1e-6)
    assert heading[0] == 0.0


@pytest.mark.parametrize("variant", ["humanml3d", "fixed"])
def test_recover_root_of_a_steady_turn_equals_scipy_rotations(variant):
    from scipy.spatial.transform import Rotation

    from motionkit.features import recover_root

    # Constant half-angle rate w and constant local velocity (vx, vz); height 0.9.
    n, w, v = 30, 0.05, np.array([0.02, 0.0, 0.07])
    features = np.zeros((n, 263))
    features[:, 0], features[:, 1], features[:, 2], features[:, 3] = w, v[0], v[2], 0.9
    heading, root = recover_root(features, variant=variant)
    np.testing.assert_allclose(heading, w * np.arange(n), atol=1e-12)
    # Step t -> t + 1 is the local velocity turned by -2 heading of frame t
    # ("fixed") or of frame t + 1 (the reference).
    frames = np.arange(n - 1) + (0 if variant == "fixed" else 1)
    steps = Rotation.from_rotvec(np.outer(-2 * w * frames, [0.0, 1.0, 0.0])).apply(v)
    expected = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    expected[:, 1] = 0.9
    np.testing.assert_allclose(root, expected, atol=1e-12)
    # Leading batch axes are kept.
    _, batched = recover_root(np.stack([features, features]), variant=variant)
    np.testing.assert_allclose(batched, np.stack([root, root]), atol=1e-15)


def test_recover_root_refuses_unknown_variant():
    from motionkit import ParameterError
    from motionkit.features import recover_root

    with pytest.raises(ParameterError, match=r"\bvariant\b.*'mdm'"):
        recover_root(np.zeros((3, 263)), variant="mdm")


# --- mean_std -------------------------------------------------------------------------------------

def test_mean_std_skips_every_nan_sequence_with_a_warning():
    from motionkit.features import mean_std

    first, second = np.zeros((2, 263)), np.full((3, 263), 5.0)
    broken = np.zeros((4, 263))
    broken[1, 7] = np.nan
    with pytest.warns(UserWarning, match=r"sequence 1 contains NaN and is left out"):
        mean, _ = mean_std([first, broken, second])
    np.testing.assert_allclose(mean, 3.0)  # (2 * 0 + 3 * 5) / 5 frames
    with pytest.raises(ParameterError_, match=r"^mean_std needs at least one sequence without NaN$"):
        with pytest.warns(UserWarning, match="sequence 0"):
            mean_std([broken])
    with pytest.raises(ParameterError_, match=r"sequence 0 contains NaN"):
        mean_std([broken], skip_nan=False)


# --- IK rotations of a bone pointing against its rest direction -----------------------------------

def _rotation_from_6d(six: np.ndarray) -> np.ndarray:
    """Rotation matrix from its first two columns (HumanML3D's 6D layout: column 0, then column 1)."""
    c1, c2 = six[:3], six[3:]
    return np.stack([c1, c2, np.cross(c1, c2)], axis=1)


def test_ik_rotation_of_a_bone_opposite_its_rest_direction(walking):
    # The left thigh (bone 3: left hip -> left knee, rest direction -y) points
    # straight up on every frame.  At frame 0 the root rotation is the identity,
    # so swing(left hip) = R(bone 0) and swing(left knee) = R(bone 0) R(bone 3),
    # which must take the rest directions (+x and -y, HumanML3D's t2m_raw_offsets)
    # onto the bones of the canonical positions.
    joints = walking.astype(np.float64).copy()
    thigh = np.linalg.norm(joints[0, 4] - joints[0, 1])
    joints[:, 4] = joints[:, 1] + [0.0, thigh, 0.0]
    features = joints_to_hml263(joints)
    assert np.all(np.isfinite(features))
    canonical = canonical_positions(joints)[0]
    r_hip = _rotation_from_6d(features[0, 67:73].astype(np.float64))
    r_knee = r_hip @ _rotation_from_6d(features[0, 67 + 18 : 67 + 24].astype(np.float64))
    hip_dir = (canonical[1] - canonical[0]) / np.linalg.norm(canonical[1] - canonical[0])
    np.testing.assert_allclose(r_hip @ [1.0, 0.0, 0.0], hip_dir, atol=1e-5)
    np.testing.assert_allclose(r_knee @ [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(r_knee.T @ r_knee, np.eye(3), atol=1e-5)


def test_root_trajectory_is_scaled_by_the_frame_0_leg_ratio(walking, humanml3d_dir):
    # Retargeting scales the root trajectory by target leg / source leg
    # (right thigh + shin) measured on frame 0 only: a longer shin on frame 1
    # must not change the scale.  The target leg comes from the released
    # (retargeted) HumanML3D positions.
    joints = walking.astype(np.float64).copy()
    joints[1, 8] += [0.0, -0.1, 0.0]
    released = np.load(humanml3d_dir / "new_joints" / "012314.npy").astype(np.float64)[0]
    target_leg = np.linalg.norm(released[5] - released[2]) + np.linalg.norm(released[8] - released[5])
    source_leg = np.linalg.norm(joints[0, 5] - joints[0, 2]) + np.linalg.norm(joints[0, 8] - joints[0, 5])
    canonical = canonical_positions(joints)
    # Horizontal root displacements are scaled, then turned about +y (length kept).
    moved = np.linalg.norm((canonical[1:, 0] - canonical[0, 0])[:, [0, 2]], axis=1)
    source = np.linalg.norm((joints[1:, 0] - joints[0, 0])[:, [0, 2]], axis=1)
    np.testing.assert_allclose(moved, source * target_leg / source_leg, rtol=1e-5, atol=1e-7)


def _rotate_about_x(joints, degrees):
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("x", degrees, degrees=True).apply(joints.reshape(-1, 3)).reshape(joints.shape)


def test_z_up_check_uses_the_pelvis_to_neck_direction(walking):
    # Lying (z-up) clip with the left collar and the left hip moved off the
    # spine: only pelvis (0) -> neck (12) decides.
    from motionkit import ParameterError

    lying = walking.astype(np.float64)[..., [0, 2, 1]].copy()
    lying[:, 13] = lying[:, 0] + [0.0, 0.5, 0.0]
    lying[:, 1] = lying[:, 12] - [0.0, 0.5, 0.0]
    with pytest.raises(ParameterError, match="z-up"):
        joints_to_hml263(lying)


def test_z_up_check_thresholds(walking):
    # Tilting the upright clip about x moves the mean spine direction from y
    # towards z; it is refused only when |z| > 0.8 *and* |y| < 0.3.
    from motionkit import ParameterError

    def mean_spine(joints):
        spine = joints[:, 12] - joints[:, 0]
        return (spine / np.linalg.norm(spine, axis=1, keepdims=True)).mean(axis=0)

    for degrees, refused in ((60.0, False), (76.0, True)):
        tilted = _rotate_about_x(walking.astype(np.float64), degrees)
        y, z = np.abs(mean_spine(tilted)[1:])
        assert z > 0.8 and (y < 0.3) == refused, (degrees, y, z)
        if refused:
            with pytest.raises(ParameterError, match="z-up"):
                joints_to_hml263(tilted)
        else:
            assert joints_to_hml263(tilted).shape == (39, 263)
