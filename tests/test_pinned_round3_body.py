"""Body pins of the third mutation round (issue 16): SMPL-H FK and model-file messages.

The expectations come from ``tests/independent_fk.py`` (a per-joint loop on
``scipy.spatial.transform.Rotation``) and from the model file itself: the tree
is the file's ``kintree_table[0]`` and the rest joints ``J_regressor @ v_template``
(betas = 0), both read here with plain numpy, not through motionkit.  The
model-file messages are the documented ones: the file named, the key missing.
"""

from __future__ import annotations

import io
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


# ------------------------------------------------------------------------------------- restricted unpickler
#
# Pickles are written opcode by opcode (protocol 2: GLOBAL "c module\nname\n", MARK "(", TUPLE "t",
# REDUCE "R", BUILD "b"), so that each names exactly the globals and states under test.


@pytest.fixture
def fresh_allow_list(monkeypatch):
    """The unpickler builds its allow-list at its first use and keeps it for the process: build it anew here."""
    from motionkit.body.safe_pickle import _RestrictedUnpickler

    monkeypatch.setattr(_RestrictedUnpickler, "_table", None)


def _ops(value) -> bytes:
    """The opcodes of a plain value (protocol 2, without its PROTO and STOP)."""
    return pickle.dumps(value, protocol=2)[2:-1]


def _global(module: str, name: str) -> bytes:
    return b"c" + module.encode() + b"\n" + name.encode() + b"\n"


def _call(module: str, name: str, *args: bytes) -> bytes:
    return _global(module, name) + b"(" + b"".join(args) + b"tR"


def _tuple(*items: bytes) -> bytes:
    return b"(" + b"".join(items) + b"t"


_PLAIN_F8_STATE = (3, "<", None, None, None, -1, -1, 0)


def _dtype(spec="f8", state=_PLAIN_F8_STATE, module="numpy", align=False, copy=True) -> bytes:
    return _call(module, "dtype", _ops(spec), _ops(align), _ops(copy)) + (_ops(state) + b"b" if state else b"")


def _array(values, *, multiarray="numpy._core.multiarray", ndarray="numpy", dtype=None, state=None) -> bytes:
    """A numpy array the way numpy pickles it: _reconstruct(ndarray, (0,), b"b"), then BUILD with its state."""
    values = np.ascontiguousarray(values)
    reconstructed = _call(multiarray, "_reconstruct", _global(ndarray, "ndarray"), _ops((0,)), _ops(b"b"))
    if state is None:
        dtype = dtype if dtype is not None else _dtype(values.dtype.str[1:], (3, values.dtype.str[0], None, None,
                                                                               None, -1, -1, 0))
        state = _tuple(_ops(1), _ops(values.shape), dtype, _ops(False), _ops(values.tobytes()))
    return reconstructed + state + b"b"


def _load(ops: bytes, **options):
    from motionkit.body.safe_pickle import safe_load_pickle

    return safe_load_pickle(b"\x80\x02" + ops + b".", **options)


def _refused(ops: bytes, message: str, **options):
    from motionkit.body.safe_pickle import UnsafePickleError

    with pytest.raises(UnsafePickleError, match=message):
        _load(ops, **options)


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("multiarray", ["numpy._core.multiarray", "numpy.core.multiarray"])
@pytest.mark.parametrize("ndarray", ["numpy", "numpy.core.numeric", "numpy._core.numeric", "numpy.core.multiarray",
                                     "numpy._core.multiarray"])
