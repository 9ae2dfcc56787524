"""``motionkit fit smpl`` reports the worst frame: summary line, ``--format json``, warning, ``--max-error``.

Expected numbers are recomputed here from the written parameters with the independent FK of
``tests/independent_fk.py``, never read from the fit's own result.
"""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit.body import SMPL_MALE_REST_JOINTS, safe_load_pickle
from motionkit.skeleton import T2M_PARENTS
from motionkit.synthetic import hard_smpl_motion
from motionkit_cli.main import cli
from independent_fk import reference_fk

REST = np.asarray(SMPL_MALE_REST_JOINTS)
#: Frames of the spin whose left forearm is stretched by 8 cm (the fit cannot follow).
PULLED = [10, 11, 12, 20, 30, 31]


def _runner() -> CliRunner:
    # click >= 8.2 always keeps stderr apart (and has no mix_stderr); before, it is mixed in by default.
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:
        return CliRunner()


def invoke(*args):
    return _runner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def spin(tmp_path_factory):
    """A fast spin (45 degrees a frame at 20 FPS): exact SMPL joints, and a copy with a pulled wrist."""
    folder = tmp_path_factory.mktemp("spin")
    poses, trans = hard_smpl_motion("spin", 40, seed=3)
    joints = reference_fk(poses, REST, np.r_[T2M_PARENTS, 20, 21], trans)[:, :22]
    pulled = joints.copy()
    forearm = joints[PULLED, 20] - joints[PULLED, 18]
    pulled[PULLED, 20] += 0.08 * forearm / np.linalg.norm(forearm, axis=-1, keepdims=True)
    np.save(folder / "spin.npy", joints)
    np.save(folder / "pulled.npy", pulled)
    return folder, joints, pulled


def _errors_mm(params_path, joints):
    """(T, 22) errors of the written parameters at the input's frames (every third frame of a .pkl)."""
    if params_path.suffix == ".pkl":
        data = safe_load_pickle(params_path)
        poses, trans = data["smpl_poses"][::3], data["smpl_trans"][::3] / data["smpl_scaling"]
    else:
        with np.load(params_path, allow_pickle=False) as data:
            poses, trans = data["smpl_poses"], data["smpl_trans"] / data["smpl_scaling"]
    fitted = reference_fk(poses.reshape(-1, 24, 3)[:, :22], REST, T2M_PARENTS, trans)
    return 1000 * np.linalg.norm(fitted - joints, axis=-1)


def test_an_exact_fit_reports_no_frame_off(spin, tmp_path):
    folder, joints, _ = spin
    result = invoke("fit", "smpl", folder / "spin.npy", tmp_path / "fit.npz")
    assert result.exit_code == 0, result.output
    assert "worst frame-joint error 0.00 mm" in result.stderr and "0 frames above 10 mm" in result.stderr
    assert "mean joint error" in result.stderr and "warning" not in result.stderr
    assert _errors_mm(tmp_path / "fit.npz", joints).max() < 1e-6


