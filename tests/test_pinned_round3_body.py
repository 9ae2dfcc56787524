"""Body pins of the third mutation round (issue 16): SMPL-H FK and model-file messages.

The expectations come from ``tests/independent_fk.py`` (a per-joint loop on
``scipy.spatial.transform.Rotation``) and from the model file itself: the tree
is the file's ``kintree_table[0]`` and the rest joints ``J_regressor @ v_template``
(betas = 0), both read here with plain numpy, not through motionkit.  The
model-file messages are the documented ones: the file named, the key missing.
"""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest

from independent_fk import reference_fk
from motionkit import MotionkitError, ParameterError
from motionkit.body import load_body_model, smplh_joints
from motionkit.body.safe_pickle import UnsafePickleError


@pytest.fixture(scope="module")
def smplh_file(test_data_dir):
    path = test_data_dir / "humanml3d_build" / "inputs" / "body_models" / "male" / "model.npz"
    with np.load(path) as archive:
        parents = archive["kintree_table"][0].astype(np.int64)
        rest = archive["J_regressor"] @ archive["v_template"]
    parents[0] = -1  # stored as uint32 0xFFFFFFFF
    return rest, parents


def test_smplh_joints_default_52_joints_match_the_independent_fk(smplh_file, rng):
    rest, parents = smplh_file
    poses = rng.normal(scale=0.4, size=(3, 52, 3))
    trans = rng.normal(size=(3, 3))
    expected = reference_fk(poses, rest, parents, trans)
    # AMASS layout (T, 156), default tree and default num_joints (52)
    np.testing.assert_allclose(smplh_joints(poses.reshape(3, 156), rest_joints=rest, translation=trans), expected,
                               atol=1e-12)
    np.testing.assert_allclose(smplh_joints(poses, rest_joints=rest, parents=parents), expected - trans[:, None],
                               atol=1e-12)


def test_smplh_joints_subsets_down_to_the_root(smplh_file, rng):
    rest, parents = smplh_file
    poses = rng.normal(scale=0.4, size=(2, 22, 3))
    trans = rng.normal(size=(2, 3))
    # 3 * 22 columns are enough for the body
    np.testing.assert_allclose(smplh_joints(poses.reshape(2, 66), rest_joints=rest, translation=trans, num_joints=22),
                               reference_fk(poses, rest[:22], parents[:22], trans), atol=1e-12)
    # one joint: the root does not move under its own rotation, only with the translation
    root = smplh_joints(poses[:, :1], rest_joints=rest, translation=trans, num_joints=1)
    np.testing.assert_allclose(root, rest[0] + trans[:, None], atol=1e-15)


@pytest.mark.parametrize("num_joints", [0, 53])
def test_smplh_joints_count_outside_1_to_52_is_refused(smplh_file, num_joints):
    rest, _ = smplh_file
    with pytest.raises(ParameterError, match=rf"^num_joints must be in 1\.\.52, got {num_joints}$"):
        smplh_joints(np.zeros((1, 156)), rest_joints=rest, num_joints=num_joints)


def test_smplh_joints_names_its_pose_shape(smplh_file):
    rest, _ = smplh_file
    with pytest.raises(ParameterError, match=r"^poses must have shape \(T, 156\) or \(T, 52, 3\) axis-angle, "
                                             r"got \(2, 10\)$"):
        smplh_joints(np.zeros((2, 10)), rest_joints=rest)


# ------------------------------------------------------------------------------------------- model files


def test_a_refused_pickle_is_reraised_as_its_own_class_naming_the_model_file(tmp_path):
    path = tmp_path / "SMPL_OBJECT.pkl"
    path.write_bytes(pickle.dumps({"v_template": np.array([1, "x"], dtype=object)}, protocol=2))
    # the unpickler's message does not name the file; load_body_model prefixes it and keeps the class
    with pytest.raises(UnsafePickleError, match=rf"^body model {re.escape(str(path))}: refused to build an array: "
                                                r"pickle: holds dtype '\|O'"):
        load_body_model(path)


def test_an_npz_lacking_one_key_names_only_that_key(tmp_path, rng):
    path = tmp_path / "model.npz"
    # shapedirs missing: the keys after it are still read, so only shapedirs is reported
    np.savez(path, v_template=rng.normal(size=(4, 3)), J_regressor=rng.normal(size=(2, 4)),
             kintree_table=np.array([[-1, 0], [0, 1]]))
    with pytest.raises(MotionkitError, match=rf"^body model {re.escape(str(path))} lacks shapedirs$"):
        load_body_model(path)