def test_arrays_of_numpy_1_and_2_module_names_load(multiarray, ndarray):
    # numpy 1.x pickles name numpy.core.*, numpy 2.x numpy._core.*; ndarray and dtype are found under each
    values = np.arange(6.0).reshape(2, 3)
    loaded = _load(_array(values, multiarray=multiarray, ndarray=ndarray,
                          state=_tuple(_ops(1), _ops((2, 3)), _dtype(module=ndarray), _ops(False),
                                       _ops(values.tobytes()))))
    np.testing.assert_array_equal(loaded, values)
    assert loaded.dtype == np.float64


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("multiarray", ["numpy._core.multiarray", "numpy.core.multiarray"])
def test_numpy_scalars_load(multiarray):
    ops = _call(multiarray, "scalar", _dtype(), _ops(np.float64(1.5).tobytes()))
    value = _load(ops)
    assert type(value) is np.float64 and value == 1.5
    # Python-2 pickles carry the bytes as a latin-1 str
    value = _load(_call(multiarray, "scalar", _dtype(), _ops(np.float64(-2.25).tobytes().decode("latin1"))))
    assert type(value) is np.float64 and value == -2.25
    _refused(_call(multiarray, "scalar", _dtype(), _ops(b"\x00" * 4)),
             r"^refused numpy scalar of <f8 from bytes data$")
    _refused(_call(multiarray, "scalar", _dtype(), _ops(7)), r"^refused numpy scalar of <f8 from int data$")


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("module", ["numpy._core.numeric", "numpy.core.numeric"])
@pytest.mark.parametrize("order", ["C", "F"])
def test_protocol_5_arrays_load_in_their_memory_order(module, order):
    values = np.arange(6.0).reshape(2, 3)
    data = values.tobytes(order=order)
    loaded = _load(_call(module, "_frombuffer", _ops(data), _dtype(), _ops((2, 3)), _ops(order)))
    np.testing.assert_array_equal(loaded, values)
    assert loaded.flags["F_CONTIGUOUS" if order == "F" else "C_CONTIGUOUS"]
    _refused(_call(module, "_frombuffer", _ops(data[:-8]), _dtype(), _ops((2, 3)), _ops(order)),
             r"^refused _frombuffer: the buffer does not hold a \(2, 3\) array of <f8$")


@pytest.mark.usefixtures("fresh_allow_list")
def test_numpy_dtype_classes_make_only_numeric_dtypes():
    assert _load(_call("numpy.dtypes", "Float32DType", )) == np.dtype("float32")
    _refused(_call("numpy.dtypes", "ObjectDType"), r"^refused to build an array: pickle: holds dtype '\|O'; ")
    _refused(_call("numpy.dtypes", "Float64DType", _ops(1), _ops(2)), r"^refused Float64DType\(1, 2\): ")


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("state, message", [
    ([1, (2,), None, False, b""], r"^refused array state: expected \(version, shape, dtype, is_fortran, data\)$"),
    ((1, (2,), None), r"^refused array state: expected \(version, shape, dtype, is_fortran, data\)$"),
    ("is_fortran", r"^refused array state: is_fortran is not a bool$"),
    ("data", r"^refused array state: data is a list, expected raw bytes$"),
    ("short", r"^refused array state: shape \(2,\) of <f8 needs 16 bytes, the pickle holds 8$"),
])
def test_array_states_are_checked(state, message):
    dtype = _dtype()
    states = {
        "is_fortran": _tuple(_ops(1), _ops((2,)), dtype, _ops("yes"), _ops(b"\x00" * 16)),
        "data": _tuple(_ops(1), _ops((2,)), dtype, _ops(False), _ops([0.0, 1.0])),
        "short": _tuple(_ops(1), _ops((2,)), dtype, _ops(False), _ops(b"\x00" * 8)),
    }
    _refused(_array(np.zeros(2), state=states[state] if isinstance(state, str) else _ops(state)), message)


