"""Forward kinematics inputs and outputs against an independent scipy FK (issue 16)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from independent_fk import reference_fk
from motionkit import ParameterError
from motionkit.body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, forward_kinematics, smpl_joints, smplx_body_joints


@pytest.fixture
def poses(rng):
    return rng.normal(scale=0.4, size=(3, 24, 3))


def test_rotation_matrices_give_the_axis_angle_result(poses, rng):
    matrices = Rotation.from_rotvec(poses.reshape(-1, 3)).as_matrix().reshape(3, 24, 3, 3)
    transl = rng.normal(size=(3, 3))
    expected = reference_fk(poses, SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, transl)
    out = forward_kinematics(matrices, rest_joints=SMPL_MALE_REST_JOINTS, parents=SMPL_PARENTS_24, translation=transl)
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_flat_and_wider_pose_layouts_use_the_first_joints(poses, rng):
    expected = reference_fk(poses, SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24)
    np.testing.assert_allclose(smpl_joints(poses.reshape(3, 72)), expected, atol=1e-12)
    # SMPL-H style poses (52 joints): only the first 24 rotations are used.
    wide = np.concatenate([poses, rng.normal(size=(3, 28, 3))], axis=1)
    np.testing.assert_allclose(smpl_joints(wide.reshape(3, 156)), expected, atol=1e-12)
    np.testing.assert_allclose(smpl_joints(wide), expected, atol=1e-12)
    # Extra rest rows and parents beyond the posed joints are ignored.
    np.testing.assert_allclose(
        forward_kinematics(poses[:, :22], rest_joints=SMPL_MALE_REST_JOINTS, parents=SMPL_PARENTS_24),
        expected[:, :22], atol=1e-12,
    )
    np.testing.assert_allclose(smplx_body_joints(wide, rest_joints=SMPL_MALE_REST_JOINTS), expected[:, :22], atol=1e-12)


ARGS = {"rest_joints": SMPL_MALE_REST_JOINTS, "parents": SMPL_PARENTS_24}


@pytest.mark.parametrize(
    ("rotations", "options", "message"),
    [
        (np.zeros((2, 24, 4)), {}, r"rotations must have shape \(T, J, 3\) \(axis-angle\) or \(T, J, 3, 3\), got \(2, 24, 4\)"),
        (np.zeros((2, 24, 3, 2)), {}, r"got \(2, 24, 3, 2\)"),
        (np.zeros((2, 24, 3)), {"rest_joints": np.zeros((23, 3))}, r"rest_joints must have shape \(24, 3\) or more rows, got \(23, 3\)"),
        (np.zeros((2, 24, 3)), {"rest_joints": np.zeros((24, 2))}, r"rest_joints.*got \(24, 2\)"),
        (np.zeros((2, 24, 3)), {"rest_joints": np.zeros(72)}, r"rest_joints.*got \(72,\)"),
        (np.zeros((2, 24, 3)), {"parents": SMPL_PARENTS_24[:23]}, r"parents must list at least 24 joints, got 23"),
        (np.zeros((2, 3, 3)), {"parents": [0, 0, 1]}, r"parents\[0\] == -1.*got \[0, 0, 1\]"),
        (np.zeros((2, 3, 3)), {"parents": [-1, 2, 0]}, r"listed before its child.*got \[-1, 2, 0\]"),
        (np.zeros((2, 3, 3)), {"parents": [-1, 1, 0]}, r"got \[-1, 1, 0\]"),
        (np.zeros((2, 3, 3)), {"parents": [-1, 0, -1]}, r"got \[-1, 0, -1\]"),
        (np.zeros((2, 24, 3)), {"translation": np.zeros((2, 2))}, r"translation must have shape \(2, 3\), got \(2, 2\)"),
        (np.zeros((2, 24, 3)), {"translation": np.zeros(3)}, r"translation must have shape \(2, 3\), got \(3,\)"),
    ],
)
def test_forward_kinematics_messages(rotations, options, message):
    with pytest.raises(ParameterError, match=message):
        forward_kinematics(rotations, **{**ARGS, **options})


def test_valid_chains_of_three_joints():
    # A chain 0 -> 1 -> 2 and a fork 0 -> {1, 2}, with 90 degree turns about z.
    rest = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    turn = np.zeros((1, 3, 3))
    turn[0, :, 2] = np.pi / 2
    chain = forward_kinematics(turn, rest_joints=rest, parents=[-1, 0, 1])
    np.testing.assert_allclose(chain[0], [[0, 0, 0], [0, 1, 0], [-1, 1, 0]], atol=1e-12)
    fork = forward_kinematics(turn, rest_joints=rest, parents=[-1, 0, 0])
    np.testing.assert_allclose(fork[0], [[0, 0, 0], [0, 1, 0], [0, 2, 0]], atol=1e-12)


@pytest.mark.parametrize(
    ("function", "poses", "message"),
    [
        (smpl_joints, np.zeros((2, 71)), r"poses must have shape \(T, 72\) or \(T, 24, 3\) axis-angle, got \(2, 71\)"),
        (smpl_joints, np.zeros((2, 69)), r"got \(2, 69\)"),
        (smpl_joints, np.zeros((2, 23, 3)), r"got \(2, 23, 3\)"),
        (smpl_joints, np.zeros((2, 24, 2)), r"got \(2, 24, 2\)"),
    ],
)
def test_pose_shapes_are_named(function, poses, message):
    with pytest.raises(ParameterError, match=message):
        function(poses)


def test_npz_members_before_the_required_keys_are_skipped(tmp_path, rng):
    # A model file whose first members are not model arrays: every required
    # key after them is still read.  J = J_regressor (v_template + shapedirs . betas).
    from motionkit.body import load_body_model

    n_vertices, n_betas = 60, 10
    parents = np.array(SMPL_PARENTS_24)
    regressor = rng.dirichlet(np.ones(n_vertices), size=24)
    model = {
        "a_note": np.array([1.0]),
        "b_extra": np.zeros((2, 2)),
        "v_template": rng.normal(0, 0.3, (n_vertices, 3)),
        "shapedirs": rng.normal(0, 0.01, (n_vertices, 3, n_betas)),
        "J_regressor": regressor,
        "kintree_table": np.stack([np.where(parents < 0, 4294967295, parents), np.arange(24)]).astype(np.int64),
    }
    path = tmp_path / "SMPL_NEUTRAL.npz"
    np.savez(path, **model)
    body = load_body_model(path)
    betas = rng.normal(size=n_betas)
    expected = regressor @ (model["v_template"] + model["shapedirs"] @ betas)
    np.testing.assert_allclose(body.rest_joints(betas), expected, atol=1e-12)


def _model_arrays(rng, n_vertices=60, n_betas=10):
    parents = np.array(SMPL_PARENTS_24)
    return {
        "v_template": rng.normal(0, 0.3, (n_vertices, 3)),
        "shapedirs": rng.normal(0, 0.01, (n_vertices, 3, n_betas)),
        "J_regressor": rng.dirichlet(np.ones(n_vertices), size=24),
        "kintree_table": np.stack([np.where(parents < 0, 4294967295, parents), np.arange(24)]).astype(np.int64),
    }


def test_npz_object_members_of_any_size_and_header_version(tmp_path, rng):
    # An object-dtype member with many elements (kintree_table as Python ints),
    # written with the version 2.0 .npy header, is read by the restricted unpickler.
    import zipfile

    from numpy.lib import format as npy_format

    from motionkit.body import load_body_model

    model = _model_arrays(rng)
    path = tmp_path / "SMPLH_NEUTRAL.npz"
    with zipfile.ZipFile(path, "w") as archive:
        for name, value in model.items():
            with archive.open(name + ".npy", "w") as member:
                if name == "kintree_table":
                    npy_format.write_array(member, value.astype(object), version=(2, 0), allow_pickle=True)
                else:
                    npy_format.write_array(member, value, version=(1, 0))
    body = load_body_model(path)
    betas = rng.normal(size=10)
    expected = model["J_regressor"] @ (model["v_template"] + model["shapedirs"] @ betas)
    np.testing.assert_allclose(body.rest_joints(betas), expected, atol=1e-12)
    # Betas as a (1, 10) row are flattened.
    np.testing.assert_allclose(body.rest_joints(betas[None]), expected, atol=1e-12)


def test_rest_joints_accept_trailing_zero_betas_and_name_bad_ones(tmp_path, rng):
    from motionkit.body import load_body_model

    model = _model_arrays(rng)
    np.savez(tmp_path / "SMPL_NEUTRAL.npz", **model)
    body = load_body_model(tmp_path / "SMPL_NEUTRAL.npz")
    betas = rng.normal(size=10)
    expected = model["J_regressor"] @ (model["v_template"] + model["shapedirs"] @ betas)
    # Zero coefficients beyond the model's 10 shape directions are allowed (and dropped).
    np.testing.assert_allclose(body.rest_joints(np.concatenate([betas, [0.0, 0.0]])), expected, atol=1e-12)
    with pytest.raises(ValueError, match=r"only 10 shape directions"):
        body.rest_joints(np.concatenate([betas, [0.0, 1.0]]))
    with pytest.raises(ParameterError, match=r"^betas contains NaN or inf values$"):
        body.rest_joints(np.full(10, np.nan))


def test_parents_may_be_any_integer_like_array(poses):
    expected = reference_fk(poses, SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24)
    for parents in (np.asarray(SMPL_PARENTS_24)[None], np.asarray(SMPL_PARENTS_24, dtype=float)):
        out = forward_kinematics(poses, rest_joints=SMPL_MALE_REST_JOINTS, parents=parents)
        np.testing.assert_allclose(out, expected, atol=1e-12)


def test_smplx_body_joints_names_its_pose_shape():
    with pytest.raises(ParameterError, match=r"^poses must have shape \(T, 66\) or \(T, 22, 3\) axis-angle, got \(2, 65\)$"):
        smplx_body_joints(np.zeros((2, 65)), rest_joints=SMPL_MALE_REST_JOINTS)


def test_float32_inputs_are_posed_in_float64(poses, rng):
    rotations32 = poses.astype(np.float32)
    rest32 = SMPL_MALE_REST_JOINTS.astype(np.float32)
    expected = reference_fk(rotations32.astype(np.float64), rest32.astype(np.float64), SMPL_PARENTS_24)
    out = forward_kinematics(rotations32, rest_joints=rest32, parents=SMPL_PARENTS_24)
    assert out.dtype == np.float64
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"rotations": np.full((2, 24, 3), np.nan)}, r"^rotations contains NaN"),
        ({"translation": np.full((2, 3), np.inf)}, r"^translation contains NaN"),
    ],
)
def test_non_finite_inputs_are_named(options, message):
    arguments = {"rotations": np.zeros((2, 24, 3)), **ARGS, **options}
    rotations = arguments.pop("rotations")
    with pytest.raises(ParameterError, match=message):
        forward_kinematics(rotations, **arguments)


def test_float32_rotation_matrices_are_posed_in_float64(poses):
    matrices32 = Rotation.from_rotvec(poses.reshape(-1, 3)).as_matrix().reshape(3, 24, 3, 3).astype(np.float32)
    # The reference FK of the same float32 matrices, in float64.
    rotvecs = Rotation.from_matrix(matrices32.astype(np.float64).reshape(-1, 3, 3)).as_rotvec().reshape(3, 24, 3)
    expected = reference_fk(rotvecs, SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24)
    out = forward_kinematics(matrices32, **ARGS)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-6)
    # float32 arithmetic would leave errors of ~1e-7 m; float64 keeps the float32 matrices' own error only.
    exact = forward_kinematics(matrices32.astype(np.float64), **ARGS)
    np.testing.assert_allclose(out, exact, rtol=0, atol=1e-14)


def test_parent_of_joint_1_must_be_the_root():
    with pytest.raises(ParameterError, match=r"^parents must have parents\[0\] == -1 and every other parent listed before its child, got \[-1, -1, 0\]$"):
        forward_kinematics(np.zeros((1, 3, 3)), rest_joints=np.zeros((3, 3)), parents=[-1, -1, 0])


# --- restricted unpickler: sparse matrices and Python-2 strings -----------------------------------

@pytest.mark.parametrize("fmt", ["csr", "csc", "coo"])
@pytest.mark.parametrize("protocol", [2, 5])
def test_pickled_scipy_sparse_matrices_become_their_dense_arrays(fmt, protocol, rng):
    import pickle

    import scipy.sparse

    from motionkit.body.safe_pickle import safe_load_pickle, to_array

    dense = np.where(rng.random((5, 7)) < 0.3, rng.normal(size=(5, 7)), 0.0)
    dense[0, 0] = 2.0  # at least one entry
    matrix = scipy.sparse.coo_matrix(dense).asformat(fmt)
    loaded = to_array(safe_load_pickle(pickle.dumps(matrix, protocol=protocol)))
    np.testing.assert_array_equal(loaded, dense)
    assert loaded.dtype == np.float64


def test_duplicate_coo_entries_are_summed():
    import pickle

    import scipy.sparse

    from motionkit.body.safe_pickle import safe_load_pickle, to_array

    matrix = scipy.sparse.coo_matrix(([1.0, 2.0, 4.0], ([0, 0, 1], [2, 2, 0])), shape=(2, 3))
    np.testing.assert_array_equal(to_array(safe_load_pickle(pickle.dumps(matrix))), [[0, 0, 3.0], [4.0, 0, 0]])


def test_python2_byte_strings_are_read_as_latin1():
    from motionkit.body.safe_pickle import safe_load_pickle

    # Protocol 2, SHORT_BINSTRING of the bytes e9 e8 e0 (what Python 2 wrote for a str).
    import io

    blob = b"\x80\x02U\x03\xe9\xe8\xe0q\x00."
    assert safe_load_pickle(blob) == "\u00e9\u00e8\u00e0"
    assert safe_load_pickle(io.BytesIO(blob)) == "\u00e9\u00e8\u00e0"


@pytest.fixture
def fake_chumpy(monkeypatch):
    """A stand-in ``chumpy.ch.Ch`` class, importable only while pickling."""
    import sys
    import types

    module = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, state):
            self._state = state

        def __getstate__(self):
            return self._state

        def __setstate__(self, state):
            self._state = state

    Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
    module.Ch = Ch
    monkeypatch.setitem(sys.modules, "chumpy", types.ModuleType("chumpy"))
    monkeypatch.setitem(sys.modules, "chumpy.ch", module)
    return Ch


def test_chumpy_values_are_recovered_from_x_or_a(fake_chumpy):
    import pickle

    from motionkit.body.safe_pickle import safe_load_pickle, to_array

    values = np.arange(6.0).reshape(2, 3)
    for state in ({"x": values}, {"x": fake_chumpy({}), "a": values}, ({"x": values}, {"slot": 1})):
        blob = pickle.dumps(fake_chumpy(state), protocol=2)
        np.testing.assert_array_equal(to_array(safe_load_pickle(blob)), values)
    blob = pickle.dumps(fake_chumpy({"y": values}), protocol=2)
    with pytest.raises(TypeError, match=r"cannot recover an array from .*state keys \['y'\]"):
        to_array(safe_load_pickle(blob))


@pytest.fixture
def fake_old_scipy(monkeypatch):
    """Stand-ins for sparse classes of old scipy, whose pickled state uses other keys."""
    import sys
    import types

    module = types.ModuleType("scipy.sparse.old_layout")

    def make(name):
        class Matrix:
            def __init__(self, state):
                self._state = state

            def __getstate__(self):
                return self._state

            def __setstate__(self, state):
                self._state = state

        Matrix.__module__, Matrix.__qualname__, Matrix.__name__ = module.__name__, name, name
        setattr(module, name, Matrix)
        return Matrix

    classes = {name: make(name) for name in ("csr_matrix", "coo_matrix", "bare")}
    monkeypatch.setitem(sys.modules, module.__name__, module)
    return classes


def test_old_scipy_sparse_states(fake_old_scipy):
    import pickle

    from motionkit.body.safe_pickle import safe_load_pickle, to_array

    expected = np.array([[0.0, 2.0, 0.0], [5.0, 0.0, 1.0]])
    # "shape" instead of "_shape", no "format" key: the class name says csr.
    csr = fake_old_scipy["csr_matrix"]({"shape": (2, 3), "data": [2.0, 5.0, 1.0], "indices": [1, 0, 2], "indptr": [0, 1, 3]})
    # "row" / "col" instead of "coords".
    coo = fake_old_scipy["coo_matrix"]({"shape": (2, 3), "data": [2.0, 5.0, 1.0], "row": [0, 1, 1], "col": [1, 0, 2]})
    for matrix in (csr, coo):
        np.testing.assert_array_equal(to_array(safe_load_pickle(pickle.dumps(matrix, protocol=2))), expected)
    flat = fake_old_scipy["csr_matrix"]({"shape": (6,), "data": [], "indices": [], "indptr": [0]})
    with pytest.raises(TypeError, match=r"^sparse matrix without a 2-d shape \(state keys \['data', 'indices', 'indptr', 'shape'\]\)$"):
        to_array(safe_load_pickle(pickle.dumps(flat, protocol=2)))
    # A state that is not a dict counts as an empty one.
    with pytest.raises(TypeError, match=r"^sparse matrix without a 2-d shape \(state keys \[\]\)$"):
        to_array(safe_load_pickle(pickle.dumps(fake_old_scipy["bare"]([1, 2, 3]), protocol=2)))


# --- body model files: metadata, SMPL-H shape space, messages --------------------------------------

def _write_npz(path, arrays):
    np.savez(path, **arrays)
    return path


def test_model_metadata_and_smplh_shape_space(tmp_path, rng):
    import hashlib

    from motionkit.body import load_body_model

    # 52 joints make an SMPL-H model, whose shape space is cut to its 16 betas.
    model = _model_arrays(rng, n_betas=20)
    parents = np.array(list(SMPL_PARENTS_24[:22]) + [20] * 15 + [21] * 15)
    model["J_regressor"] = rng.dirichlet(np.ones(60), size=52)
    model["kintree_table"] = np.stack([np.where(parents < 0, 4294967295, parents), np.arange(52)]).astype(np.int64)
    path = _write_npz(tmp_path / "SMPLH_NEUTRAL.npz", model)
    body = load_body_model(path)
    assert body.model_type == "smplh" and body.num_shape_coeffs == 16 and body.num_joints == 52
    assert body.path == str(path) and body.num_vertices == 60
    assert body.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    np.testing.assert_array_equal(body.parents, parents)
    betas = rng.normal(size=16)
    expected = model["J_regressor"] @ (model["v_template"] + model["shapedirs"][:, :, :16] @ betas)
    np.testing.assert_allclose(body.rest_joints(betas), expected, atol=1e-12)
    # An unknown joint count is named by it.
    odd = _model_arrays(rng)
    odd["J_regressor"] = rng.dirichlet(np.ones(60), size=23)
    odd["kintree_table"] = odd["kintree_table"][:, :23]
    assert load_body_model(_write_npz(tmp_path / "odd.npz", odd)).model_type == "23-joint"


def test_float32_model_files_are_used_in_float64(tmp_path, rng):
    from motionkit.body import load_body_model

    model = {k: (v.astype(np.float32) if v.dtype == np.float64 else v) for k, v in _model_arrays(rng).items()}
    body = load_body_model(_write_npz(tmp_path / "SMPL_NEUTRAL.npz", model))
    betas = rng.normal(size=10)
    f64 = {k: v.astype(np.float64) for k, v in model.items()}
    expected = f64["J_regressor"] @ (f64["v_template"] + f64["shapedirs"] @ betas)
    np.testing.assert_allclose(body.rest_joints(betas), expected, rtol=0, atol=1e-13)


def test_model_file_messages(tmp_path, rng):
    import pickle

    from motionkit import MotionkitError
    from motionkit.body import load_body_model

    model = _model_arrays(rng)
    incomplete = {k: v for k, v in model.items() if k not in ("J_regressor", "kintree_table")}
    path = _write_npz(tmp_path / "a.npz", incomplete)
    with pytest.raises(MotionkitError, match=rf"^body model {path} lacks J_regressor, kintree_table$"):
        load_body_model(path)
    listed = tmp_path / "b.pkl"
    listed.write_bytes(pickle.dumps([1, 2]))
    with pytest.raises(MotionkitError, match=rf"^{listed}: expected a dict of model arrays, got list$"):
        load_body_model(listed)
    for key, bad in (("v_template", np.zeros((59, 3))), ("shapedirs", np.zeros((59, 3, 10)))):
        broken = _write_npz(tmp_path / f"c_{key}.npz", {**model, key: bad})
        with pytest.raises(MotionkitError, match=rf"^body model {broken}: v_template \(\d+, 3\) and shapedirs \(\d+, 3, 10\) disagree$"):
            load_body_model(broken)
    for bad in (np.zeros((24, 59)), np.zeros(60)):
        broken = _write_npz(tmp_path / f"d{bad.ndim}.npz", {**model, "J_regressor": bad})
        with pytest.raises(MotionkitError, match=rf"^body model {broken}: J_regressor has shape {re_shape(bad.shape)}, expected \(J, 60\)$"):
            load_body_model(broken)


def re_shape(shape) -> str:
    import re

    return re.escape(str(shape))


def test_a_single_shape_direction_may_be_stored_without_its_axis(tmp_path, rng):
    from motionkit.body import load_body_model

    model = _model_arrays(rng)
    model["shapedirs"] = model["shapedirs"][:, :, 0]  # (V, 3)
    body = load_body_model(_write_npz(tmp_path / "one.npz", model))
    assert body.num_shape_coeffs == 1
    expected = model["J_regressor"] @ (model["v_template"] + model["shapedirs"] * 0.7)
    np.testing.assert_allclose(body.rest_joints([0.7]), expected, atol=1e-12)


def test_unreadable_model_arrays_are_reported_with_the_path(tmp_path, rng, fake_chumpy):
    import pickle

    from motionkit import MotionkitError
    from motionkit.body import load_body_model

    model = _model_arrays(rng)
    path = tmp_path / "SMPL_E.pkl"
    path.write_bytes(pickle.dumps({**model, "v_template": fake_chumpy({"y": 1.0})}, protocol=2))
    with pytest.raises(MotionkitError, match=rf"^body model {path}: cannot recover an array from "):
        load_body_model(path)
    body = load_body_model(_write_npz(tmp_path / "f.npz", model))
    assert body.parents.dtype == np.int64
