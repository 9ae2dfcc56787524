"""Pinned behaviour of motionkit.io and motionkit.data.captions, round 5 (issue 25's surviving mutants).

Expected values come from independent sources: ``numpy.lib.format`` / ``np.save`` write the headers and
say where the data starts, ``zipfile`` builds the archives and reports their CRC errors, the limits are
exact boundaries (N bytes under a limit of N accepted, one more refused), Python's own text-mode
``open()`` says where caption lines end, the kernel says whether a terminal became the controlling one,
and the messages are the ones the module writes, spelled out whole.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from numpy.lib import format as npy_format

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

from motionkit import ParameterError
from motionkit.data.captions import MAX_CAPTION_BYTES, Caption, read_captions
from motionkit.io import (
    InputFileError, NpyHeader, _parse_npy_header, atomic_output, check_numeric_dtype, load_npy, load_npz,
    open_regular_file, read_json_file, read_npy_header, read_text_file,
)

LINUX = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux terminals and file flags")
LIMIT_ENVS = ("MOTIONKIT_MAX_INPUT_BYTES", "MOTIONKIT_MAX_FRAMES", "MOTIONKIT_MAX_TEXT_BYTES")


@pytest.fixture(autouse=True)
def _no_limit_env(monkeypatch):
    for name in LIMIT_ENVS:
        monkeypatch.delenv(name, raising=False)


def _message(error_type, call, *args, **kwargs) -> str:
    with pytest.raises(error_type) as error:
        call(*args, **kwargs)
    return str(error.value)


def _npy(array, **kwargs) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array, **kwargs)
    return buffer.getvalue()


def _header_length(npy: bytes) -> int:
    """Bytes before the data, as numpy's own reader finds them."""
    stream = io.BytesIO(npy)
    version = npy_format.read_magic(stream)
    (npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0)(stream)
    return stream.tell()


def _npz(members: dict) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_STORED) as archive:
        for name, data in members.items():
            archive.writestr(name + ".npy", data)
    return buffer.getvalue()


class _Unseekable(io.BytesIO):
    """A binary stream that says it cannot seek (a pipe-like source; zipfile still finds its members)."""

    def seekable(self) -> bool:
        return False


# -- .npy headers: where the data starts --------------------------------------------------------

def test_header_of_a_stream_not_at_position_zero():
    # _parse_npy_header reads a .npy stream "positioned at its start"; that start need not be byte 0.
    # No public reader hands it such a stream (files and zip members start at 0), hence the private call.
    npy = _npy(np.arange(6.0).reshape(2, 3))
    stream = io.BytesIO(b"prefix!" + npy)
    stream.seek(7)
    header = _parse_npy_header(stream, "s", data_bytes=len(npy))
    assert header == NpyHeader((2, 3), np.dtype("<f8"), False, _header_length(npy), 48)
    assert _header_length(npy) == 128


def test_unseekable_archive_reads_with_unknown_data_offset():
    # A stream that cannot tell its position: the header is still read, the data offset reported as 0
    # (unknown), and the array read in full.
    values = np.arange(3.0)
    objects = np.empty(2, dtype=object)
    objects[:] = ["a", "b"]
    archive = load_npz(_Unseekable(_npz({"x": _npy(values), "o": _npy(objects, allow_pickle=True)})))
    assert archive.header("x") == NpyHeader((3,), np.dtype("<f8"), False, 0, 24)
    assert archive.header("o", allow_object=True) == NpyHeader((2,), np.dtype(object), False, 0, 0)
    np.testing.assert_array_equal(archive["x"], values)


def test_object_member_header_keeps_fortran_order():
    objects = np.asfortranarray(np.array([["a", "b"], ["c", "d"]], dtype=object))
    npy = _npy(objects, allow_pickle=True)
    stream = io.BytesIO(npy)
    npy_format.read_magic(stream)
    shape, fortran_order, dtype = npy_format.read_array_header_1_0(stream)
    assert (shape, fortran_order, dtype) == ((2, 2), True, np.dtype(object))
    with load_npz(_npz({"o": npy})) as archive:
        header = archive.header("o", allow_object=True)
        assert header == NpyHeader((2, 2), np.dtype(object), True, _header_length(npy), 0)
        assert header.fortran_order is True
        assert archive.pickled_payload("o") == npy[_header_length(npy):]


# -- .npz members: text, truncation, budgets ----------------------------------------------------

