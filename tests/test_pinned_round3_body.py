"""Body pins of the third mutation round (issue 16): SMPL-H FK, model-file messages, skinning (LBS).

The expectations come from ``tests/independent_fk.py`` (a per-joint loop on
``scipy.spatial.transform.Rotation``) and from the model file itself: the tree
is the file's ``kintree_table[0]`` and the rest joints ``J_regressor @ v_template``
(betas = 0), both read here with plain numpy, not through motionkit.  The
model-file messages are the documented ones: the file named, the key missing.
Skinning is checked against the closed form of a root-only rotation (a rigid
turn of the shaped mesh about the root joint, rotation matrices from scipy).
"""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from independent_fk import reference_fk
from motionkit import MotionkitError, ParameterError
from motionkit.body import load_body_model, smplh_joints
from motionkit.body.lbs import lbs_vertices, load_skinning_model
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


# ------------------------------------------------------------------------------------------ skinning (LBS)


def _skinning_file(tmp_path, rng, name="SMPL_NEUTRAL.npz", **options):
    from test_body_lbs import random_weights
    from test_body_model_files import synthetic_model

    model = synthetic_model(rng, **options)
    num_vertices, num_joints = model["weights"].shape
    model["weights"] = random_weights(rng, num_vertices, num_joints)
    model["posedirs"] = rng.normal(0, 0.01, model["posedirs"].shape)
    path = tmp_path / name
    np.savez(path, **model)
    return path, model


def _root_turn(model, rotvecs, betas, translation):
    """Closed form for a pose that rotates the root only: every joint's world transform is the root's, the
    pose blend shapes vanish (R_j - I = 0 for j >= 1) and the weights sum to 1, so the shaped mesh turns
    rigidly about the root joint: ``v = R (v_shaped - J_0) + J_0 + t``."""
    num_betas = len(betas)
    v_shaped = model["v_template"] + model["shapedirs"][:, :, :num_betas] @ betas
    rest = model["J_regressor"] @ v_shaped
    turn = Rotation.from_rotvec(rotvecs).as_matrix()  # (T, 3, 3)
    vertices = np.einsum("tij,vj->tvi", turn, v_shaped - rest[0]) + rest[0] + translation[:, None]
    joints = np.einsum("tij,vj->tvi", turn, rest - rest[0]) + rest[0] + translation[:, None]
    return vertices, joints


def test_lbs_of_a_root_rotation_is_a_rigid_turn_about_the_root(tmp_path, rng):
    path, file_model = _skinning_file(tmp_path, rng, num_vertices=60)
    model = load_skinning_model(path)
    rotvecs = rng.normal(0, 0.8, (3, 3))
    poses = np.zeros((3, 24, 3))
    poses[:, 0] = rotvecs
    translation = rng.normal(size=(3, 3))
    betas = rng.normal(size=10)
    for options, used_betas in [({"betas": betas}, betas), ({}, np.zeros(0)),  # betas=None: the template
                                ({"betas": betas[None, :]}, betas)]:          # a (1, 10) row, as some files store
        expected_vertices, expected_joints = _root_turn(file_model, rotvecs, used_betas, translation)
        vertices, joints = lbs_vertices(model, poses.reshape(3, 72), translation=translation, **options)
        np.testing.assert_allclose(vertices, expected_vertices, rtol=0, atol=1e-12)
        np.testing.assert_allclose(joints, expected_joints, rtol=0, atol=1e-12)


def test_lbs_converts_its_inputs_like_numpy_float64(tmp_path, rng):
    # Poses, betas and translation read as text (np.loadtxt(..., dtype=str)) are converted to float64, as
    # forward_kinematics and BodyModel.rest_joints convert them: the same mesh as the numbers.
    path, file_model = _skinning_file(tmp_path, rng, num_vertices=40)
    rotvecs, translation, betas = np.array([[0.25, -0.5, 0.75]]), np.array([[0.5, 1.0, -2.0]]), np.full(10, 0.5)
    poses = np.zeros((1, 72))
    poses[0, :3] = rotvecs[0]
    as_text = lambda array: np.asarray(array).astype(str)  # noqa: E731
    vertices, joints = lbs_vertices(load_skinning_model(path), as_text(poses), betas=as_text(betas),
                                    translation=as_text(translation))
    expected_vertices, expected_joints = _root_turn(file_model, rotvecs, betas, translation)
    np.testing.assert_allclose(vertices, expected_vertices, rtol=0, atol=1e-12)
    np.testing.assert_allclose(joints, expected_joints, rtol=0, atol=1e-12)


def test_a_model_without_shape_directions_is_posed_at_its_template(tmp_path, rng):
    path, file_model = _skinning_file(tmp_path, rng, num_vertices=30, num_betas=0)
    model = load_skinning_model(path)
    assert model.shapedirs.shape == (30, 3, 0)
    translation = rng.normal(size=(2, 3))
    vertices, _ = lbs_vertices(model, np.zeros((2, 72)), translation=translation)
    np.testing.assert_allclose(vertices, file_model["v_template"] + translation[:, None], rtol=0, atol=1e-15)


