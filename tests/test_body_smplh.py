"""SMPL-H model files (.npz and the MANO-site .pkl variant) and 52-joint FK."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from motionkit.body import SMPLH_PARENTS_52, forward_kinematics, load_body_model, smplh_joints
from motionkit.convert.amass import SmplhModels
from motionkit.convert.runner import InputError


@pytest.fixture(scope="module")
def model_npz(test_data_dir):
    return test_data_dir / "humanml3d_build" / "inputs" / "body_models" / "male" / "model.npz"


def test_npz_and_pkl_variants_read_the_same(model_npz, tmp_path):
    with np.load(model_npz) as archive:
        members = {key: archive[key] for key in archive.files}
    with open(tmp_path / "SMPLH_MALE.pkl", "wb") as handle:
        pickle.dump(members, handle, protocol=2)
    from_npz, from_pkl = load_body_model(model_npz), load_body_model(tmp_path / "SMPLH_MALE.pkl")
    assert from_npz.model_type == from_pkl.model_type == "smplh"
    np.testing.assert_array_equal(from_npz.parents, SMPLH_PARENTS_52)
    betas = np.linspace(-1, 1, 10)
    np.testing.assert_array_equal(from_npz.rest_joints(betas), from_pkl.rest_joints(betas))
    # shape-aware rest joints are J_regressor @ (v_template + shapedirs . betas), by definition
    expected = members["J_regressor"] @ (members["v_template"] + members["shapedirs"][:, :, :10] @ betas)
    np.testing.assert_allclose(from_npz.rest_joints(betas), expected, atol=1e-12)
    assert SmplhModels(tmp_path).path("male") == tmp_path / "SMPLH_MALE.pkl"


def test_smplh_joints_body_subset_and_missing_gender(model_npz, rng, tmp_path):
    model = load_body_model(model_npz)
    poses = rng.normal(scale=0.3, size=(6, 156))
    trans = rng.normal(size=(6, 3))
    rest = model.rest_joints(np.zeros(10))
    full = smplh_joints(poses, rest_joints=rest, translation=trans)
    assert full.shape == (6, 52, 3)
    np.testing.assert_array_equal(smplh_joints(poses, rest_joints=rest, translation=trans, num_joints=22),
                                  full[:, :22])
    np.testing.assert_allclose(full, forward_kinematics(poses.reshape(6, 52, 3), rest_joints=rest,
                                                        parents=SMPLH_PARENTS_52, translation=trans))
    with pytest.raises(InputError, match="no SMPL-H body model for gender 'female'"):
        SmplhModels(tmp_path).get("female")