@pytest.mark.usefixtures("fresh_allow_list")
def test_array_states_without_a_version_and_object_lists():
    # numpy accepts the 4-item state (shape, dtype, is_fortran, data) of old pickles
    values = np.array([1.5, -2.0])
    loaded = _load(_array(values, state=_tuple(_ops((2,)), _dtype(), _ops(False), _ops(values.tobytes()))))
    np.testing.assert_array_equal(loaded, values)
    object_dtype = _dtype("O8", (3, "|", None, None, None, -1, -1, 63))
    _refused(_array(values, state=_tuple(_ops(1), _ops((3,)), object_dtype, _ops(False), _ops([1, 2]))),
             r"^refused object array state: expected a list of 3 items$", allow_object_arrays=True)
    loaded = _load(_array(values, state=_tuple(_ops(1), _ops((2,)), object_dtype, _ops(False), _ops([1, "x"]))),
                   allow_object_arrays=True)
    assert loaded.dtype == object and loaded.tolist() == [1, "x"]


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("state", [
    (5, "<", None, None, None, -1, -1, 0),        # unknown version
    (3, "x", None, None, None, -1, -1, 0),        # no byte order
    (3,),                                         # truncated
    (3, "<", None, None, None, 16, 8, 0),         # item size override
])
def test_dtype_states_are_checked(state):
    _refused(_dtype(state=state), rf"^refused dtype state {re.escape(repr(state))}: only plain numeric dtypes "
                                  r"\(no fields, sizes or flags\) are allowed$")


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("byteorder, expected", [("=", "=f8"), (">", ">f8"), ("<", "<f8"), ("|", "=i1")])
def test_dtype_states_of_every_byte_order_load(byteorder, expected):
    spec = "i1" if byteorder == "|" else "f8"
    state = (3, byteorder, None, None, None, -1, -1, 0)
    assert _load(_dtype(spec, state)) == np.dtype(expected)
    version_4 = (4, byteorder, None, None, None, -1, -1, 0)
    assert _load(_dtype(spec, version_4)) == np.dtype(expected)


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("args, message", [
    ((5, False, True), r"^refused numpy\.dtype\(5, \.\.\.\): only a type code string is allowed$"),
    (("f8", "no", True), r"^refused numpy\.dtype\('f8', \.\.\.\): only a type code string is allowed$"),
    (("f8", False, "no"), r"^refused numpy\.dtype\('f8', \.\.\.\): only a type code string is allowed$"),
    (("no such type", False, True), r"^refused numpy\.dtype\('no such type'\): data type 'no such type' not "),
    # a structured spec is parsed unaligned (12-byte items), then refused
    (("i4,f8", False, True), r"^refused to build an array: pickle: holds dtype '\|V12'; "),
])
def test_dtype_specs_are_checked(args, message):
    _refused(_call("numpy", "dtype", *map(_ops, args)), message)


@pytest.mark.usefixtures("fresh_allow_list")
def test_dtype_specs_may_be_bytes_and_objects_only_when_asked():
    assert _load(_call("numpy", "dtype", _ops(b"f4"), _ops(False), _ops(True))) == np.dtype("f4")
    _refused(_call("numpy", "dtype", _ops("O8"), _ops(False), _ops(True)), r"^refused to build an array: pickle: ")
    assert _load(_call("numpy", "dtype", _ops("O8"), _ops(False), _ops(True)), allow_object_arrays=True) == object
    # with object arrays allowed, other dtypes are still checked
    _refused(_call("numpy", "dtype", _ops("U3"), _ops(False), _ops(True)),
             r"^refused to build an array: pickle: holds dtype '<U3'; ", allow_object_arrays=True)


@pytest.mark.usefixtures("fresh_allow_list")
@pytest.mark.parametrize("shape, message", [
    ([2], r"^refused array shape \[2\]: expected a tuple of non-negative ints$"),
    ((2.0,), r"^refused array shape \(2\.0,\): expected a tuple of non-negative ints$"),
    ((-1,), r"^refused array shape \(-1,\): expected a tuple of non-negative ints$"),
    ((True,), r"^refused array shape \(True,\): expected a tuple of non-negative ints$"),
    ((1,) * 33, r"^refused array shape with 33 dimensions$"),
])
def test_array_shapes_are_checked(shape, message):
    _refused(_array(np.zeros(1), state=_tuple(_ops(1), _ops(shape), _dtype(), _ops(False), _ops(b""))), message)


@pytest.mark.usefixtures("fresh_allow_list")
def test_numpy_pickles_load_without_warnings():
    import warnings

    values = {"a": np.arange(3.0), "b": np.float32(2.5), "c": np.array([[1, 2]], dtype=">i4")}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. numpy's deprecation of a non-bool dtype(align=...)
        for protocol in (2, 5):
            data = pickle.dumps(values, protocol=protocol)
            expected = pickle.loads(data)  # numpy's own unpickling of this benign pickle
            loaded = _load(data[2:-1])
            for key in values:
                assert loaded[key].dtype == expected[key].dtype and np.array_equal(loaded[key], expected[key])


@pytest.mark.usefixtures("fresh_allow_list")
def test_arrays_of_32_dimensions_load():
    values = np.full((1,) * 32, 2.5)
    np.testing.assert_array_equal(_load(_array(values)), values)


