"""BVH export: an independent reader's FK of the written channels reproduces the joints; left stays left."""

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit.body import SMPL_MALE_REST_JOINTS, fit_smpl, safe_load_pickle, smpl_joints
from motionkit.exceptions import ParameterError
from motionkit.export import write_bvh
from motionkit.export.bvh import bvh_text
from motionkit.skeleton import HML_JOINT_NAMES
from motionkit_cli.main import cli
from bvh_reader import bvh_positions, read_bvh
from test_body_fit import smooth_smpl_motion


def joints_by_smpl_index(bvh):
    """Reader positions reordered by joint *name* into SMPL order."""
    positions = bvh_positions(bvh)
    return positions[:, [bvh["names"].index(name) for name in HML_JOINT_NAMES]]


def test_bvh_of_the_real_aistpp_parameters_reproduces_their_joints(tmp_path, aistpp_dir):
    path = sorted((aistpp_dir / "motions").glob("*.pkl"))[0]
    data = safe_load_pickle(path)
    poses, trans = data["smpl_poses"][:300], data["smpl_trans"][:300] / data["smpl_scaling"]
    write_bvh(tmp_path / "dance.bvh", poses, trans, SMPL_MALE_REST_JOINTS, fps=60.0)
    bvh = read_bvh((tmp_path / "dance.bvh").read_text())
    assert bvh["frame_time"] == pytest.approx(1 / 60)
    expected = smpl_joints(poses, translation=trans)[:, :22]
    assert np.abs(joints_by_smpl_index(bvh) - expected).max() < 1e-4


def test_bvh_of_a_fit_reproduces_the_fitted_joints_and_left_stays_left(tmp_path, rng):
    joints = smooth_smpl_motion(rng, 40)
    fit = fit_smpl(joints)
    write_bvh(tmp_path / "fit.bvh", fit.poses, fit.translation, fit.rest_joints, fps=20.0)
    bvh = read_bvh((tmp_path / "fit.bvh").read_text())
    assert len(bvh["names"]) == 22 and bvh["names"][0] == "pelvis"
    positions = joints_by_smpl_index(bvh)
    assert np.abs(positions - fit.joints()).max() < 1e-4
    assert np.abs(positions - joints).max() < 0.01
    # Rest pose: SMPL's left side is +x, and the file's left joints sit there.
    rest = bvh_text(np.zeros((1, 22, 3)), np.zeros((1, 3)), SMPL_MALE_REST_JOINTS, 20.0)
    rest_positions = joints_by_smpl_index(read_bvh(rest))[0]
    for name in ("hip", "shoulder", "wrist", "ankle"):
        left, right = HML_JOINT_NAMES.index(f"left_{name}"), HML_JOINT_NAMES.index(f"right_{name}")
        assert rest_positions[left, 0] > rest_positions[0, 0] > rest_positions[right, 0]


def test_export_bvh_command_from_joints_with_ik_and_fit_rotations(tmp_path, rng):
    joints = smooth_smpl_motion(rng, 30)
    np.save(tmp_path / "motion.npy", joints)
    runner = CliRunner()
    mean_error = {}
    for rotations in ("fit", "ik"):
        out = tmp_path / f"{rotations}.bvh"
        result = runner.invoke(cli, ["export", "bvh", str(tmp_path / "motion.npy"), str(out), "--rotations",
                                     rotations, "--fps", "30"])
        assert result.exit_code == 0, result.output
        bvh = read_bvh(out.read_text())
        assert bvh["frame_time"] == pytest.approx(1 / 30)
        mean_error[rotations] = np.linalg.norm(joints_by_smpl_index(bvh) - joints, axis=-1).mean()
    # The 263's IK rotations are swing only (centimetres off); the fit is within millimetres.
    assert mean_error["fit"] < 0.002 and 0.005 < mean_error["ik"] < 0.15
    again = runner.invoke(cli, ["export", "bvh", str(tmp_path / "motion.npy"), str(tmp_path / "fit.bvh")])
    assert again.exit_code == 1 and "exists (use --overwrite" in again.output


def test_bvh_rejects_bad_arguments():
    with pytest.raises(ParameterError, match="poses must have shape"):
        bvh_text(np.zeros((3, 10, 3)), np.zeros((3, 3)), SMPL_MALE_REST_JOINTS, 20.0)
    with pytest.raises(ParameterError, match="fps must be a positive number"):
        bvh_text(np.zeros((3, 22, 3)), np.zeros((3, 3)), SMPL_MALE_REST_JOINTS, 0.0)
