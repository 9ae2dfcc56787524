"""SMPL fitting, judged by the worst frame: exact on SMPL-representable motions (real AIST++ fits, fast
spins, jumps, floor work, near-straight limbs), the least-squares optimum elsewhere, the twist
convention, shape, the torch backend and parameter resampling.

Every expectation comes from outside motionkit's fit: joints and errors by the independent FK of
``tests/independent_fk.py``, rotations by a per-joint scipy construction, optima by
``scipy.optimize.least_squares``, slerp by ``scipy.spatial.transform.Slerp``.
"""

import dataclasses

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation, Slerp

from motionkit.body.warm_start import BONE_OF_JOINT, hml263_warm_start
from motionkit.body import (SMPL_MALE_REST_JOINTS, fit_smpl, frame_ranges, load_body_model, resample_smpl_params,
                            safe_load_pickle, smpl_joints)
from motionkit.convert.demo import make_aist_corpus
from motionkit.exceptions import ParameterError
from motionkit.features import HML263_LAYOUT, joints_to_hml263
from motionkit.skeleton import SMPL_PARENTS as SMPL_PARENTS_24
from motionkit.skeleton import T2M_PARENTS
from motionkit.synthetic import HARD_MOTION_KINDS, hard_smpl_motion
from motionkit_cli.main import cli
from click.testing import CliRunner
from independent_fk import reference_fk
from test_body_model_files import synthetic_model

REST = np.asarray(SMPL_MALE_REST_JOINTS)
PARENTS_24 = np.r_[T2M_PARENTS, 20, 21]
SINGLE_CHILD = {1: 4, 2: 5, 3: 6, 4: 7, 5: 8, 6: 9, 7: 10, 8: 11, 12: 15, 13: 16, 14: 17, 16: 18, 17: 19, 18: 20,
                19: 21}
LEAVES = [10, 11, 15, 20, 21, 22, 23]


def smooth_smpl_motion(rng, num_frames=80):
    """Known SMPL parameters: smoothed random poses, a turning and walking root (FK by scipy)."""
    poses = gaussian_filter1d(rng.normal(0, 1.2, (num_frames, 24, 3)), 4, axis=0)
    poses[:, 0, 1] += np.linspace(0, 2.5, num_frames)  # a turn of 2.5 rad
    trans = np.cumsum(rng.normal(0, 0.01, (num_frames, 3)), axis=0) + [0.3, 0.9, -0.2]
    joints = reference_fk(poses, SMPL_MALE_REST_JOINTS, np.asarray(T2M_PARENTS.tolist() + [20, 21]), trans)
    return joints[:, :22]


def hard_joints(kind, num_frames=120, seed=0, rest=REST):
    poses, trans = hard_smpl_motion(kind, num_frames, seed=seed)
    return reference_fk(poses, rest, PARENTS_24, trans)[:, :22], poses


def independent_errors_mm(fit, joints, rest=REST):
    """(T, 22) distances of the FK of the returned parameters (independent FK) to the input, mm."""
    fitted = reference_fk(fit.poses.reshape(-1, 24, 3)[:, :22], rest, T2M_PARENTS, fit.translation)
    return 1000 * np.linalg.norm(fitted - joints, axis=-1)


def world_rotations(poses):
    """World rotations (scipy) of the 22 joints of local axis-angle poses (T, >=22, 3)."""
    world = []
    for joint in range(22):
        local = Rotation.from_rotvec(poses[:, joint])
        world.append(local if joint == 0 else world[T2M_PARENTS[joint]] * local)
    return world


def group_errors(original, refitted, variant):
    a, b = joints_to_hml263(original, variant=variant), joints_to_hml263(refitted, variant=variant)
    return {name: float(np.abs(a[:, group] - b[:, group]).mean()) for name, group in HML263_LAYOUT.items()}


def test_fit_recovers_synthetic_smpl_motions(rng):
    joints = smooth_smpl_motion(rng)
    fit = fit_smpl(joints)
    errors = independent_errors_mm(fit, joints)
    assert errors.max() < 1e-6  # mm: float level, on every frame and joint
    np.testing.assert_allclose(fit.errors_mm, errors, atol=1e-9)
    np.testing.assert_allclose(fit.joint_error_mm, errors.mean(axis=0), atol=1e-9)
    assert np.all(fit.poses.reshape(-1, 24, 3)[:, LEAVES] == 0)  # leaves are not fitted
    assert fit.frames_per_second > 0 and fit.refined_frames == 0


