"""A restricted unpickler for data pickles (AIST++ motions, SMPL model files).

Plain :func:`pickle.load` runs whatever callable a file names, so a malicious
``.pkl`` can execute code.  :func:`safe_load_pickle` resolves only an explicit
allow-list of globals -- numpy array / dtype / scalar reconstruction and a few
inert builtins -- and replaces the classes found in official SMPL files
(``chumpy`` objects, ``scipy.sparse`` matrices) by inert placeholders that only
record their pickled state.  Anything else (``os.system``, ``builtins.eval``,
``subprocess.Popen``, ...) raises :class:`UnsafePickleError` before it is
called.  chumpy itself is never needed (it does not install on numpy >= 1.24).
"""

from __future__ import annotations

import _compat_pickle
import io
import math
import pickle

import numpy as np

from ..exceptions import MotionkitError

__all__ = ["UnsafePickleError", "Placeholder", "safe_load_pickle", "to_array"]


class UnsafePickleError(MotionkitError, pickle.UnpicklingError):
    """The pickle names a global that is not on the allow-list (it was not called)."""


class Placeholder:
    """Inert stand-in for an object of a class we refuse to import.

    ``module`` and ``name`` say what the pickle asked for; ``args`` and
    ``state`` are what it would have been constructed and restored with.
    """

    module = ""
    name = ""

    def __new__(cls, *args, **kwargs):
        obj = object.__new__(cls)
        obj.args = args
        obj.state = None
        return obj

    def __init__(self, *args, **kwargs):  # placeholders ignore construction
        pass

    def __setstate__(self, state):
        self.state = state

    def __repr__(self) -> str:
        return f"<placeholder for {self.module}.{self.name}>"


def _placeholder_class(module: str, name: str):
    return type(f"Placeholder_{name}", (Placeholder,), {"module": module, "name": name})


def _safe_reconstructor(cls, base, state):
    # copyreg._reconstructor(cls, base, state) from protocol-0/1 pickles: only
    # ever allowed to create our own inert placeholders.
    if isinstance(cls, type) and issubclass(cls, Placeholder):
        obj = cls.__new__(cls)
        obj.state = state
        return obj
    raise UnsafePickleError(f"refused copyreg._reconstructor for {cls!r}")


#: Largest array ``_reconstruct`` may create before its state is restored
#: (numpy itself always pickles arrays with ``_reconstruct(ndarray, (0,), b"b")``).
_MAX_PLACEHOLDER_ARRAY_BYTES = 4096
#: The only dtype state a pickle may restore: a plain dtype, no fields, no
#: sub-array, no size / alignment override, no flags (so no NPY_ITEM_HASOBJECT).
_PLAIN_DTYPE_STATE_TAIL = (None, None, None, -1, -1, 0)


def _checked_dtype(dtype) -> np.dtype:
    """``dtype`` if it is plain bool / int / float / complex, else :class:`UnsafePickleError`."""
    from ..io import InputFileError, check_numeric_dtype

    try:
        return check_numeric_dtype(dtype, "pickle")
    except InputFileError as error:
        raise UnsafePickleError(f"refused to build an array: {error}") from None


class _ArrayClassToken:
    """Stands for ``numpy.ndarray`` in a pickle: it may only be passed to ``_reconstruct``.

    Handing out the real class would let ``NEWOBJ`` / ``REDUCE`` call
    ``ndarray(shape)`` and allocate any size.
    """

    def __new__(cls, *args, **kwargs):
        raise UnsafePickleError("refused to construct numpy.ndarray directly from a pickle")


def _parse_dtype(spec, align, copy, *, allow_object: bool) -> np.dtype:
    # numpy.dtype("f8", False, True) in every array pickle.  Always a fresh
    # copy: BUILD on numpy's shared float64 descriptor would change it for the
    # whole process.  The spec is checked after parsing (parsing allocates nothing).
    if isinstance(spec, bytes):
        spec = spec.decode("latin1")
    if not isinstance(spec, str) or not isinstance(align, (bool, int)) or not isinstance(copy, (bool, int)):
        raise UnsafePickleError(f"refused numpy.dtype({spec!r}, ...): only a type code string is allowed")
    try:
        dtype = np.dtype(spec, False, True)
    except (TypeError, ValueError, SyntaxError) as error:
        raise UnsafePickleError(f"refused numpy.dtype({spec!r}): {error}") from None
    if allow_object and dtype == np.dtype(object):
        return dtype
    return _checked_dtype(dtype)


def _safe_dtype(spec, align=False, copy=True):
    return _parse_dtype(spec, align, copy, allow_object=False)


def _safe_dtype_or_object(spec, align=False, copy=True):
    return _parse_dtype(spec, align, copy, allow_object=True)