@pytest.mark.usefixtures("fresh_allow_list")
def test_reconstruct_is_bounded_and_only_for_ndarray():
    reconstruct = "numpy._core.multiarray"
    # 512 float64 = 4096 bytes before the state is known: the limit itself is allowed
    empty = _load(_call(reconstruct, "_reconstruct", _global("numpy", "ndarray"), _ops((512,)), _ops("f8")))
    assert empty.shape == (512,) and empty.dtype == np.float64
    _refused(_call(reconstruct, "_reconstruct", _global("numpy", "ndarray"), _ops((513,)), _ops("f8")),
             r"^refused _reconstruct of a \(513,\) array before its data is known$")
    # an array that never receives its state keeps the dtype it was made with, here given as a dtype
    kept = _load(_call(reconstruct, "_reconstruct", _global("numpy", "ndarray"), _ops((3,)), _dtype("f4")))
    assert kept.shape == (3,) and kept.dtype == np.float32
    _refused(_call(reconstruct, "_reconstruct", _global("builtins", "set"), _ops((0,)), _ops("b")),
             r"^refused _reconstruct of <class 'set'>: only numpy\.ndarray is allowed$")


@pytest.mark.usefixtures("fresh_allow_list")
def test_bytearrays_and_bytes_of_the_file():
    # protocol 2 (Python 3): bytearray(_codecs.encode(text, "latin1")); empty: bytearray(); Python 2: (text, "latin-1")
    assert _load(_ops(bytearray(b"a\xffb"))) == bytearray(b"a\xffb")
    assert _load(_ops(bytearray())) == bytearray()
    for encoding in ("latin-1", "latin1"):
        assert _load(_call("__builtin__", "bytearray", _ops("a\xffb"), _ops(encoding))) == bytearray(b"a\xffb")
    assert _load(_call("builtins", "bytearray", _ops("ab"))) == bytearray(b"ab")
    assert _load(pickle.dumps(bytearray(b"xy"), protocol=3)[2:-1]) == bytearray(b"xy")  # bytearray(b"xy")
    for args in ((_ops(16),), (_ops("ab"), _ops("utf-8")), (_ops("ab"), _ops("latin1"), _ops("latin-1")),
                 (_ops(b"ab"), _ops("latin1"))):
        kind = "int" if args[0] == _ops(16) else "str" if args[0] == _ops("ab") else "bytes"
        _refused(_call("builtins", "bytearray", *args),
                 rf"^refused bytearray\({kind}\): only bytes from the file are allowed$")
    assert _load(_ops(b"")) == b"" and _load(_ops(b"a\xff")) == b"a\xff"
    assert _load(_call("builtins", "bytes", _ops(bytearray(b"cd")))) == b"cd"
    for args in ((_ops(10),), (_ops(b"a"), _ops(b"b"))):
        _refused(_call("builtins", "bytes", *args), r"^refused bytes\(\.\.\.\): only bytes from the file are allowed$")


@pytest.mark.usefixtures("fresh_allow_list")
def test_codecs_encode_is_latin1_only_and_strict():
    assert _load(_call("_codecs", "encode", _ops("a\xff"), _ops("latin-1"))) == b"a\xff"
    _refused(_call("_codecs", "encode", _ops("ab")), r"^refused _codecs\.encode with encoding 'utf-8'$")
    _refused(_call("_codecs", "encode", _ops("ab"), _ops("utf-8")), r"^refused _codecs\.encode with encoding 'utf-8'$")
    _refused(_call("_codecs", "encode", _ops(b"ab"), _ops("latin1")),  # bytes are not text
             r"^refused _codecs\.encode with encoding 'latin1'$")
    # whatever error handler the pickle names, text latin-1 cannot encode is an error, never dropped
    for errors in ("ignore", "strict", "STRICT"):
        with pytest.raises(UnicodeEncodeError):
            _load(_call("_codecs", "encode", _ops("a\u20ac"), _ops("latin1"), _ops(errors)))


class _Ch:
    """Pickled by reference as chumpy.ch.Ch (a stand-in module is registered while pickling)."""