@pytest.mark.parametrize("kind", HARD_MOTION_KINDS)
def test_every_frame_of_a_hard_smpl_motion_is_exact(kind):
    # The former solver left 120-260 mm on these (docs/export.md); exact joints need no iteration.
    joints, _ = hard_joints(kind)
    fit = fit_smpl(joints)
    assert independent_errors_mm(fit, joints).max() < 1e-6
    assert fit.refined_frames == 0 and fit.worst_error_mm < 1e-6 and len(fit.frames_above(0.001)) == 0


def test_every_frame_of_the_real_aistpp_fits_is_exact_and_the_263_round_trips(aistpp_dir):
    # gBR_sBM_cAll_d04_mBR2_ch08 at 20 FPS: the former solver's worst frame was 55 mm (20 frames > 10 mm).
    for path in sorted((aistpp_dir / "motions").glob("*.pkl")):
        data = safe_load_pickle(path)
        poses = data["smpl_poses"].astype(np.float64).reshape(-1, 24, 3)
        trans = data["smpl_trans"].astype(np.float64) / data["smpl_scaling"].astype(np.float64)
        joints60 = reference_fk(poses, REST, PARENTS_24, trans)[:, :22]
        for joints in (joints60[::3], joints60):  # 20 FPS as the converter, and the 60 FPS original
            fit = fit_smpl(joints)
            assert independent_errors_mm(fit, joints).max() < 1e-6, path.name
        errors = group_errors(joints60[::3], fit_smpl(joints60[::3]).joints(), "fixed")
        assert max(errors.values()) < 1e-5, errors


def test_the_263_warm_start_is_the_swing_of_the_bones(rng):
    # hml263_warm_start (the former fit's start) serves `motionkit export bvh --rotations ik`.
    joints = smooth_smpl_motion(rng, 40)
    poses, trans = hml263_warm_start(joints, SMPL_MALE_REST_JOINTS)
    warm = reference_fk(poses, SMPL_MALE_REST_JOINTS, T2M_PARENTS, trans)
    # Bones that orient their parent joint keep the input's direction exactly (swing), on every
    # frame the 263 has (it drops the last one, which repeats the rotations before it).
    for joint, bone in enumerate(BONE_OF_JOINT):
        if bone > 0:
            ours, target = warm[:-1, bone] - warm[:-1, joint], joints[:-1, bone] - joints[:-1, joint]
            cosine = (ours * target).sum(-1) / np.linalg.norm(ours, axis=-1) / np.linalg.norm(target, axis=-1)
            assert cosine.min() > 1 - 1e-8, joint
    np.testing.assert_allclose(warm[:, 0], joints[:, 0], atol=1e-12)
    assert 1000 * np.linalg.norm(warm - joints, axis=-1).mean() > 5.0  # swing only: no pelvis tilt, no twist


def _expected_world(joints, true_world):
    """The fit's rotation convention, built independently: pelvis and spine3 as the true body (three bones
    see all of their rotation); every other joint with a child turns its rest bone onto the observed bone by
    the smallest rotation in its parent's frame (no twist); leaves keep their parent's rotation."""
    world = {}
    for joint in range(22):
        parent = T2M_PARENTS[joint]
        if joint in (0, 9):
            world[joint] = true_world[joint]
        elif joint in SINGLE_CHILD:
            child = SINGLE_CHILD[joint]
            rest_bone = REST[child] - REST[joint]
            seen = world[parent].inv().apply(joints[:, child] - joints[:, joint])
            axis = np.cross(rest_bone, seen)
            sine = np.linalg.norm(axis, axis=-1)
            angle = np.arctan2(sine, seen @ rest_bone)
            world[joint] = world[parent] * Rotation.from_rotvec(axis / sine[:, None] * angle[:, None])
        else:
            world[joint] = world[parent]
    return world