def _multiarray():
    try:
        from numpy._core import multiarray
    except ImportError:  # numpy < 2
        from numpy.core import multiarray
    return multiarray


def _safe_reconstruct(cls, shape, typecode):
    if cls is not _ArrayClassToken:
        raise UnsafePickleError(f"refused _reconstruct of {cls!r}: only numpy.ndarray is allowed")
    dtype = typecode if isinstance(typecode, np.dtype) else _safe_dtype(typecode)
    dims = _checked_shape(shape)
    if math.prod(dims) * _checked_dtype(dtype).itemsize > _MAX_PLACEHOLDER_ARRAY_BYTES:
        raise UnsafePickleError(f"refused _reconstruct of a {dims} array before its data is known")
    return _multiarray()._reconstruct(np.ndarray, dims, dtype)


def _safe_scalar(dtype, data=None):
    dtype = _checked_dtype(dtype)
    if isinstance(data, str):
        data = data.encode("latin1")  # Python-2 pickles read with encoding="latin1"
    if not isinstance(data, bytes) or len(data) != dtype.itemsize:
        raise UnsafePickleError(f"refused numpy scalar of {dtype.str} from {type(data).__name__} data")
    return _multiarray().scalar(dtype, data)


def _safe_frombuffer(buffer, dtype, shape, order):
    dtype = _checked_dtype(dtype)
    dims = _checked_shape(shape)
    if not isinstance(buffer, (bytes, bytearray)) or len(buffer) != math.prod(dims) * dtype.itemsize:
        raise UnsafePickleError(f"refused _frombuffer: the buffer does not hold a {dims} array of {dtype.str}")
    return np.frombuffer(buffer, dtype=dtype).reshape(dims, order="F" if order == "F" else "C")


def _checked_shape(shape) -> tuple:
    if not isinstance(shape, tuple) or not all(
        isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape
    ):
        raise UnsafePickleError(f"refused array shape {shape!r}: expected a tuple of non-negative ints")
    if len(shape) > 32:
        raise UnsafePickleError(f"refused array shape with {len(shape)} dimensions")
    return shape


def _checked_dtype_factory(dtype_class):
    # numpy >= 1.25 can name dtype classes (numpy.dtypes.Float64DType); calling
    # one must still give a plain numeric dtype.
    def make(*args):
        try:
            dtype = dtype_class(*args)
        except TypeError as error:
            raise UnsafePickleError(f"refused {dtype_class.__name__}{args!r}: {error}") from None
        return _checked_dtype(dtype)

    return make


def _numpy_globals() -> dict:
    table = {}
    for module in ("numpy.core.multiarray", "numpy._core.multiarray"):
        table[(module, "_reconstruct")] = _safe_reconstruct
        table[(module, "scalar")] = _safe_scalar
    for module in ("numpy", "numpy.core.numeric", "numpy._core.numeric", "numpy.core.multiarray",
                   "numpy._core.multiarray"):
        table[(module, "ndarray")] = _ArrayClassToken
        table[(module, "dtype")] = _safe_dtype
    table[("numpy.core.numeric", "_frombuffer")] = _safe_frombuffer  # protocol-5 pickles of arrays
    table[("numpy._core.numeric", "_frombuffer")] = _safe_frombuffer
    try:
        import numpy.dtypes as dtypes_module
    except ImportError:  # numpy < 1.25
        dtypes_module = None
    for name in dir(dtypes_module) if dtypes_module else ():
        if name.endswith("DType"):
            table[("numpy.dtypes", name)] = _checked_dtype_factory(getattr(dtypes_module, name))
    return table


def _safe_bytearray(data=b"", *encoding):
    # bytearray(3_000_000_000) would allocate 3 GB from a few bytes of pickle:
    # only copies of data present in the file are allowed.
    if isinstance(data, str) and len(encoding) <= 1 and all(e in ("latin1", "latin-1") for e in encoding):
        return bytearray(data, "latin1")
    if isinstance(data, (bytes, bytearray)) and not encoding:
        return bytearray(data)
    raise UnsafePickleError(f"refused bytearray({type(data).__name__}): only bytes from the file are allowed")


def _safe_bytes(*args):
    # Protocol-2 pickles store b"" as bytes(); bytes(10**10) would allocate.
    if not args:
        return b""
    if len(args) == 1 and isinstance(args[0], (bytes, bytearray)):
        return bytes(args[0])
    raise UnsafePickleError("refused bytes(...): only bytes from the file are allowed")


def _safe_encode(text, encoding="utf-8", errors="strict"):
    # How protocol-2 pickles from Python 3 store bytes: _codecs.encode(str, "latin1").
    if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
        raise UnsafePickleError(f"refused _codecs.encode with encoding {encoding!r}")
    return text.encode("latin1")  # ``errors`` is ignored: always strict