def test_the_json_report_lists_the_worst_frame_and_the_frames_above_10_mm(spin, tmp_path):
    folder, _, pulled = spin
    result = invoke("fit", "smpl", folder / "pulled.npy", tmp_path / "fit.npz", "--format", "json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    errors = _errors_mm(tmp_path / "fit.npz", pulled)
    frame, joint = np.unravel_index(np.argmax(errors), errors.shape)
    assert report["worst_error_mm"] == pytest.approx(errors.max(), abs=1e-6)
    assert (report["worst_frame"], report["worst_joint"]) == (frame, "left_wrist") and joint == 20
    above = np.flatnonzero(errors.max(axis=1) > 10)
    assert above.tolist() == PULLED  # every pulled frame, and only those
    assert report["frames_above_10mm"] == len(PULLED)
    assert report["ranges_above_10mm"] == [[10, 12], [20, 20], [30, 31]]
    assert report["mean_error_mm"] == pytest.approx(errors.mean(), abs=1e-6)
    assert report["per_joint_worst_mm"]["left_wrist"] == pytest.approx(errors[:, 20].max(), abs=1e-6)
    assert report["written"] and report["frames"] == 40 and report["fps"] == 20.0
    # The terminal hears it too.
    assert "warning: 6 frames have a joint more than 10 mm off the input (frames 10-12, 20, 30-31)" in result.stderr


def test_the_summary_line_names_the_worst_frame_and_the_ranges(spin, tmp_path):
    folder, _, pulled = spin
    result = invoke("fit", "smpl", folder / "pulled.npy", tmp_path / "fit.npz")
    assert result.exit_code == 0, result.output
    worst = _errors_mm(tmp_path / "fit.npz", pulled).max()
    assert f"worst frame-joint error {worst:.2f} mm" in result.stderr
    assert "6 frames above 10 mm (10-12, 20, 30-31)" in result.stderr


def test_max_error_fails_and_writes_nothing(spin, tmp_path):
    folder, _, _ = spin
    result = invoke("fit", "smpl", folder / "pulled.npy", tmp_path / "fit.npz", "--max-error", "5", "--format",
                    "json")
    assert result.exit_code == 1
    assert "exceeds --max-error 5 mm" in result.stderr and "was not written" in result.stderr
    assert not (tmp_path / "fit.npz").exists()
    assert json.loads(result.stdout)["written"] is False
    result = invoke("fit", "smpl", folder / "pulled.npy", tmp_path / "fit.npz", "--max-error", "100")
    assert result.exit_code == 0 and (tmp_path / "fit.npz").exists()


def test_the_aistpp_pickle_of_a_fast_spin_is_exact_on_every_input_frame(spin, tmp_path):
    # Resampling the joints to 60 FPS before the fit (the former command) left this spin 44 mm off:
    # straight-line joints between two frames 45 degrees apart are no body.  The fit is at 20 FPS now
    # and its rotations are slerped to 60 FPS.
    folder, joints, _ = spin
    output = tmp_path / "aist" / "motions" / "gBR_sBM_cAll_d04_mBR0_ch01.pkl"
    result = invoke("fit", "smpl", folder / "spin.npy", output)
    assert result.exit_code == 0, result.output
    assert len(safe_load_pickle(output)["smpl_poses"]) == 3 * (len(joints) - 1) + 1
    assert _errors_mm(output, joints).max() < 1e-6


def test_deprecated_and_bad_options(spin, tmp_path):
    folder, _, _ = spin
    result = invoke("fit", "smpl", folder / "spin.npy", tmp_path / "fit.npz", "--smoothness", "0.01")
    assert result.exit_code == 0 and "warning: --smoothness has no effect any more" in result.stderr
    result = invoke("fit", "smpl", folder / "spin.npy", tmp_path / "other.npz", "--format", "xml")
    assert result.exit_code == 2
    result = invoke("fit", "smpl", folder / "spin.npy", tmp_path / "other.npz", "--max-error", "-1")
    assert result.exit_code == 2


def test_the_shape_is_fitted_and_reported_with_a_body_model(tmp_path, rng):
    from test_body_fit import _bone_group_model_file

    from motionkit.body import load_body_model

    model = _bone_group_model_file(tmp_path / "SMPL_NEUTRAL.npz", rng)
    betas = np.array([0.3, -0.2, 0.1, 0.2, 0.0, -0.1, 0.0, 0.1, 0.2, 0.0])
    rest = load_body_model(model).rest_joints(betas)
    poses, trans = hard_smpl_motion("floor", 30, seed=5)
    joints = reference_fk(poses, rest, np.r_[T2M_PARENTS, 20, 21], trans)[:, :22]
    np.save(tmp_path / "floor.npy", joints)
    result = invoke("fit", "smpl", tmp_path / "floor.npy", tmp_path / "fit.npz", "--body-model", model,
                    "--num-betas", "10", "--format", "json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    # The shape prior (0.01 per unit) pulls the betas a little towards 0 (measured: up to 2.5e-3, 0.03 mm).
    np.testing.assert_allclose(report["betas"], betas, atol=5e-3)
    with np.load(tmp_path / "fit.npz", allow_pickle=False) as data:
        np.testing.assert_allclose(data["betas"], report["betas"], atol=1e-12)
        fitted_rest = load_body_model(model).rest_joints(data["betas"])
        fitted = reference_fk(data["smpl_poses"].reshape(-1, 24, 3)[:, :22], fitted_rest, T2M_PARENTS,
                              data["smpl_trans"])
    worst = 1000 * np.linalg.norm(fitted - joints, axis=-1).max()
    assert worst < 0.2 and report["worst_error_mm"] == pytest.approx(worst, abs=1e-6)