def test_text_member_at_its_byte_limit():
    gender = _npy(np.array("female"))  # '<U6': 24 bytes
    old_gender = _npy(np.array(b"female"))  # '|S6': 6 bytes
    with load_npz(_npz({"gender": gender, "old": old_gender})) as archive:
        assert archive.text("gender", max_bytes=24) == "female"
        assert archive.text("old", max_bytes=6) == b"female"
        assert _message(InputFileError, archive.text, "gender", max_bytes=23) == (
            "<bytes>[gender]: a text member of 24 bytes, more than the 23 expected")
        assert _message(InputFileError, archive.text, "old", max_bytes=5) == (
            "<bytes>[old]: a text member of 6 bytes, more than the 5 expected")


def test_text_member_must_be_one_string():
    members = {"two": _npy(np.array(["female", "male"])), "number": _npy(np.array(1.5))}
    with load_npz(_npz(members), name="a.npz") as archive:
        assert _message(InputFileError, archive.text, "two") == (
            "a.npz[two]: expected one string, got dtype '<U6' of shape (2,)")
        assert _message(InputFileError, archive.text, "number") == (
            "a.npz[number]: expected one string, got dtype '<f8' of shape ()")


def test_truncated_member_refused_from_its_header():
    values = _npy(np.arange(4.0))  # 128-byte header + 32 bytes
    gender = _npy(np.array("female"))  # 128-byte header + 24 bytes
    assert _header_length(values) == _header_length(gender) == 128
    with load_npz(_npz({"x": values[:-8], "gender": gender[:-8]}), name="a.npz") as archive:
        assert _message(InputFileError, archive.header, "x") == (
            "a.npz[x]: header claims shape (4,) of <f8 (32 bytes) but the file holds 24 bytes of data "
            "(truncated or corrupt)")
        assert _message(InputFileError, archive.text, "gender") == (
            "a.npz[gender]: header claims shape () of <U6 (24 bytes) but the file holds 16 bytes of data "
            "(truncated or corrupt)")


def _corrupt_last_data_byte(data: bytes, payload: bytes) -> bytes:
    at = data.index(payload) + len(payload) - 1
    return data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:]


def _crc_error(data: bytes, member: str) -> str:
    with zipfile.ZipFile(io.BytesIO(data)) as archive, pytest.raises(zipfile.BadZipFile) as error:
        archive.read(member)
    return str(error.value)


def test_member_with_a_bad_crc_named_in_one_line():
    # A large member: its header (first 4 kB read) passes, the CRC fails when the data is read.
    big = _npy(np.arange(1000.0))
    data = _corrupt_last_data_byte(_npz({"x": big}), big)
    crc = _crc_error(data, "x.npy")
    assert crc == "Bad CRC-32 for file 'x.npy'"
    with load_npz(data) as archive:
        assert archive.header("x").shape == (1000,)
        assert _message(InputFileError, archive.__getitem__, "x") == f"<bytes>[x]: unreadable member ({crc})"
    # A small text member is read whole with its header, so the CRC fails there.
    gender = _npy(np.array("female"))
    data = _corrupt_last_data_byte(_npz({"gender": gender}), gender)
    with load_npz(data) as archive:
        assert _message(InputFileError, archive.text, "gender") == (
            f"<bytes>[gender]: unreadable member ({_crc_error(data, 'gender.npy')})")


def test_member_budget_at_equality():
    first, second = _npy(np.arange(4.0)), _npy(np.arange(2.0))  # 160 and 144 bytes; 32 and 16 of data
    members = {"a": first, "b": second}
    assert (len(first), len(second)) == (160, 144)
    with load_npz(_npz(members), max_bytes=160) as archive:  # the member's size is the whole budget
        np.testing.assert_array_equal(archive["a"], np.arange(4.0))
    with load_npz(_npz(members), max_bytes=159) as archive:
        assert _message(InputFileError, archive.__getitem__, "a") == (
            "<bytes>[a]: 160 uncompressed bytes, more than the 159-byte limit "
            "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")
    with load_npz(_npz(members), max_bytes=32 + 144) as archive:  # a's 32 data bytes leave exactly 144
        archive["a"]
        np.testing.assert_array_equal(archive["b"], np.arange(2.0))
    with load_npz(_npz(members), max_bytes=32 + 143) as archive:
        archive["a"]
        assert _message(InputFileError, archive.__getitem__, "b") == (
            "<bytes>[b]: 144 uncompressed bytes, more than the 175-byte limit "
            "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")


# -- limits given as arguments win over the environment ----------------------------------------