@pytest.mark.usefixtures("fresh_allow_list")
def test_copyreg_reconstructor_makes_only_placeholders():
    from motionkit.body.safe_pickle import to_array

    state = _ops({"x": np.arange(3.0)})
    # protocol 0/1 objects: copyreg._reconstructor(cls, base, state), the state given with the call
    ch = _load(_call("copy_reg", "_reconstructor", _global("chumpy.ch", "Ch"), _global("__builtin__", "object"), state))
    np.testing.assert_array_equal(to_array(ch), [0.0, 1.0, 2.0])
    blank = _load(_call("copy_reg", "_reconstructor", _global("chumpy.ch", "Ch"), _global("__builtin__", "object"),
                        _ops(None)))
    assert blank.state is None
    _refused(_call("copy_reg", "_reconstructor", _global("__builtin__", "set"), _global("__builtin__", "object"),
                   _ops(None)), r"^refused copyreg\._reconstructor for <class 'set'>$")


@pytest.mark.usefixtures("fresh_allow_list")
def test_python2_names_are_mapped_then_checked_and_other_states_refused():
    _refused(_global("__builtin__", "unicode"), r"^refused to load global builtins\.str: only numpy arrays and "
                                                r"plain containers are allowed$")
    _refused(_call("__builtin__", "set") + _ops({"a": 1}) + b"b", r"^refused to restore the state of a set$")


@pytest.mark.usefixtures("fresh_allow_list")
def test_sparse_states_read_their_own_format_and_dtypes():
    from motionkit.body.safe_pickle import to_array

    def sparse(name, state):
        return to_array(_load(_call("scipy.sparse._base", name) + _ops(state) + b"b"))

    # index arrays stored as whole floats are used as integers, data (even as text) as float64; the state's
    # format wins over the class name
    csr = {"format": "csr", "_shape": (2, 3), "data": ["1.5", "2"],
           "indices": np.array([2.0, 0.0]), "indptr": np.array([0.0, 1.0, 2.0])}
    np.testing.assert_array_equal(sparse("spmatrix", csr), [[0, 0, 1.5], [2.0, 0, 0]])
    coo = {"format": "coo", "_shape": (2, 2), "data": ["3", "4"], "row": np.array([1.0, 0.0]),
           "col": np.array([0.0, 1.0])}
    np.testing.assert_array_equal(sparse("spmatrix", coo), [[0, 4], [3, 0]])
    with pytest.raises(TypeError, match=r"^unsupported sparse format 'dok'$"):
        sparse("dok_matrix", {"_shape": (1, 1)})


@pytest.mark.usefixtures("fresh_allow_list")
def test_pickle_size_limits(tmp_path):
    from motionkit.body.safe_pickle import safe_load_pickle
    from motionkit.io import InputFileError

    data = pickle.dumps(np.arange(4.0), protocol=2)
    np.testing.assert_array_equal(safe_load_pickle(data, max_bytes=len(data)), np.arange(4.0))
    with pytest.raises(InputFileError, match=rf"^pickle of more than the {len(data) - 1}-byte limit \(raise it "
                                             r"with MOTIONKIT_MAX_INPUT_BYTES\)$"):
        safe_load_pickle(data, max_bytes=len(data) - 1)
    path = tmp_path / "motion.pkl"
    path.write_bytes(data)
    np.testing.assert_array_equal(safe_load_pickle(path, max_bytes=len(data)), np.arange(4.0))
    # a path is refused by its size, before it is read
    with pytest.raises(InputFileError, match=rf"^{re.escape(str(path))}: {len(data)} bytes, more than the limit of "
                                             rf"{len(data) - 1} \(raise it with max_bytes= or MOTIONKIT_MAX_INPUT"):
        safe_load_pickle(path, max_bytes=len(data) - 1)

    class Endless(io.RawIOBase):
        """A stream that never ends: only a bounded read returns."""

        consumed = 0

        def read(self, size=-1):
            if size is None or size < 0:
                raise AssertionError("unbounded read of an endless stream")
            self.consumed += size
            return b"\x80" * size

    stream = Endless()
    with pytest.raises(InputFileError, match=r"^pickle of more than the 64-byte limit"):
        safe_load_pickle(stream, max_bytes=64)
    assert stream.consumed == 65  # one byte past the limit tells that there is more
