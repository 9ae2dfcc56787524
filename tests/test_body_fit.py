"""SMPL fitting: accuracy on motions with known SMPL parameters, the 263 warm start, shape, files."""

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.ndimage import gaussian_filter1d

from motionkit.body import SMPL_MALE_REST_JOINTS, fit_smpl, load_body_model, safe_load_pickle, smpl_joints
from motionkit.body.warm_start import BONE_OF_JOINT, hml263_warm_start
from motionkit.convert.demo import make_aist_corpus
from motionkit.exceptions import ParameterError
from motionkit.features import HML263_LAYOUT, joints_to_hml263
from motionkit.skeleton import T2M_PARENTS
from motionkit_cli.main import cli
from independent_fk import reference_fk
from test_body_model_files import synthetic_model


def smooth_smpl_motion(rng, num_frames=80):
    """Known SMPL parameters: smoothed random poses, a turning and walking root (FK by scipy)."""
    poses = gaussian_filter1d(rng.normal(0, 1.2, (num_frames, 24, 3)), 4, axis=0)
    poses[:, 0, 1] += np.linspace(0, 2.5, num_frames)  # a turn of 2.5 rad
    trans = np.cumsum(rng.normal(0, 0.01, (num_frames, 3)), axis=0) + [0.3, 0.9, -0.2]
    joints = reference_fk(poses, SMPL_MALE_REST_JOINTS, np.asarray(T2M_PARENTS.tolist() + [20, 21]), trans)
    return joints[:, :22]


def group_errors(original, refitted, variant):
    a, b = joints_to_hml263(original, variant=variant), joints_to_hml263(refitted, variant=variant)
    return {name: float(np.abs(a[:, group] - b[:, group]).mean()) for name, group in HML263_LAYOUT.items()}


def test_fit_recovers_synthetic_smpl_motions(rng):
    joints = smooth_smpl_motion(rng)
    fit = fit_smpl(joints)
    assert fit.mean_error_mm < 1.0 and fit.joint_error_mm.max() < 10.0
    # The reported error is the FK of the returned parameters, by an independent FK.
    poses = fit.poses.reshape(-1, 24, 3)
    again = reference_fk(poses, SMPL_MALE_REST_JOINTS, np.r_[T2M_PARENTS, 20, 21], fit.translation)[:, :22]
    np.testing.assert_allclose(1000 * np.linalg.norm(again - joints, axis=-1).mean(axis=0), fit.joint_error_mm,
                               atol=1e-9)
    assert np.all(poses[:, [10, 11, 15, 20, 21, 22, 23]] == 0)  # leaves are not fitted
    assert fit.frames_per_second > 0


def test_the_fit_improves_on_the_warm_start_and_the_warm_start_is_the_263_swing(rng):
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
    warm_error = 1000 * np.linalg.norm(warm - joints, axis=-1).mean()
    assert warm_error > 5.0  # swing only: no pelvis tilt, no twist
    assert fit_smpl(joints).mean_error_mm < warm_error / 20


@pytest.mark.slow
def test_fit_on_the_real_aistpp_fits_and_the_263_round_trip(aistpp_dir):
    for path in sorted((aistpp_dir / "motions").glob("*.pkl")):
        data = safe_load_pickle(path)
        joints = smpl_joints(data["smpl_poses"], translation=data["smpl_trans"] / data["smpl_scaling"])
        joints20 = joints[::3, :22]  # 60 -> 20 FPS as the converter does
        fit = fit_smpl(joints20)
        assert fit.mean_error_mm < 10.0, path.name
        errors = group_errors(joints20, fit.joints(), "fixed")
        assert errors["ric_positions"] < 0.01 and errors["local_velocities"] < 0.005
        assert errors["root_height"] < 0.005 and errors["foot_contacts"] < 0.05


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
        assert fit.mean_error_mm < 10.0
        # fit -> FK -> 263 against the 263 the converter wrote (humanml3d variant).
        original = np.load(tmp_path / "out" / "new_joint_vecs" / f"{name}.npy")
        refitted = joints_to_hml263(fit.joints())
        errors = {key: np.abs(original[:, g] - refitted[:, g]).mean() for key, g in HML263_LAYOUT.items()}
        assert errors["ric_positions"] < 0.01 and errors["rotations_6d"] < 0.05, errors
        assert errors["local_velocities"] < 0.005 and errors["foot_contacts"] < 0.05, errors


