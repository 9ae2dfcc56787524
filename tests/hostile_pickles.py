"""Forged pickles that use allow-listed names only (each one reproduces a defect of issue 10 #2/#3).

Built with ``__reduce__`` stand-ins so that the pickler writes exactly the
opcodes an attacker would (GLOBAL numpy.dtype, REDUCE, BUILD, ...).
"""

import pickle

import numpy as np

try:
    from numpy._core import multiarray
except ImportError:  # numpy < 2
    from numpy.core import multiarray


class _Reduce:
    def __init__(self, *reduce_value):
        self.reduce_value = reduce_value

    def __reduce__(self):
        return self.reduce_value


def dtype_with_state(spec, state, copy=True):
    return _Reduce(np.dtype, (spec, False, copy), state)


def array_with_state(dtype, shape, data, reconstruct_shape=(0,)):
    return _Reduce(multiarray._reconstruct, (np.ndarray, reconstruct_shape, b"b"), (1, shape, dtype, False, data))


def object_array_from_raw_bytes() -> bytes:
    """``dtype('O8')`` with its flags cleared by BUILD, then 16 raw bytes as its data: segfault before the fix."""
    forged_dtype = dtype_with_state("O8", (3, "|", None, None, None, -1, -1, 0))
    return pickle.dumps({"smpl_poses": array_with_state(forged_dtype, (2,), b"\x41" * 16)}, protocol=2)


def object_dtype_array() -> bytes:
    """A plain object array (its items pickled as a list): refused by default."""
    return pickle.dumps({"smpl_poses": np.array([1, "x"], dtype=object)}, protocol=2)


def zero_itemsize_bomb() -> bytes:
    """A 10^12-element array of a zero-size dtype: no bytes in the file, terabytes once cast to float."""
    empty_dtype = dtype_with_state("S0", (3, "|", None, None, None, 0, 1, 0))
    return pickle.dumps({"smpl_poses": array_with_state(empty_dtype, (10**6, 10**6), b"")}, protocol=3)


def itemsize_override() -> bytes:
    """float64 whose BUILD state claims 4096-byte items: reads beyond the data."""
    bad = dtype_with_state("f8", (3, "<", None, None, None, 4096, 8, 0))
    return pickle.dumps(array_with_state(bad, (1,), b"\x00" * 8), protocol=2)


def huge_bytearray() -> bytes:
    """``bytearray(3_000_000_000)``: 3 GB from a 40-byte pickle."""
    return pickle.dumps({"smpl_poses": _Reduce(bytearray, (3_000_000_000,))}, protocol=2)


def huge_ndarray_newobj() -> bytes:
    """``ndarray.__new__(ndarray, (10**12,))`` through NEWOBJ: 8 TB of address space."""
    args = pickle.dumps(((10**12,),), protocol=2)[2:-1]  # the args tuple, without PROTO and STOP
    return b"\x80\x02cnumpy\nndarray\n" + args + pickle.NEWOBJ + pickle.STOP


def huge_reconstruct() -> bytes:
    """``_reconstruct(ndarray, (10**11,), b'b')``: 100 GB before any state is set."""
    return pickle.dumps(_Reduce(multiarray._reconstruct, (np.ndarray, (10**11,), b"b")), protocol=2)


def truncated_array_data() -> bytes:
    """A (1000, 72) float64 array whose state carries 8 bytes."""
    plain = dtype_with_state("f8", (3, "<", None, None, None, -1, -1, 0))
    return pickle.dumps(array_with_state(plain, (1000, 72), b"\x00" * 8), protocol=2)


def shared_descriptor_mutation() -> bytes:
    """``numpy.dtype('f8')`` without copy, BUILD to big-endian: would flip numpy's own float64."""
    return pickle.dumps(dtype_with_state("f8", (3, ">", None, None, None, -1, -1, 0), copy=False), protocol=2)