_BUILTINS = {
    ("builtins", "set"): set,
    ("builtins", "frozenset"): frozenset,
    ("builtins", "bytearray"): _safe_bytearray,
    ("builtins", "bytes"): _safe_bytes,
    ("builtins", "complex"): complex,
    ("builtins", "slice"): slice,
    ("builtins", "object"): object,
    ("_codecs", "encode"): _safe_encode,
    ("copyreg", "_reconstructor"): _safe_reconstructor,
}

#: Module prefixes whose classes become placeholders (never imported).
_PLACEHOLDER_MODULES = ("chumpy", "scipy.sparse")


def _check_array_state(state, *, allow_object: bool) -> None:
    """Refuse an ``ndarray.__setstate__`` state unless it is a numeric array whose bytes are all there.

    With ``allow_object`` an object array is accepted when its items come as a
    list of (restricted-unpickled) objects -- never as raw bytes.
    """
    if not isinstance(state, tuple) or len(state) not in (4, 5):
        raise UnsafePickleError("refused array state: expected (version, shape, dtype, is_fortran, data)")
    shape, dtype, is_fortran, data = state[-4:]
    dims = _checked_shape(shape)
    if not isinstance(is_fortran, (bool, int)):
        raise UnsafePickleError("refused array state: is_fortran is not a bool")
    if allow_object and isinstance(dtype, np.dtype) and dtype == np.dtype(object):
        _check_dtype_state(dtype.__reduce__()[2], dtype)
        if not isinstance(data, list) or len(data) != math.prod(dims):
            raise UnsafePickleError(f"refused object array state: expected a list of {math.prod(dims)} items")
        return
    dtype = _checked_dtype(dtype)
    if not isinstance(data, (bytes, bytearray, str)):
        raise UnsafePickleError(f"refused array state: data is a {type(data).__name__}, expected raw bytes")
    expected = math.prod(dims) * dtype.itemsize
    if len(data) != expected:
        raise UnsafePickleError(
            f"refused array state: shape {dims} of {dtype.str} needs {expected} bytes, the pickle holds {len(data)}"
        )


def _check_dtype_state(state, dtype: np.dtype) -> None:
    # The flags a plain dtype of this kind has (0 for numbers; object dtypes
    # carry NPY_ITEM_HASOBJECT | NPY_LIST_PICKLE | ..., which must not change).
    plain_flags = np.dtype(object).flags if dtype.kind == "O" else 0
    if (
        not isinstance(state, tuple)
        or len(state) != 8
        or state[0] not in (3, 4)
        or state[1] not in ("<", ">", "|", "=")
        or tuple(state[2:]) != _PLAIN_DTYPE_STATE_TAIL[:-1] + (plain_flags,)
    ):
        raise UnsafePickleError(
            f"refused dtype state {state!r}: only plain numeric dtypes (no fields, sizes or flags) are allowed"
        )


class _RestrictedUnpickler(pickle._Unpickler):
    """Pure-Python unpickler (its opcode table can be guarded) with an allow-list of globals.

    ``BUILD`` (``__setstate__``) is the opcode through which a pickle turns an
    allowed dtype into an object dtype, or 16 bytes into ``PyObject*``
    pointers; it is checked for every object type allowed to receive state.
    """

    dispatch = dict(pickle._Unpickler.dispatch)

    def __init__(self, file, *, allow_object_arrays: bool = False):
        super().__init__(file, encoding="latin1")
        self._allow_object = allow_object_arrays
        # Built per unpickler (~30 us), not cached on the class: a table cached
        # at the first load of a process would hide its construction from the
        # tests (mutmut forks its mutants after that first load).
        self._table = {**_numpy_globals(), **_BUILTINS}

    def find_class(self, module, name):
        # Python-2 names (what fix_imports does in the default find_class;
        # such names never occur in Python-3 pickles, so mapping always is safe).
        if (module, name) in _compat_pickle.NAME_MAPPING:
            module, name = _compat_pickle.NAME_MAPPING[(module, name)]
        elif module in _compat_pickle.IMPORT_MAPPING:
            module = _compat_pickle.IMPORT_MAPPING[module]
        key = (module, name)
        if key in self._table:
            found = self._table[key]
            return _safe_dtype_or_object if (found is _safe_dtype and self._allow_object) else found
        if any(module == prefix or module.startswith(prefix + ".") for prefix in _PLACEHOLDER_MODULES):
            return _placeholder_class(module, name)
        raise UnsafePickleError(
            f"refused to load global {module}.{name}: only numpy arrays and plain containers are allowed"
        )

    def load_build(self):
        state, inst = self.stack[-1], self.stack[-2]
        if type(inst) is np.ndarray:
            _check_array_state(state, allow_object=self._allow_object)
        elif isinstance(inst, np.dtype):
            _check_dtype_state(state, inst)
        elif not isinstance(inst, Placeholder):
            raise UnsafePickleError(f"refused to restore the state of a {type(inst).__name__}")
        pickle._Unpickler.load_build(self)
        if isinstance(inst, np.dtype) and not (self._allow_object and inst == np.dtype(object)):
            _checked_dtype(inst)

    dispatch[pickle.BUILD[0]] = load_build