def test_argument_limits_win_over_smaller_environment_limits(monkeypatch, tmp_path):
    values = np.arange(10.0).reshape(5, 2)  # 80 bytes of data, 5 frames
    path = tmp_path / "a.npy"
    path.write_bytes(_npy(values))
    monkeypatch.setenv("MOTIONKIT_MAX_INPUT_BYTES", "16")
    monkeypatch.setenv("MOTIONKIT_MAX_FRAMES", "2")
    expected = NpyHeader((5, 2), np.dtype("<f8"), False, 128, 80)
    np.testing.assert_array_equal(load_npy(path, max_bytes=10_000, max_frames=10), values)
    assert read_npy_header(path, max_bytes=10_000, max_frames=10) == expected
    with load_npz(_npz({"x": _npy(values)}), max_bytes=10_000, max_frames=10) as archive:
        assert archive.header("x") == expected
        np.testing.assert_array_equal(archive["x"], values)
    assert _message(InputFileError, load_npy, path) == (
        f"{path}: 208 bytes, more than the limit of 16 (raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")
    assert _message(InputFileError, read_npy_header, path, max_bytes=10_000) == (
        f"{path}: claims 5 frames, more than the limit of 2 (raise it with max_frames= or MOTIONKIT_MAX_FRAMES)")


def test_negative_dimensions_are_refused_from_the_header(tmp_path):
    # Two negative dimensions claim 6 * 8 bytes, which the file holds: numpy's header reader takes
    # them, and only its array reader would refuse.  The header check names the shape instead.
    stream = io.BytesIO()
    npy_format.write_array_header_1_0(stream, {"descr": "<f8", "fortran_order": False, "shape": (-2, -3)})
    stream.write(bytes(48))
    path = tmp_path / "negative.npy"
    path.write_bytes(stream.getvalue())
    stream.seek(0)
    npy_format.read_magic(stream)
    assert npy_format.read_array_header_1_0(stream)[0] == (-2, -3)  # numpy's header reader takes them
    message = f"{path}: not a valid .npy file (header claims shape (-2, -3))"
    assert _message(InputFileError, read_npy_header, path) == message
    assert _message(InputFileError, load_npy, path) == message


def test_union_dtype_with_fields_refused():
    # An int32 viewed through named byte fields: numeric kind, but structured.
    union = np.dtype(("<i4", [("r", "u1"), ("g", "u1"), ("b", "u1"), ("a", "u1")]))
    assert (union.kind, union.hasobject, union.subdtype, union.itemsize) == ("i", False, None, 4)
    assert union.fields is not None
    assert _message(InputFileError, check_numeric_dtype, union, "x") == (
        "x: holds dtype '<i4'; expected a numeric array "
        "(bool, int, float or complex; object and structured arrays are refused)")


# -- text files: which limit, which name ---------------------------------------------------------

