"""Issue 10 #2 / #3: the restricted unpickler refuses non-numeric dtypes and allocations not backed by the file."""

import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import hostile_pickles as forged
from motionkit.body import UnsafePickleError, safe_load_pickle
from motionkit.io import InputFileError

HERE = Path(__file__).parent


def test_forged_object_array_is_refused_in_a_subprocess_without_crashing():
    # Before the fix this process died with SIGSEGV (exit -11 / 139).
    script = textwrap.dedent(
        """
        import sys
        sys.path.insert(0, sys.argv[1])
        import hostile_pickles
        from motionkit.body import UnsafePickleError, safe_load_pickle
        try:
            safe_load_pickle(hostile_pickles.object_array_from_raw_bytes())
        except UnsafePickleError as error:
            print("refused:", error)
        """
    )
    result = subprocess.run(
        [sys.executable, "-c", script, str(HERE)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert "refused:" in result.stdout and "dtype" in result.stdout


@pytest.mark.parametrize(
    "payload, match",
    [
        (forged.object_array_from_raw_bytes, "dtype"),
        (forged.object_dtype_array, "dtype"),
        (forged.zero_itemsize_bomb, "dtype"),
        (forged.itemsize_override, "dtype state"),
        (forged.huge_bytearray, "bytearray"),
        (forged.huge_ndarray_newobj, "numpy.ndarray"),
        (forged.huge_reconstruct, "_reconstruct"),
        (forged.truncated_array_data, "needs 576000 bytes"),
    ],
)
def test_forged_pickles_are_refused_before_anything_is_allocated(payload, match):
    with pytest.raises(UnsafePickleError, match=match):
        safe_load_pickle(payload())


def test_a_pickle_cannot_change_numpys_own_float64_descriptor():
    before = np.dtype("f8").byteorder
    value = safe_load_pickle(forged.shared_descriptor_mutation())
    assert value.byteorder == ">" and value == np.dtype(">f8")
    assert np.dtype("f8").byteorder == before
    assert np.arange(3.0).dtype.byteorder == before


def test_legitimate_arrays_of_every_numeric_dtype_and_byte_order_still_load():
    rng = np.random.default_rng(0)
    arrays = {
        spec: (rng.normal(size=(5, 3)) * 10).astype(spec)
        for spec in ("<f8", ">f8", "<f4", "f2", "<i8", ">i4", "u1", "?", "<c16", ">u2")
    }
    arrays["fortran"] = np.asfortranarray(rng.normal(size=(4, 6)))
    arrays["empty"] = np.zeros((0, 72))
    arrays["scalar"] = np.float32(2.5)
    for protocol in (2, 3, 4, 5):
        payload = pickle.dumps(arrays, protocol=protocol)
        loaded, expected = safe_load_pickle(payload), pickle.loads(payload)  # the plain unpickler as reference
        for key, value in arrays.items():
            np.testing.assert_array_equal(loaded[key], value)
            assert np.asarray(loaded[key]).dtype == np.asarray(expected[key]).dtype
    assert safe_load_pickle(pickle.dumps(bytearray(b"abc"), protocol=2)) == bytearray(b"abc")
    assert safe_load_pickle(pickle.dumps(bytearray(b"abc"), protocol=3)) == bytearray(b"abc")


def test_object_arrays_of_model_npz_members_are_only_read_when_asked():
    payload = pickle.dumps(np.array([1.5, "x"], dtype=object), protocol=2)
    with pytest.raises(UnsafePickleError, match="dtype"):
        safe_load_pickle(payload)
    loaded = safe_load_pickle(payload, allow_object_arrays=True)
    assert loaded.dtype == object and loaded.tolist() == [1.5, "x"]
    # Even when object arrays are allowed, raw bytes never become pointers.
    with pytest.raises(UnsafePickleError):
        safe_load_pickle(forged.object_array_from_raw_bytes(), allow_object_arrays=True)


def test_special_files_and_oversized_pickles_are_refused(tmp_path):
    device = tmp_path / "zero.pkl"
    device.symlink_to("/dev/zero")
    with pytest.raises(InputFileError, match=r"zero\.pkl: not a regular file \(a character device\)"):
        safe_load_pickle(device)
    fifo = tmp_path / "fifo.pkl"
    os.mkfifo(fifo)
    with pytest.raises(InputFileError, match=r"fifo\.pkl: not a regular file \(a FIFO\)"):
        safe_load_pickle(fifo)  # would block forever in a plain open()
    big = tmp_path / "big.pkl"
    big.write_bytes(pickle.dumps(np.zeros(1000), protocol=2))
    with pytest.raises(InputFileError, match="more than the limit of 1000"):
        safe_load_pickle(big, max_bytes=1000)
    assert safe_load_pickle(big, max_bytes=10_000).shape == (1000,)