@pytest.mark.parametrize("kind", ["floor", "spin"])
def test_fitted_rotations_are_the_true_pelvis_and_spine3_and_twist_free_swings(kind):
    # Pins the rotations themselves, which the joint error cannot see (a twist about a bone leaves every
    # joint in place): e.g. a regulariser pulling towards zero instead of the IK would move them.
    joints, poses = hard_joints(kind, num_frames=60, seed=1)
    fit = fit_smpl(joints)
    fitted = world_rotations(fit.poses.reshape(-1, 24, 3))
    expected = _expected_world(joints, world_rotations(poses))
    for joint in range(22):
        angle = (expected[joint].inv() * fitted[joint]).magnitude()
        assert angle.max() < 1e-8, (joint, angle.max())


def _off_body_joints(rng, num_frames=40):
    """Joints no SMPL MALE body takes: another skeleton's bone lengths (x0.92-1.08) and 3 mm noise."""
    scale = rng.uniform(0.92, 1.08, 22)
    other = REST[:22].copy()
    for joint in range(1, 22):
        other[joint] = other[T2M_PARENTS[joint]] + scale[joint] * (REST[joint] - REST[T2M_PARENTS[joint]])
    joints, _ = hard_joints("jump", num_frames, seed=2, rest=np.vstack([other, REST[22:]]))
    return joints + rng.normal(0, 0.003, joints.shape)


def test_frames_the_ik_cannot_place_reach_the_least_squares_optimum_without_twist(rng):
    joints = _off_body_joints(rng)
    fit = fit_smpl(joints)
    assert fit.refined_frames == len(joints) and 5 < fit.worst_error_mm < 100
    errors = independent_errors_mm(fit, joints)
    np.testing.assert_allclose(fit.errors_mm, errors, atol=1e-9)
    poses = fit.poses.reshape(-1, 24, 3)
    for joint, child in SINGLE_CHILD.items():  # the refined frames keep the IK's convention: no twist
        axis = (REST[child] - REST[joint]) / np.linalg.norm(REST[child] - REST[joint])
        assert np.abs(poses[:, joint] @ axis).max() < 1e-9, joint
    for frame in np.argsort(fit.frame_error_mm)[-2:]:  # an independent optimiser cannot do better
        def residual(x, frame=frame):
            return (reference_fk(x[:66].reshape(1, 22, 3), REST, T2M_PARENTS, x[None, 66:]) - joints[frame]).ravel()

        start = np.r_[poses[frame, :22].ravel(), fit.translation[frame]]
        best = least_squares(residual, start, xtol=1e-14, ftol=1e-14, gtol=1e-14)
        ours = np.sum(residual(start) ** 2)
        assert ours <= np.sum(best.fun ** 2) * (1 + 1e-9), frame


def test_shape_is_fitted_with_a_body_model(tmp_path, rng):
    np.savez(tmp_path / "SMPL_NEUTRAL.npz", **synthetic_model(rng))
    # A human-sized body: SMPL MALE's rest joints moved by the file's random shape directions.
    body = dataclasses.replace(load_body_model(tmp_path / "SMPL_NEUTRAL.npz"), template_joints=SMPL_MALE_REST_JOINTS)
    betas = rng.normal(0, 1.5, 10)
    poses = gaussian_filter1d(rng.normal(0, 0.8, (30, 24, 3)), 3, axis=0)
    trans = rng.normal(0, 0.01, (30, 3))
    joints = smpl_joints(poses, translation=trans, rest_joints=body.rest_joints(betas))[:, :22]
    rigid = fit_smpl(joints, body_model=body)
    shaped = fit_smpl(joints, body_model=body, num_betas=10, shape_prior=0.0)
    assert shaped.worst_error_mm < 1e-3 < 1.0 < rigid.worst_error_mm
    np.testing.assert_allclose(shaped.betas, betas, atol=1e-6)
    np.testing.assert_allclose(shaped.rest_joints, body.rest_joints(shaped.betas)[:22], atol=1e-12)
    rest = body.rest_joints(shaped.betas)[:22]
    np.testing.assert_allclose(shaped.errors_mm, independent_errors_mm(shaped, joints, rest), atol=1e-9)