def test_shape_is_fitted_with_a_body_model(tmp_path, rng):
    np.savez(tmp_path / "SMPL_NEUTRAL.npz", **synthetic_model(rng))
    # A human-sized body: SMPL MALE's rest joints moved by the file's random shape directions.
    body = dataclasses.replace(load_body_model(tmp_path / "SMPL_NEUTRAL.npz"), template_joints=SMPL_MALE_REST_JOINTS)
    betas = rng.normal(0, 1.5, 10)
    poses = gaussian_filter1d(rng.normal(0, 0.8, (30, 24, 3)), 3, axis=0)
    trans = rng.normal(0, 0.01, (30, 3))
    joints = smpl_joints(poses, translation=trans, rest_joints=body.rest_joints(betas))[:, :22]
    rigid = fit_smpl(joints, body_model=body)
    shaped = fit_smpl(joints, body_model=body, num_betas=10, max_evaluations=20)
    assert shaped.mean_error_mm < 1.0 < rigid.mean_error_mm
    np.testing.assert_allclose(shaped.rest_joints, body.rest_joints(shaped.betas)[:22], atol=1e-12)


def test_fit_rejects_bad_input():
    with pytest.raises(ParameterError, match="needs a body_model"):
        fit_smpl(np.zeros((5, 22, 3)) + SMPL_MALE_REST_JOINTS[:22], num_betas=3)
    with pytest.raises(ParameterError, match="22"):
        fit_smpl(np.zeros((5, 10, 3)))


def test_jacobian_sparsity_covers_every_dependence_of_the_data_rows(tmp_path, rng):
    # Dense finite differences of the FK data rows of a 3-frame problem: every non-zero
    # entry must be in the sparsity pattern the solver groups columns by.
    from motionkit.body.fit import _PARAMS_PER_FRAME, _sparsity, _unpack
    from motionkit.body import forward_kinematics

    np.savez(tmp_path / "SMPL_NEUTRAL.npz", **synthetic_model(rng))
    body = load_body_model(tmp_path / "SMPL_NEUTRAL.npz")
    num_frames, num_betas = 3, 4
    params = rng.normal(0, 0.5, num_frames * _PARAMS_PER_FRAME + num_betas)

    def data_rows(x):
        poses, trans, betas = _unpack(x, num_frames, num_betas)
        return forward_kinematics(poses, rest_joints=body.rest_joints(betas)[:22], parents=T2M_PARENTS,
                                  translation=trans).ravel()

    base = data_rows(params)
    dense = np.stack([data_rows(params + 1e-6 * np.eye(len(params))[k]) - base for k in range(len(params))], 1)
    pattern = _sparsity(num_frames, num_betas).toarray()[: len(base)] != 0
    assert not np.any((np.abs(dense) > 1e-12) & ~pattern)
    assert pattern.sum() < 0.5 * pattern.size  # and it is sparse: frames and subtrees are independent


@pytest.mark.slow  # imports torch
def test_the_torch_backend_fits_the_same_residual(rng):
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        joints = smooth_smpl_motion(rng, 40)
        fit = fit_smpl(joints, backend="torch")
    finally:
        torch.set_num_threads(before)
    assert fit.mean_error_mm < 10.0  # the bar; L-BFGS stops short of the scipy fit (~2 mm here)
    again = reference_fk(fit.poses.reshape(-1, 24, 3)[:, :22], SMPL_MALE_REST_JOINTS, T2M_PARENTS, fit.translation)
    np.testing.assert_allclose(1000 * np.linalg.norm(again - joints, axis=-1).mean(axis=0), fit.joint_error_mm,
                               atol=1e-9)
    with pytest.raises(ParameterError, match="backend must be"):
        fit_smpl(joints, backend="jax")
