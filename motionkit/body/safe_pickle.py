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
import codecs
import io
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
        if state is not None:
            obj.state = state
        return obj
    raise UnsafePickleError(f"refused copyreg._reconstructor for {cls!r}")


def _numpy_globals() -> dict:
    try:
        from numpy._core import multiarray
    except ImportError:  # numpy < 2
        from numpy.core import multiarray

    allowed = {
        "_reconstruct": multiarray._reconstruct,
        "scalar": multiarray.scalar,
    }
    table = {}
    for module in ("numpy.core.multiarray", "numpy._core.multiarray"):
        for name, obj in allowed.items():
            table[(module, name)] = obj
    try:
        from numpy._core import numeric
    except ImportError:  # numpy < 2
        from numpy.core import numeric
    for module in ("numpy", "numpy.core.numeric", "numpy._core.numeric"):
        table[(module, "ndarray")] = np.ndarray
        table[(module, "dtype")] = np.dtype
    if hasattr(numeric, "_frombuffer"):  # protocol-5 pickles of arrays
        table[("numpy.core.numeric", "_frombuffer")] = numeric._frombuffer
        table[("numpy._core.numeric", "_frombuffer")] = numeric._frombuffer
    table[("numpy", "ndarray")] = np.ndarray
    table[("numpy", "dtype")] = np.dtype
    # numpy >= 1.25 pickles dtypes as numpy.dtypes.Float64DType etc.
    try:
        import numpy.dtypes as dtypes_module
    except ImportError:  # numpy < 1.25
        dtypes_module = None
    for name in dir(dtypes_module) if dtypes_module else ():
        if name.endswith("DType"):
            table[("numpy.dtypes", name)] = getattr(dtypes_module, name)
    return table


_BUILTINS = {
    ("builtins", "set"): set,
    ("builtins", "frozenset"): frozenset,
    ("builtins", "bytearray"): bytearray,
    ("builtins", "complex"): complex,
    ("builtins", "slice"): slice,
    ("builtins", "object"): object,
    ("_codecs", "encode"): codecs.encode,  # how protocol-2 pickles from Python 3 store bytes
    ("copyreg", "_reconstructor"): _safe_reconstructor,
}

#: Module prefixes whose classes become placeholders (never imported).
_PLACEHOLDER_MODULES = ("chumpy", "scipy.sparse")


class _RestrictedUnpickler(pickle.Unpickler):
    _table = None

    def find_class(self, module, name):
        if _RestrictedUnpickler._table is None:
            _RestrictedUnpickler._table = {**_numpy_globals(), **_BUILTINS}
        # Python-2 names (what fix_imports does in the default find_class;
        # such names never occur in Python-3 pickles, so mapping always is safe).
        if (module, name) in _compat_pickle.NAME_MAPPING:
            module, name = _compat_pickle.NAME_MAPPING[(module, name)]
        elif module in _compat_pickle.IMPORT_MAPPING:
            module = _compat_pickle.IMPORT_MAPPING[module]
        key = (module, name)
        if key in self._table:
            return self._table[key]
        if any(module == prefix or module.startswith(prefix + ".") for prefix in _PLACEHOLDER_MODULES):
            return _placeholder_class(module, name)
        raise UnsafePickleError(
            f"refused to load global {module}.{name}: only numpy arrays and plain containers are allowed"
        )


def safe_load_pickle(source):
    """Unpickle ``source`` (a path, bytes or a binary file) without running code.

    Parameters
    ----------
    source : str, os.PathLike, bytes or binary file
        The pickle.  Python-2 pickles (official SMPL files) are read with
        ``encoding="latin1"``.

    Returns
    -------
    object
        The unpickled object; numpy arrays are real arrays, chumpy and
        scipy.sparse objects are :class:`Placeholder` instances (use
        :func:`to_array`).

    Raises
    ------
    UnsafePickleError
        The pickle asks for any other global (nothing was executed).
    pickle.UnpicklingError, EOFError, ...
        The file is not a valid pickle.
    """
    if isinstance(source, (bytes, bytearray, memoryview)):
        handle = io.BytesIO(source)
        return _RestrictedUnpickler(handle, encoding="latin1").load()
    if hasattr(source, "read"):
        return _RestrictedUnpickler(source, encoding="latin1").load()
    with open(source, "rb") as handle:
        return _RestrictedUnpickler(handle, encoding="latin1").load()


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
    fmt = state.get("format") or class_name[:3]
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