def safe_load_pickle(source, *, max_bytes=None, allow_object_arrays: bool = False):
    """Unpickle ``source`` (a path, bytes or a binary file) without running code.

    Parameters
    ----------
    source : str, os.PathLike, bytes or binary file
        The pickle.  Python-2 pickles (official SMPL files) are read with
        ``encoding="latin1"``.  A path must name a regular file.
    max_bytes : int, optional
        Largest pickle read (default :data:`motionkit.io.DEFAULT_MAX_INPUT_BYTES`
        or ``$MOTIONKIT_MAX_INPUT_BYTES``).
    allow_object_arrays : bool
        Accept object arrays whose items are pickled as a list of objects
        (each one restricted like the rest; the payload of an object member of
        an ``.npz`` model file).  Raw bytes are never accepted for an object
        dtype.  Default: every non-numeric dtype is refused.

    Returns
    -------
    object
        The unpickled object; numpy arrays are real arrays of plain numeric
        dtypes, chumpy and scipy.sparse objects are :class:`Placeholder`
        instances (use :func:`to_array`).

    Raises
    ------
    UnsafePickleError
        The pickle asks for any other global, a non-numeric dtype (object,
        structured, flagged), an array whose bytes are not in the file, or an
        allocation not backed by the file's bytes (nothing was executed or
        allocated).
    motionkit.io.InputFileError
        ``source`` is not a regular file or is larger than ``max_bytes``.
    pickle.UnpicklingError, EOFError, ...
        The file is not a valid pickle.
    """
    from ..io import InputFileError, max_input_bytes, read_regular_file

    limit = max_input_bytes(max_bytes)
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
    elif hasattr(source, "read"):
        data = source.read(limit + 1)
    else:
        data = read_regular_file(source, limit)
    if len(data) > limit:
        raise InputFileError(f"pickle of more than the {limit}-byte limit (raise it with MOTIONKIT_MAX_INPUT_BYTES)")
    # Always from memory: a file object's read(n) would allocate n bytes for a
    # forged length before noticing that the file is shorter.
    return _RestrictedUnpickler(io.BytesIO(data), allow_object_arrays=allow_object_arrays).load()


def _state_dict(obj: Placeholder) -> dict:
    state = obj.state
    if isinstance(state, tuple) and len(state) == 2 and isinstance(state[1], dict):
        state = {**(state[0] or {}), **state[1]}  # (dict, slotstate) form
    return state if isinstance(state, dict) else {}


def to_array(value) -> np.ndarray:
    """Dense numpy array of an unpickled value (array, chumpy or scipy.sparse placeholder).

    Raises
    ------
    TypeError
        The value holds no array data we can recover.
    """
    if isinstance(value, Placeholder):
        state = _state_dict(value)
        if value.module.startswith("scipy.sparse"):
            return _sparse_to_dense(value.name, state)
        for key in ("x", "a"):  # a terminal chumpy Ch keeps its value in ``x``
            if key in state and not isinstance(state[key], Placeholder):
                return np.asarray(state[key])
        raise TypeError(f"cannot recover an array from {value!r} (state keys {sorted(state)})")
    return np.asarray(value)


def _sparse_to_dense(class_name: str, state: dict) -> np.ndarray:
    shape = tuple(int(n) for n in state.get("_shape", state.get("shape", ())))
    if len(shape) != 2:
        raise TypeError(f"sparse matrix without a 2-d shape (state keys {sorted(state)})")
    # The class decides the layout, as it does for scipy itself (old scipy's
    # ``format`` attribute was always the first three letters of the class name).
    fmt = class_name[:3]
    dense = np.zeros(shape)
    if fmt in ("csc", "csr"):
        data = np.asarray(state["data"], dtype=np.float64)
        indices = np.asarray(state["indices"], dtype=np.int64)
        indptr = np.asarray(state["indptr"], dtype=np.int64)
        outer = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
        if fmt == "csc":
            np.add.at(dense, (indices, outer), data)
        else:
            np.add.at(dense, (outer, indices), data)
        return dense
    if fmt == "coo":
        rows = np.asarray(state.get("row", state.get("coords", [[], []])[0]), dtype=np.int64)
        cols = np.asarray(state.get("col", state.get("coords", [[], []])[1]), dtype=np.int64)
        np.add.at(dense, (rows, cols), np.asarray(state["data"], dtype=np.float64))
        return dense
    raise TypeError(f"unsupported sparse format {fmt!r}")
