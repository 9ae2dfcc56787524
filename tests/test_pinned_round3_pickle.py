"""Pins for the restricted unpickler (issue 16): what it accepts is what ``pickle.loads`` gives, what it
refuses is refused with its own message.

Pickles are made by the real pickler (numpy arrays, scalars, dtypes, bytes of every protocol) or forged
with ``__reduce__`` stand-ins that write exactly the opcodes a hostile file would (see hostile_pickles.py).
"""

import _codecs
import copyreg
import io
import pickle
import re
import sys
import types
import warnings

import numpy as np
import pytest

import hostile_pickles as forged
from hostile_pickles import _Reduce, array_with_state, dtype_with_state, multiarray
from motionkit.body import UnsafePickleError, safe_load_pickle
from motionkit.body.safe_pickle import to_array
from motionkit.io import InputFileError

PLAIN = (3, "<", None, None, None, -1, -1, 0)
NUMERIC_REFUSAL = "expected a numeric array (bool, int, float or complex; object and structured arrays are refused)"


def _refused(message):
    return pytest.raises(UnsafePickleError, match="^" + re.escape(message) + "$")


def _quiet_loads(blob):
    """The plain unpickler, as the reference (numpy.core.* names warn on numpy 2)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pickle.loads(blob)


def _renamed(blob: bytes, old: str, new: str) -> bytes:
    """A protocol-2 pickle with one GLOBAL ``module\\nname`` line renamed (how numpy 1.x names the same thing)."""
    old_line, new_line = f"c{old.replace(':', chr(10))}\n".encode(), f"c{new.replace(':', chr(10))}\n".encode()
    assert old_line in blob
    return blob.replace(old_line, new_line)


# --- the allow-list: every name numpy 1.x and 2.x pickles use ----------------------------------------

ARRAY_MODULES = ["numpy", "numpy.core.numeric", "numpy._core.numeric", "numpy.core.multiarray", "numpy._core.multiarray"]


@pytest.mark.parametrize("reconstruct_module", ["numpy.core.multiarray", "numpy._core.multiarray"])
@pytest.mark.parametrize("array_module", ARRAY_MODULES)
def test_arrays_load_under_the_numpy_1_and_2_module_names(reconstruct_module, array_module):
    value = np.arange(6.0).reshape(2, 3) - 2.5
    blob = pickle.dumps(value, protocol=2)
    blob = _renamed(blob, "numpy._core.multiarray:_reconstruct", f"{reconstruct_module}:_reconstruct")
    blob = _renamed(blob, "numpy:ndarray", f"{array_module}:ndarray")
    blob = _renamed(blob, "numpy:dtype", f"{array_module}:dtype")
    loaded = safe_load_pickle(blob)
    np.testing.assert_array_equal(loaded, _quiet_loads(blob))
    np.testing.assert_array_equal(loaded, value)


@pytest.mark.parametrize("module", ["numpy.core.multiarray", "numpy._core.multiarray"])
def test_numpy_scalars_load_under_both_module_names(module):
    for value in (np.float64(-2.5), np.int32(7), np.complex64(1 - 2j), np.bool_(True)):
        for protocol in (2, 3):
            blob = _renamed(pickle.dumps(value, protocol=protocol), "numpy._core.multiarray:scalar", f"{module}:scalar")
            loaded = safe_load_pickle(blob)
            assert loaded == _quiet_loads(blob) == value and loaded.dtype == value.dtype


@pytest.mark.parametrize("module", ["numpy.core.numeric", "numpy._core.numeric"])
@pytest.mark.parametrize("order", ["C", "F"])
def test_protocol_5_frombuffer_under_both_module_names(module, order):
    from numpy._core import numeric

    value = np.asarray(np.arange(12.0).reshape(3, 4), order=order)
    raw = value.tobytes(order="A")
    blob = pickle.dumps(_Reduce(numeric._frombuffer, (bytearray(raw), value.dtype, value.shape, order)), protocol=2)
    blob = _renamed(blob, "numpy._core.numeric:_frombuffer", f"{module}:_frombuffer")
    np.testing.assert_array_equal(safe_load_pickle(blob), _quiet_loads(blob))
    np.testing.assert_array_equal(safe_load_pickle(blob), value)
    # And what numpy itself writes at protocol 5 (in-band buffers).
    np.testing.assert_array_equal(safe_load_pickle(pickle.dumps(value, protocol=5)), value)


def test_numpy_dtype_classes_give_plain_numeric_dtypes_only():
    checked = 0
    for name in dir(np.dtypes):
        cls = getattr(np.dtypes, name)
        if not (name.endswith("DType") and isinstance(cls, type)):
            continue
        try:
            expected = cls()
        except TypeError:
            continue
        blob = pickle.dumps(_Reduce(cls, ()), protocol=2)
        if expected.kind in "biufc":
            assert safe_load_pickle(blob) == expected, name
            checked += 1
        else:
            with _refused(f"refused to build an array: pickle: holds dtype {expected.str!r}; {NUMERIC_REFUSAL}"):
                safe_load_pickle(blob)
    assert checked >= 14  # bool, 8 ints, 3-4 floats, 2-3 complex
    with _refused("refused Float64DType(1,): currently only the no-argument instantiation is supported; "
                  "use `np.dtype` instead."):
        safe_load_pickle(pickle.dumps(_Reduce(np.dtypes.Float64DType, (1,)), protocol=2))


def test_python2_names_are_mapped_before_the_allow_list():
    # __builtin__.xrange is builtins.range under Python 3: refused under that name.
    with _refused("refused to load global builtins.range: only numpy arrays and plain containers are allowed"):
        safe_load_pickle(b"c__builtin__\nxrange\n(K\x03tR.")
    assert safe_load_pickle(b"c__builtin__\nset\n((lp0\nI1\naI2\natR.") == {1, 2}


def test_loading_warns_about_nothing():
    value = np.arange(4.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for protocol in (0, 2, 5):
            np.testing.assert_array_equal(safe_load_pickle(pickle.dumps(value, protocol=protocol)), value)


# --- dtypes ---------------------------------------------------------------------------------------------

def test_numpy_dtype_calls():
    # numpy.dtype(spec) with the defaults, as a pickle may write it: still a private copy.
    before = np.dtype("f8").byteorder
    for allow in (False, True):
        loaded = safe_load_pickle(pickle.dumps(_Reduce(np.dtype, ("f8",), (3, ">", None, None, None, -1, -1, 0)),
                                               protocol=2), allow_object_arrays=allow)
        assert loaded == np.dtype(">f8") and np.dtype("f8").byteorder == before
    # A structured spec is refused, naming the unaligned dtype numpy builds from it.
    for args in (("i4,f8",), ("i4,f8", False, True)):
        for allow in (False, True):
            with _refused(f"refused to build an array: pickle: holds dtype '|V12'; {NUMERIC_REFUSAL}"):
                safe_load_pickle(pickle.dumps(_Reduce(np.dtype, args), protocol=2), allow_object_arrays=allow)
    with _refused("refused numpy.dtype(5, ...): only a type code string is allowed"):
        safe_load_pickle(pickle.dumps(_Reduce(np.dtype, (5, False, True)), protocol=2))
    with _refused("refused numpy.dtype('f8', ...): only a type code string is allowed"):
        safe_load_pickle(pickle.dumps(_Reduce(np.dtype, ("f8", "no", True)), protocol=2))
    with _refused("refused numpy.dtype('f8', ...): only a type code string is allowed"):
        safe_load_pickle(pickle.dumps(_Reduce(np.dtype, ("f8", False, "no")), protocol=2))
    with _refused("refused numpy.dtype('xyz'): data type 'xyz' not understood"):
        safe_load_pickle(pickle.dumps(_Reduce(np.dtype, (b"xyz", False, True)), protocol=2))
    # An object dtype without any state is refused unless object arrays are asked for.
    blob = pickle.dumps(_Reduce(np.dtype, ("O", False, True)), protocol=2)
    with _refused(f"refused to build an array: pickle: holds dtype '|O'; {NUMERIC_REFUSAL}"):
        safe_load_pickle(blob)
    assert safe_load_pickle(blob, allow_object_arrays=True) == np.dtype(object)


@pytest.mark.parametrize("state", [(4, "<", None, None, None, -1, -1, 0), (3, "=", None, None, None, -1, -1, 0),
                                   (3, "|", None, None, None, -1, -1, 0), (3, ">", None, None, None, -1, -1, 0)])
def test_dtype_states_numpy_accepts(state):
    blob = pickle.dumps(dtype_with_state("f8", state), protocol=2)
    assert safe_load_pickle(blob) == pickle.loads(blob)


@pytest.mark.parametrize("state", [
    (2, "<", None, None, None, -1, -1, 0),   # unknown version
    (3, "x", None, None, None, -1, -1, 0),   # unknown byte order
    [3, "<", None, None, None, -1, -1, 0],   # not a tuple
    (3, "<", None, None, None, -1, -1),      # one field short
    (3,),
    (),
])
def test_dtype_states_that_are_refused(state):
    blob = pickle.dumps(dtype_with_state("f8", state), protocol=2)
    with _refused(f"refused dtype state {state!r}: only plain numeric dtypes (no fields, sizes or flags) are allowed"):
        safe_load_pickle(blob)


# --- array states ---------------------------------------------------------------------------------------

def test_array_states():
    f8 = np.dtype("f8")
    # numpy's 4-item state (no version) is accepted like numpy accepts it.
    blob = pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (0,), b"b"), ((2,), f8, False, b"\x00" * 16)))
    np.testing.assert_array_equal(safe_load_pickle(blob), pickle.loads(blob))
    with _refused("refused array state: expected (version, shape, dtype, is_fortran, data)"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (0,), b"b"),
                                              [1, (2,), f8, False, b"\x00" * 16])))
    with _refused("refused array state: expected (version, shape, dtype, is_fortran, data)"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (0,), b"b"), ((2,), f8, False))))
    with _refused("refused array state: is_fortran is not a bool"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (0,), b"b"),
                                              (1, (2,), f8, "no", b"\x00" * 16))))
    with _refused("refused array state: data is a list, expected raw bytes"):
        safe_load_pickle(pickle.dumps(array_with_state(f8, (2,), [0.0, 1.0])))
    with _refused("refused array state: shape (1000, 72) of <f8 needs 576000 bytes, the pickle holds 8"):
        safe_load_pickle(forged.truncated_array_data())


def test_object_array_states_when_object_arrays_are_allowed():
    obj = np.dtype(object)
    good = pickle.dumps(array_with_state(obj, (2,), [1.5, "x"]), protocol=2)
    assert safe_load_pickle(good, allow_object_arrays=True).tolist() == pickle.loads(good).tolist() == [1.5, "x"]
    for data in ((1.5, "x"), [1.5, "x", 2]):
        with _refused("refused object array state: expected a list of 2 items"):
            safe_load_pickle(pickle.dumps(array_with_state(obj, (2,), data), protocol=2), allow_object_arrays=True)


@pytest.mark.parametrize("shape, message", [
    ([2], "refused array shape [2]: expected a tuple of non-negative ints"),
    ((2.0,), "refused array shape (2.0,): expected a tuple of non-negative ints"),
    ((True,), "refused array shape (True,): expected a tuple of non-negative ints"),
    ((-1,), "refused array shape (-1,): expected a tuple of non-negative ints"),
])
def test_array_shapes_that_are_refused(shape, message):
    with _refused(message):
        safe_load_pickle(pickle.dumps(array_with_state(np.dtype("f8"), shape, b"\x00" * 16), protocol=2))


def test_up_to_32_dimensions():
    value = np.arange(2.0).reshape((1,) * 31 + (2,))
    np.testing.assert_array_equal(safe_load_pickle(pickle.dumps(value, protocol=2)), value)
    with _refused("refused array shape with 33 dimensions"):
        safe_load_pickle(pickle.dumps(value.reshape((1,) * 32 + (2,)), protocol=2))


def test_reconstruct_arguments():
    # A dtype object instead of numpy's b"b" type code, and no state: numpy's own result.
    for typecode in (np.dtype("i2"), b"i"):
        blob = pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (3,), typecode)), protocol=2)
        loaded, expected = safe_load_pickle(blob), pickle.loads(blob)
        assert loaded.shape == expected.shape == (3,) and loaded.dtype == expected.dtype
    # Up to 4096 bytes before the data is known.
    full = np.arange(512.0)
    blob = pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (512,), b"d"),
                                (1, (512,), full.dtype, False, full.tobytes())), protocol=2)
    np.testing.assert_array_equal(safe_load_pickle(blob), full)
    with _refused("refused _reconstruct of a (513,) array before its data is known"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (513,), b"d")), protocol=2))
    with _refused("refused _reconstruct of a (1024,) array before its data is known"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (1024,), b"d")), protocol=2))
    with _refused("refused _reconstruct of <placeholder for chumpy.ch.Ch>: only numpy.ndarray is allowed"):
        safe_load_pickle(b"\x80\x02cnumpy.core.multiarray\n_reconstruct\ncchumpy.ch\nCh\n)R)U\x01b\x87R.")


def test_frombuffer_checks():
    from numpy._core import numeric

    with _refused("refused _frombuffer: the buffer does not hold a (2, 3) array of <f8"):
        safe_load_pickle(pickle.dumps(_Reduce(numeric._frombuffer, (b"\x00" * 40, np.dtype("f8"), (2, 3), "C")),
                                      protocol=3))
    with _refused("refused _frombuffer: the buffer does not hold a (2,) array of <f8"):
        safe_load_pickle(pickle.dumps(_Reduce(numeric._frombuffer, ("x" * 16, np.dtype("f8"), (2,), "C")),
                                      protocol=3))


def test_numpy_scalar_data():
    # Python-2 pickles carry the scalar's bytes as a str (read as latin-1), numpy accepts either.
    data = np.float64(-2.5).tobytes().decode("latin1")
    blob = pickle.dumps(_Reduce(multiarray.scalar, (np.dtype("f8"), data)), protocol=2)
    assert safe_load_pickle(blob) == pickle.loads(blob) == -2.5
    with _refused("refused numpy scalar of <f8 from bytes data"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray.scalar, (np.dtype("f8"), b"\x00" * 4)), protocol=3))
    with _refused("refused numpy scalar of <f8 from int data"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray.scalar, (np.dtype("f8"), 5)), protocol=3))
    with _refused("refused numpy scalar of <f8 from NoneType data"):
        safe_load_pickle(pickle.dumps(_Reduce(multiarray.scalar, (np.dtype("f8"),)), protocol=3))


# --- bytes, bytearray, _codecs.encode ------------------------------------------------------------------

def test_bytes_and_bytearrays_of_every_protocol():
    for value in (b"", b"ab\xe9\x00", bytearray(b""), bytearray(b"ab\xe9\x00")):
        for protocol in range(6):
            blob = pickle.dumps(value, protocol=protocol)
            loaded = safe_load_pickle(blob)
            assert loaded == pickle.loads(blob) == value and type(loaded) is type(value)


@pytest.mark.parametrize("args, expected", [
    ((), bytearray(b"")),
    ((b"ab",), bytearray(b"ab")),
    ((bytearray(b"ab"),), bytearray(b"ab")),
    (("a\xe9", "latin1"), bytearray(b"a\xe9")),
    (("a\xe9", "latin-1"), bytearray(b"a\xe9")),
])
def test_bytearray_calls_that_copy_file_data(args, expected):
    blob = pickle.dumps(_Reduce(bytearray, args), protocol=3)
    assert safe_load_pickle(blob) == pickle.loads(blob) == expected


@pytest.mark.parametrize("args, kind", [
    ((5,), "int"),
    ((b"ab", "latin1"), "bytes"),
    (("ab", "utf-8"), "str"),
    (("ab", "latin1", "latin1"), "str"),
])
def test_bytearray_calls_that_are_refused(args, kind):
    with _refused(f"refused bytearray({kind}): only bytes from the file are allowed"):
        safe_load_pickle(pickle.dumps(_Reduce(bytearray, args), protocol=3))


@pytest.mark.parametrize("args", [(10,), (b"ab", "latin1"), ("ab",)])
def test_bytes_calls_that_are_refused(args):
    with _refused("refused bytes(...): only bytes from the file are allowed"):
        safe_load_pickle(pickle.dumps(_Reduce(bytes, args), protocol=3))


def test_bytes_of_bytes():
    for arg in (b"ab", bytearray(b"ab")):
        blob = pickle.dumps(_Reduce(bytes, (arg,)), protocol=3)
        assert safe_load_pickle(blob) == pickle.loads(blob) == b"ab"


def test_codecs_encode_is_latin1_and_strict_only():
    for encoding in ("latin1", "latin-1"):
        blob = pickle.dumps(_Reduce(_codecs.encode, ("a\xe9", encoding)), protocol=2)
        assert safe_load_pickle(blob) == pickle.loads(blob) == b"a\xe9"
    with _refused("refused _codecs.encode with encoding 'utf-8'"):
        safe_load_pickle(pickle.dumps(_Reduce(_codecs.encode, ("a",)), protocol=2))
    with _refused("refused _codecs.encode with encoding 'utf-8'"):
        safe_load_pickle(pickle.dumps(_Reduce(_codecs.encode, (b"a", "utf-8")), protocol=2))
    with _refused("refused _codecs.encode with encoding 'latin1'"):
        safe_load_pickle(pickle.dumps(_Reduce(_codecs.encode, (b"a", "latin1")), protocol=3))
    # Whatever error handler the pickle names, a character outside latin-1 is an error.
    for errors in ("strict", "ignore", "replace", "STRICT"):
        with pytest.raises(UnicodeEncodeError):
            safe_load_pickle(pickle.dumps(_Reduce(_codecs.encode, ("\u20ac", "latin1", errors)), protocol=2))


# --- placeholders, BUILD, copyreg._reconstructor --------------------------------------------------------

def test_state_of_other_objects_is_refused():
    blob = pickle.dumps(_Reduce(set, ([1],), {"a": 1}), protocol=2)
    with _refused("refused to restore the state of a set"):
        safe_load_pickle(blob)


@pytest.fixture
def fake_chumpy(monkeypatch):
    """A ``chumpy.ch.Ch`` stand-in; protocols 0 and 1 pickle it through copyreg._reconstructor."""
    module = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, **state):
            self.__dict__.update(state)

    Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
    module.Ch = Ch
    monkeypatch.setitem(sys.modules, "chumpy", types.ModuleType("chumpy"))
    monkeypatch.setitem(sys.modules, "chumpy.ch", module)
    return Ch


def test_protocol_0_and_1_chumpy_objects(fake_chumpy):
    values = np.arange(6.0).reshape(2, 3)
    for protocol in (0, 1):
        blob = pickle.dumps(fake_chumpy(x=values), protocol=protocol)
        assert b"copy_reg\n_reconstructor" in blob
        loaded = safe_load_pickle(blob)
        assert repr(loaded) == "<placeholder for chumpy.ch.Ch>" and sorted(loaded.state) == ["x"]
        np.testing.assert_array_equal(to_array(loaded), values)
    # The third argument (what the base class would be built from) is kept as the placeholder's state.
    blob = pickle.dumps(_Reduce(copyreg._reconstructor, (fake_chumpy, object, {"x": values})), protocol=2)
    np.testing.assert_array_equal(to_array(safe_load_pickle(blob)), values)
    with _refused("refused copyreg._reconstructor for <class 'object'>"):
        safe_load_pickle(pickle.dumps(_Reduce(copyreg._reconstructor, (object, object, None)), protocol=2))


# --- sizes and sources -------------------------------------------------------------------------------------

class _EndlessStream:
    """Like /dev/zero behind a file object: any size asked for, never an end."""

    def read(self, size=-1):
        if size is None or size < 0:
            raise OSError("read to the end of an endless stream")
        return b"\x00" * size


def test_size_limit_of_bytes_and_file_objects():
    blob = pickle.dumps(np.zeros(10), protocol=2)
    np.testing.assert_array_equal(safe_load_pickle(blob, max_bytes=len(blob)), np.zeros(10))
    np.testing.assert_array_equal(safe_load_pickle(io.BytesIO(blob), max_bytes=len(blob)), np.zeros(10))
    message = f"pickle of more than the {len(blob) - 1}-byte limit (raise it with MOTIONKIT_MAX_INPUT_BYTES)"
    for source in (blob, io.BytesIO(blob)):
        with pytest.raises(InputFileError, match="^" + re.escape(message) + "$"):
            safe_load_pickle(source, max_bytes=len(blob) - 1)
    with pytest.raises(InputFileError, match=r"^pickle of more than the 100-byte limit"):
        safe_load_pickle(_EndlessStream(), max_bytes=100)


# --- sparse placeholders ---------------------------------------------------------------------------------

@pytest.fixture
def fake_old_sparse(monkeypatch):
    module = types.ModuleType("scipy.sparse.old_layout")

    def make(name):
        cls = type(name, (), {"__init__": lambda self, state: setattr(self, "_state", state),
                              "__getstate__": lambda self: self._state,
                              "__setstate__": lambda self, state: setattr(self, "_state", state)})
        cls.__module__, cls.__qualname__ = module.__name__, name
        setattr(module, name, cls)
        return cls

    classes = {name: make(name) for name in ("csr_matrix", "csc_matrix", "coo_matrix", "lil_matrix")}
    monkeypatch.setitem(sys.modules, module.__name__, module)
    return classes


def test_empty_sparse_matrices_stored_as_lists(fake_old_sparse):
    import scipy.sparse

    states = {
        "csr_matrix": {"shape": (2, 3), "data": [], "indices": [], "indptr": [0, 0, 0]},
        "csc_matrix": {"shape": (2, 3), "data": [], "indices": [], "indptr": [0, 0, 0, 0]},
        "coo_matrix": {"shape": (2, 3), "data": [], "row": [], "col": []},
    }
    for name, state in states.items():
        dense = to_array(safe_load_pickle(pickle.dumps(fake_old_sparse[name](state), protocol=2)))
        np.testing.assert_array_equal(dense, scipy.sparse.csr_matrix((2, 3)).toarray())
        assert dense.dtype == np.float64
    # No row / col at all: an empty coordinate list.
    state = {"shape": (2, 3), "data": []}
    np.testing.assert_array_equal(to_array(safe_load_pickle(pickle.dumps(fake_old_sparse["coo_matrix"](state)))),
                                  np.zeros((2, 3)))
    with pytest.raises(TypeError, match=r"^unsupported sparse format 'lil'$"):
        to_array(safe_load_pickle(pickle.dumps(fake_old_sparse["lil_matrix"]({"shape": (2, 3)}))))


def test_sparse_layout_comes_from_the_class(fake_old_sparse):
    # A contradicting 'format' key does not change how the arrays are read (scipy goes by the class too).
    state = {"shape": (2, 3), "format": "coo", "data": [2.0, 5.0, 1.0], "indices": [1, 0, 2], "indptr": [0, 1, 3]}
    np.testing.assert_array_equal(to_array(safe_load_pickle(pickle.dumps(fake_old_sparse["csr_matrix"](state)))),
                                  [[0.0, 2.0, 0.0], [5.0, 0.0, 1.0]])