#: Shape directions of a synthetic model that changes body proportions: each scales a group of bones
#: (child joint -> sign) by 10 % per unit, as the first betas of a real model roughly do.
BONE_GROUPS = (
    {4: 1, 5: 1, 7: 1, 8: 1},  # legs
    {18: 1, 19: 1, 20: 1, 21: 1},  # arms
    {3: 1, 6: 1, 9: 1},  # spine
    {12: 1, 15: 1},  # neck and head
    {13: 1, 14: 1, 16: 1, 17: 1},  # shoulders
    {1: 1, 2: 1},  # hips
    {10: 1, 11: 1},  # feet
    {4: 1, 5: 1, 7: -1, 8: -1},  # thighs against shins
    {4: 1, 7: 1, 18: 1, 20: 1, 5: -1, 8: -1, 19: -1, 21: -1},  # left against right
    {13: 1, 14: 1, 16: -1, 17: -1},  # collars against shoulders
)


def _scaled_rest(scales):
    """SMPL MALE's rest joints (24) with bone c scaled by ``scales[c]``."""
    rest = REST.copy()
    for joint in range(1, 24):
        parent = SMPL_PARENTS_24[joint]
        rest[joint] = rest[parent] + scales[joint] * (REST[joint] - REST[parent])
    return rest


def _bone_group_model_file(path, rng):
    """A synthetic SMPL file (random regressor and mesh) whose rest joints are SMPL MALE's and whose shape
    directions move them as BONE_GROUPS say (vertices solved for by least norm through the regressor)."""
    model = synthetic_model(rng)
    directions = np.stack([_scaled_rest(1 + 0.1 * np.array([group.get(c, 0) for c in range(24)])) - REST
                           for group in BONE_GROUPS], axis=-1)
    model["v_template"] = np.linalg.lstsq(model["J_regressor"], REST, rcond=None)[0]
    flat = np.linalg.lstsq(model["J_regressor"], directions.reshape(24, -1), rcond=None)[0]
    model["shapedirs"] = flat.reshape(-1, 3, len(BONE_GROUPS))
    np.savez(path, **model)
    return path


def test_the_humanml3d_target_skeleton_is_fitted_with_a_body_model(humanml3d_dir, tmp_path, rng):
    # The skeleton every HumanML3D motion is retargeted to: the bone lengths of 000021's first frame.
    first = np.load(humanml3d_dir / "joints" / "000021.npy")[0, :22]
    lengths = np.linalg.norm(first[1:] - first[T2M_PARENTS[1:]], axis=-1)
    scales = np.ones(24)
    scales[1:22] = lengths / np.linalg.norm(REST[1:22] - REST[T2M_PARENTS[1:]], axis=-1)
    target = _scaled_rest(scales)
    joints = np.concatenate([hard_joints(kind, 60, seed=4, rest=target)[0] for kind in HARD_MOTION_KINDS])
    body = load_body_model(_bone_group_model_file(tmp_path / "SMPL_NEUTRAL.npz", rng))
    rigid = fit_smpl(joints)  # no model: SMPL MALE's bones, up to 4.7 mm shorter, add up along the chains
    shaped = fit_smpl(joints, body_model=body, num_betas=10)
    rest = body.rest_joints(shaped.betas)[:22]
    errors = independent_errors_mm(shaped, joints, rest)
    assert errors.max() < 5.0 and errors.max() < rigid.worst_error_mm / 4  # measured: 1.1 mm, 9.1 mm
    assert 5.0 < independent_errors_mm(rigid, joints).max() < 20.0
    fitted = np.linalg.norm(rest[1:] - rest[T2M_PARENTS[1:]], axis=-1)
    assert np.abs(fitted - lengths).max() < 0.002  # every bone within 2 mm of 000021's


def test_fit_rejects_bad_input():
    joints = np.zeros((5, 22, 3)) + SMPL_MALE_REST_JOINTS[:22]
    with pytest.raises(ParameterError, match="needs a body_model"):
        fit_smpl(joints, num_betas=3)
    with pytest.raises(ParameterError, match="22"):
        fit_smpl(np.zeros((5, 10, 3)))
    with pytest.raises(ParameterError, match="backend must be"):
        fit_smpl(joints, backend="jax")
    for tolerance in (0.0, -1.0, float("nan"), "1"):
        with pytest.raises(ParameterError, match="tolerance must be"):
            fit_smpl(joints, tolerance=tolerance)
    with pytest.raises(ParameterError, match="max_evaluations must be"):
        fit_smpl(joints, max_evaluations=-1)
    with pytest.warns(FutureWarning, match="smoothness has no effect"):
        fit_smpl(joints, smoothness=0.01)