def test_text_limit_argument_named_in_its_error(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("abc")
    assert _message(ParameterError, read_text_file, path, max_bytes=0) == (
        "max_bytes must be a positive integer, got 0")


def test_text_and_input_limits_are_separate(monkeypatch, tmp_path):
    path = tmp_path / "a.txt"
    path.write_bytes(b"0123456789")  # 10 bytes: above one limit, below the other
    monkeypatch.setenv("MOTIONKIT_MAX_TEXT_BYTES", "5")
    with open_regular_file(path) as handle:  # a binary read: the 1-GiB input limit
        assert handle.read() == b"0123456789"
    assert _message(InputFileError, read_text_file, path) == (
        f"{path}: 10 bytes, more than the limit of 5 (raise it with max_bytes= or MOTIONKIT_MAX_TEXT_BYTES)")
    # The text limit of open_regular_file's private _env switch (what read_text_file uses) reads the
    # text variable itself when no limit is given.
    assert _message(InputFileError, open_regular_file, path, _env="MOTIONKIT_MAX_TEXT_BYTES") == (
        f"{path}: 10 bytes, more than the limit of 5 (raise it with max_bytes= or MOTIONKIT_MAX_TEXT_BYTES)")
    monkeypatch.delenv("MOTIONKIT_MAX_TEXT_BYTES")
    monkeypatch.setenv("MOTIONKIT_MAX_INPUT_BYTES", "5")
    assert read_text_file(path) == "0123456789"
    assert _message(InputFileError, open_regular_file, path) == (
        f"{path}: 10 bytes, more than the limit of 5 (raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")


def test_json_limit_at_equality(tmp_path):
    path = tmp_path / "a.json"
    path.write_bytes(b'{"a": [1, 2]}')  # 13 bytes
    assert read_json_file(path, max_bytes=13) == {"a": [1, 2]}
    assert _message(InputFileError, read_json_file, path, max_bytes=12) == (
        f"{path}: 13 bytes, more than the limit of 12 (raise it with max_bytes= or MOTIONKIT_MAX_TEXT_BYTES)")


# -- captions ------------------------------------------------------------------------------------

def test_caption_file_limit_is_one_mebibyte(monkeypatch, tmp_path):
    assert MAX_CAPTION_BYTES == 1 << 20
    line = b"a person walks.#a/DET person/NOUN walk/VERB#0.0#0.0\n"
    exact = tmp_path / "exact.txt"
    exact.write_bytes(line + b" " * ((1 << 20) - len(line)))
    assert os.path.getsize(exact) == 1 << 20
    assert [caption.text for caption in read_captions(exact)] == ["a person walks."]
    over = tmp_path / "over.txt"
    over.write_bytes(exact.read_bytes() + b" ")
    assert _message(ParameterError, read_captions, over) == (
        f"{over}: 1048577 bytes, more than the limit of 1048576 (raise it with max_bytes= or MOTIONKIT_MAX_TEXT_BYTES)")
    # The caption limit is its own: a smaller text limit in the environment does not apply.
    monkeypatch.setenv("MOTIONKIT_MAX_TEXT_BYTES", "10")
    assert read_captions(exact)[0].tokens == ("a/DET", "person/NOUN", "walk/VERB")


def test_caption_line_endings_as_text_mode_open_splits_them(tmp_path):
    path = tmp_path / "mixed.txt"
    path.write_bytes(b"one#one/NUM#0.0#1.0\r\ntwo#two/NUM#1.0#2.0\rthree\nfour#four/NUM#2.0#3.0\r\n")
    with open(path, encoding="utf-8") as handle:  # universal newlines
        assert handle.read().split("\n") == ["one#one/NUM#0.0#1.0", "two#two/NUM#1.0#2.0", "three",
                                             "four#four/NUM#2.0#3.0", ""]
    assert read_captions(path) == [
        Caption("one", ("one/NUM",), 0.0, 1.0), Caption("two", ("two/NUM",), 1.0, 2.0), Caption("three"),
        Caption("four", ("four/NUM",), 2.0, 3.0)]


def test_caption_error_names_the_line_text_mode_open_counts(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_bytes(b"one\r\ntwo\r\rbad#x#y\r\nfive\n")
    with open(path, encoding="utf-8") as handle:
        number = next(number for number, line in enumerate(handle, start=1) if line.startswith("bad"))
    assert number == 4
    assert _message(ParameterError, read_captions, path) == (
        f"{path}:4: expected 'caption#tok/POS ...#start#end' (4 '#'-separated fields), got 3 fields in 'bad#x#y'")


# -- the open flags and the umask ----------------------------------------------------------------

@LINUX
def test_opened_file_is_non_blocking(tmp_path):
    path = tmp_path / "a.bin"
    path.write_bytes(b"x")
    with open_regular_file(path) as handle:
        assert fcntl.fcntl(handle.fileno(), fcntl.F_GETFL) & os.O_NONBLOCK == os.O_NONBLOCK


@LINUX
def test_opening_a_terminal_never_makes_it_the_controlling_one():
    # O_NOCTTY is not kept in the file's status flags (F_GETFL cannot show it); what it prevents can be
    # seen: a session leader without a terminal that opens one without O_NOCTTY acquires it, and then
    # /dev/tty opens.  The child is such a leader (start_new_session); openpty's own open uses O_NOCTTY.
    script = textwrap.dedent("""
        import os
        from motionkit.io import InputFileError, open_regular_file
        master, slave = os.openpty()
        name = os.ttyname(slave)
        os.close(slave)
        def controlling():
            try:
                os.close(os.open("/dev/tty", os.O_RDWR))
                return "controlling terminal"
            except OSError:
                return "none"
        before = controlling()
        try:
            open_regular_file(name)
        except InputFileError as error:
            print(before, controlling(), str(error) == name + ": not a regular file (a character device); refused")
    """)
    try:
        os.close(os.open("/dev/ptmx", os.O_RDWR | os.O_NOCTTY))
    except OSError:
        pytest.skip("no pseudo-terminals here")
    result = subprocess.run([sys.executable, "-c", script], start_new_session=True, capture_output=True,
                            text=True, timeout=60)
    assert result.stdout.split() == ["none", "none", "True"], result.stderr


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX modes")
def test_atomic_output_mode_follows_the_umask_and_leaves_it_unchanged(tmp_path):
    previous = os.umask(0o027)
    try:
        with atomic_output(tmp_path / "report.txt") as temporary:
            temporary.write_text("r")
        assert os.umask(0o027) == 0o027  # still what it was before the write
        assert os.stat(tmp_path / "report.txt").st_mode & 0o777 == 0o640
    finally:
        os.umask(previous)