@pytest.mark.parametrize("poses, message", [
    (np.zeros((2, 23, 3)), r"^poses must have shape \(T, 72\) or \(T, 24, 3\) axis-angle, got \(2, 23, 3\)$"),
    (np.zeros((2, 71)), r"^poses must have shape \(T, 72\) or \(T, 24, 3\) axis-angle, got \(2, 71\)$"),
    (np.full((1, 72), np.nan), r"^poses contains NaN or inf values$"),
])
def test_lbs_pose_messages(tmp_path, rng, poses, message):
    path, _ = _skinning_file(tmp_path, rng, num_vertices=20)
    with pytest.raises(ParameterError, match=message):
        lbs_vertices(load_skinning_model(path), poses)


@pytest.mark.parametrize("betas, message", [
    (np.full(3, np.nan), r"^betas contains NaN or inf values$"),
    (np.ones(11), r"^betas has 11 non-zero coefficients but the smpl model .* has only 10 shape directions"),
])
def test_lbs_checks_the_betas_like_the_rest_joints(tmp_path, rng, betas, message):
    path, _ = _skinning_file(tmp_path, rng, num_vertices=20)
    with pytest.raises(ParameterError, match=message):
        lbs_vertices(load_skinning_model(path), np.zeros((1, 72)), betas=betas)


def test_lbs_memory_does_not_grow_with_the_blocks_of_a_long_clip(tmp_path, rng):
    # Frames are skinned in blocks (of 64): the temporaries of a 512-frame clip, (frames, V, 9) blended
    # rotations among them, stay a few times the size of the output, not ~9 times as for one block.
    import tracemalloc

    path, _ = _skinning_file(tmp_path, rng, num_vertices=500)
    model = load_skinning_model(path)
    poses = rng.normal(0, 0.3, (512, 72))
    translation = rng.normal(size=(512, 3))
    tracemalloc.start()
    try:
        vertices, _ = lbs_vertices(model, poses, translation=translation)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert vertices.shape == (512, 500, 3)
    assert peak < 5 * vertices.nbytes


def test_skinning_model_lists_every_missing_key(tmp_path, rng):
    path, model = _skinning_file(tmp_path, rng, num_vertices=20)
    del model["posedirs"], model["f"]
    np.savez(path, **model)
    with pytest.raises(MotionkitError, match=rf"^body model {re.escape(str(path))} lacks posedirs, f; skinning needs "
                                             r"the keys v_template, shapedirs, posedirs, J_regressor, weights, "
                                             r"kintree_table, f$"):
        load_skinning_model(path)


def test_skinning_model_faces_become_int64_vertex_indices(tmp_path, rng):
    path, model = _skinning_file(tmp_path, rng, num_vertices=20)
    faces = np.array([[0, 1, 19], [19, 5, 0]], dtype=np.uint32)  # the official files store uint32
    np.savez(path, **{**model, "f": faces})
    loaded = load_skinning_model(path).faces
    assert loaded.dtype == np.int64
    np.testing.assert_array_equal(loaded, [[0, 1, 19], [19, 5, 0]])


@pytest.mark.parametrize("faces", [
    np.array([[0, 1, -1]]),          # negative, every index below V
    np.array([[0, 1, 20]]),          # V itself
    np.array([[0, 1, 2, 3]]),        # quads
    np.array([[[0], [1], [2]]]),     # (F, 3, 1)
    np.array([0, 1, 2]),             # flat
])
def test_skinning_model_refuses_faces_that_are_not_triangles_of_its_vertices(tmp_path, rng, faces):
    path, model = _skinning_file(tmp_path, rng, num_vertices=20)
    np.savez(path, **{**model, "f": faces})
    with pytest.raises(MotionkitError, match=rf"^body model {re.escape(str(path))}: f must be \(F, 3\) vertex "
                                             r"indices below 20$"):
        load_skinning_model(path)


def test_skinning_model_keeps_the_16_smplh_shape_directions(tmp_path, rng):
    # SMPL-H has 16 shape directions; further columns of shapedirs are not shape (as in load_body_model).
    path, model = _skinning_file(tmp_path, rng, name="SMPLH_MALE.npz", num_vertices=20, num_joints=52,
                                 num_betas=20)
    skinning = load_skinning_model(path)
    np.testing.assert_array_equal(skinning.shapedirs, model["shapedirs"][:, :, :16])



def test_sparse_model_arrays_are_converted_to_float64_data_and_int64_indices():
    # A scipy.sparse state is read from its arrays with numpy's conversions: float index arrays
    # (whole numbers) are used as integer indices and data written as text is parsed as float64.
    from motionkit.body.safe_pickle import safe_load_pickle, to_array

    def sparse(name, state):
        header = b"\x80\x02cscipy.sparse._base\n" + name.encode() + b"\n)R"
        return to_array(safe_load_pickle(header + pickle.dumps(state, protocol=2)[2:-1] + b"b."))

    csr = {"_shape": (2, 3), "data": ["1.5", "2"], "indices": [2, 0], "indptr": np.array([0.0, 1.0, 2.0])}
    np.testing.assert_array_equal(sparse("csr_matrix", csr), [[0.0, 0.0, 1.5], [2.0, 0.0, 0.0]])
    coo = {"_shape": (2, 2), "data": ["3", "4.25"], "row": [1, 0], "col": [0, 1]}
    np.testing.assert_array_equal(sparse("coo_matrix", coo), [[0.0, 4.25], [3.0, 0.0]])