def test_frame_ranges():
    assert frame_ranges([]) == []
    assert frame_ranges([7]) == [(7, 7)]
    assert frame_ranges(np.array([0, 1, 2, 5, 6, 9])) == [(0, 2), (5, 6), (9, 9)]


def test_parameters_are_slerped_to_another_frame_rate(rng):
    poses = gaussian_filter1d(rng.normal(0, 1.5, (7, 72)), 1, axis=0)
    trans = rng.normal(0, 1, (7, 3))
    out_poses, out_trans = resample_smpl_params(poses, trans, 20, 60)
    assert out_poses.shape == (19, 72) and out_trans.shape == (19, 3)
    assert np.array_equal(out_poses[::3], poses) and np.array_equal(out_trans[::3], trans)
    for joint in range(24):
        slerp = Slerp(np.arange(7) * 3.0, Rotation.from_rotvec(poses[:, 3 * joint:3 * joint + 3]))
        expected = slerp(np.arange(19.0))
        angle = (expected.inv() * Rotation.from_rotvec(out_poses[:, 3 * joint:3 * joint + 3])).magnitude()
        assert angle.max() < 1e-9, joint
    np.testing.assert_allclose(out_trans[1], trans[0] + (trans[1] - trans[0]) / 3, atol=1e-12)
    with pytest.raises(ParameterError, match="poses must have shape"):
        resample_smpl_params(np.zeros((3, 71)), np.zeros((3, 3)), 20, 60)
    with pytest.raises(ParameterError, match="translation must have shape"):
        resample_smpl_params(np.zeros((3, 72)), np.zeros((2, 3)), 20, 60)


@pytest.mark.slow
def test_fit_on_the_converted_demo_corpus_reproduces_its_263(tmp_path):
    root = tmp_path / "aist"
    info = make_aist_corpus(root, durations=(5.0, 6.0), music=False, num_val=0, num_test=0, num_ignored=0)
    result = CliRunner().invoke(cli, ["convert", "aist++", str(root), str(tmp_path / "out"), "-j", "1", "-q",
                                      "--no-audio", "--allow-empty-split"])  # two train dances
    assert result.exit_code == 0, result.output
    for name in info["names"]:
        joints = np.load(tmp_path / "out" / "joints60" / f"{name}.npy")[::3, :22].astype(np.float64)
        fit = fit_smpl(joints)
        assert fit.worst_error_mm < 0.01  # float32 joints: rounding of the file only
        # fit -> FK -> 263 against the 263 the converter wrote (humanml3d variant).
        original = np.load(tmp_path / "out" / "new_joint_vecs" / f"{name}.npy")
        refitted = joints_to_hml263(fit.joints())
        errors = {key: np.abs(original[:, g] - refitted[:, g]).mean() for key, g in HML263_LAYOUT.items()}
        assert errors["ric_positions"] < 1e-4 and errors["rotations_6d"] < 1e-3, errors
        assert errors["local_velocities"] < 1e-4 and errors["foot_contacts"] < 0.01, errors


@pytest.mark.slow  # imports torch
def test_the_torch_backend_runs_the_same_fit(rng):
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        exact, _ = hard_joints("spin", num_frames=30)
        off_body = _off_body_joints(rng, num_frames=20)
        # Exact input: the same closed form; refined frames: the same optimum, each backend stopping
        # when its cost stalls (1e-12 relative), so within 1e-6 rad of each other.
        for joints, radians in ((exact, 1e-12), (off_body, 1e-6)):
            ours, theirs = fit_smpl(joints), fit_smpl(joints, backend="torch")
            np.testing.assert_allclose(theirs.errors_mm, independent_errors_mm(theirs, joints), atol=1e-9)
            np.testing.assert_allclose(theirs.errors_mm, ours.errors_mm, atol=1e-5)
            # Rotations, not rotation vectors: near a half turn (the spin) the vector is ill-conditioned.
            angle = (Rotation.from_rotvec(theirs.poses.reshape(-1, 3)).inv()
                     * Rotation.from_rotvec(ours.poses.reshape(-1, 3))).magnitude()
            assert angle.max() < radians
            assert theirs.refined_frames == ours.refined_frames
        with pytest.raises(ParameterError, match="torch device 'nonsense' cannot be used"):
            fit_smpl(exact, backend="torch", device="nonsense")
    finally:
        torch.set_num_threads(before)
