"""Pinned behaviour of motionkit.io (issue 25): limits, file kinds, .npy / .npz headers, atomic writes.

Expected values come from the file formats themselves (``numpy.lib.format`` writes the headers,
``zipfile`` the archives, ``pickle`` the object payloads), from the operating system (a real FIFO,
socket, character device, a /proc file that grows past its size), and from the messages and
limits the module documents, written out.
"""

from __future__ import annotations

import io
import json
import os
import pickle
import socket
import stat
import sys
import zipfile

import numpy as np
import pytest
from numpy.lib import format as npy_format

from motionkit import MotionkitError, ParameterError
from motionkit.io import (
    DEFAULT_MAX_FRAMES, DEFAULT_MAX_INPUT_BYTES, InputFileError, NpyHeader, OutputFileError, atomic_output,
    atomic_write, check_frames, check_numeric_dtype, load_npy, load_npz, max_input_bytes, max_input_frames,
    open_regular_file, read_npy_header, read_regular_file, save_json, save_npy, save_text,
)

POSIX = pytest.mark.skipif(sys.platform == "win32", reason="POSIX file kinds")


def _message(error_type, call, *args, **kwargs) -> str:
    with pytest.raises(error_type) as error:
        call(*args, **kwargs)
    return str(error.value)


def _open_fds() -> int:
    return len(os.listdir("/proc/self/fd")) if os.path.isdir("/proc/self/fd") else 0


# -- limits ------------------------------------------------------------------------------------

@pytest.mark.parametrize(("function", "env", "default", "what"), [
    (max_input_bytes, "MOTIONKIT_MAX_INPUT_BYTES", 1 << 30, "max_bytes"),
    (max_input_frames, "MOTIONKIT_MAX_FRAMES", 360_000, "max_frames"),
])
def test_limits_from_argument_environment_and_default(monkeypatch, function, env, default, what):
    assert (DEFAULT_MAX_INPUT_BYTES, DEFAULT_MAX_FRAMES) == (1 << 30, 360_000)
    monkeypatch.delenv(env, raising=False)
    assert function() == default and function(None) == default
    monkeypatch.setenv(env, "")
    assert function() == default
    monkeypatch.setenv(env, "1")
    assert function() == 1 and function(7) == 7 and function("12") == 12  # the argument wins
    for bad in ("0", "-3", "abc", "1.5", "XXXX"):
        monkeypatch.setenv(env, bad)
        assert _message(ParameterError, function) == f"environment variable {env} must be a positive integer, got {bad!r}"
    monkeypatch.delenv(env)
    for bad in (0, -1, True, False, "x", 2.5j, [1]):
        assert _message(ParameterError, function, bad) == f"{what} must be a positive integer, got {bad!r}"
    assert function(1) == 1 and function(2.9) == 2


def test_check_frames(monkeypatch):
    monkeypatch.delenv("MOTIONKIT_MAX_FRAMES", raising=False)
    assert check_frames(360_000, "a.npy") is None and check_frames(5, "a.npy", max_frames=5) is None
    assert _message(InputFileError, check_frames, 6, "a.npy", max_frames=5) == (
        "a.npy: claims 6 frames, more than the limit of 5 (raise it with max_frames= or MOTIONKIT_MAX_FRAMES)")
    monkeypatch.setenv("MOTIONKIT_MAX_FRAMES", "3")
    assert "more than the limit of 3 " in _message(InputFileError, check_frames, 4, "b")


@pytest.mark.parametrize("dtype", ["?", "i1", "<i8", ">u2", "<f2", "<f4", ">f8", "<c16"])
def test_plain_numeric_dtypes_pass(dtype):
    assert check_numeric_dtype(np.dtype(dtype), "x") == np.dtype(dtype)


@pytest.mark.parametrize("dtype", ["|O", "<U3", "|S2", "<M8[D]", "<m8[s]", "|V8", [("a", "<f4")],
                                   [("a", "<f4"), ("b", "|O")], ("<f4", (2,)), "|S0"])
def test_other_dtypes_are_refused_by_name(dtype):
    dtype = np.dtype(dtype)
    assert _message(InputFileError, check_numeric_dtype, dtype, "f.npy") == (
        f"f.npy: holds dtype {dtype.str!r}; expected a numeric array "
        "(bool, int, float or complex; object and structured arrays are refused)")


def test_check_numeric_dtype_needs_a_dtype():
    assert _message(InputFileError, check_numeric_dtype, "<f4", "f.npy") == "f.npy: expected a numeric array, got str"
    assert _message(InputFileError, check_numeric_dtype, np.float32, "f") == "f: expected a numeric array, got type"


# -- regular files -----------------------------------------------------------------------------

def test_open_regular_file_reads_files_and_symlinks_to_them(tmp_path):
    (tmp_path / "a.bin").write_bytes(b"12345")
    (tmp_path / "link").symlink_to(tmp_path / "a.bin")
    for path in (tmp_path / "a.bin", str(tmp_path / "link")):
        with open_regular_file(path, 5) as handle:
            assert handle.read() == b"12345" and handle.mode == "rb"
    assert read_regular_file(tmp_path / "a.bin", max_bytes=5) == b"12345"
    before = _open_fds()
    assert _message(InputFileError, open_regular_file, tmp_path / "a.bin", 4) == (
        f"{tmp_path / 'a.bin'}: 5 bytes, more than the limit of 4 (raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")
    assert _open_fds() == before  # the refused file is closed
    with pytest.raises(FileNotFoundError):
        open_regular_file(tmp_path / "missing")


@POSIX
def test_other_file_kinds_are_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "fifo")  # no writer: a blocking open would hang
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(tmp_path / "sock"))
    (tmp_path / "dirlink").symlink_to(tmp_path)
    try:
        before = _open_fds()
        for name, kind in (("fifo", "a FIFO"), (".", "a folder"), ("dirlink", "a folder")):
            path = tmp_path / name
            assert _message(InputFileError, open_regular_file, path) == f"{path}: not a regular file ({kind}); refused"
        assert _open_fds() == before
        with pytest.raises(OSError):  # a socket cannot be opened as a file at all
            open_regular_file(tmp_path / "sock")
        assert _message(InputFileError, read_regular_file, "/dev/null") == (
            "/dev/null: not a regular file (a character device); refused")
    finally:
        server.close()


def test_file_kind_names():
    from motionkit.io import _file_kind

    assert _file_kind(stat.S_IFSOCK) == "a socket" and _file_kind(stat.S_IFBLK) == "a block device"
    assert _file_kind(stat.S_IFCHR) == "a character device" and _file_kind(stat.S_IFIFO) == "a FIFO"
    assert _file_kind(stat.S_IFDIR) == "a folder" and _file_kind(0) == "not a plain file"


@pytest.mark.skipif(not os.path.isfile("/proc/self/status"), reason="a /proc file that grows past its size")
def test_a_file_that_grows_after_the_size_check_is_refused():
    # /proc files are regular and say 0 bytes, then hold more.
    assert os.stat("/proc/self/status").st_size == 0
    assert _message(InputFileError, read_regular_file, "/proc/self/status", max_bytes=10) == (
        "/proc/self/status: more than the limit of 10 bytes")
    assert len(read_regular_file("/proc/self/status", max_bytes=1 << 20)) > 10


# -- .npy --------------------------------------------------------------------------------------

def _npy(array, version=None) -> bytes:
    buffer = io.BytesIO()
    npy_format.write_array(buffer, np.asarray(array), version=version, allow_pickle=True)
    return buffer.getvalue()


@pytest.mark.parametrize("version", [(1, 0), (2, 0)])
def test_npy_header_fields_of_both_versions(tmp_path, version):
    array = np.arange(12, dtype=">f4").reshape(3, 4)
    data = _npy(np.asfortranarray(array), version)
    (tmp_path / "a.npy").write_bytes(data)
    header = read_npy_header(tmp_path / "a.npy")
    assert header == NpyHeader((3, 4), np.dtype(">f4"), True, len(data) - 48, 48)
    assert type(header.shape) is tuple and type(header.fortran_order) is bool
    np.testing.assert_array_equal(load_npy(tmp_path / "a.npy"), array)


def test_npy_refusals_name_the_file_and_the_reason(tmp_path, monkeypatch):
    monkeypatch.delenv("MOTIONKIT_MAX_INPUT_BYTES", raising=False)
    path = tmp_path / "a.npy"
    data = _npy(np.zeros((4, 3)))
    for truncated in (data[:-8], data + b"\0" * 8):
        path.write_bytes(truncated)
        held = len(truncated) - (len(data) - 96)
        message = (f"{path}: header claims shape (4, 3) of <f8 (96 bytes) but the file holds {held} bytes of data "
                   "(truncated or corrupt)")
        assert _message(InputFileError, read_npy_header, path) == message
        assert _message(InputFileError, load_npy, path) == message
    path.write_bytes(data)
    assert _message(InputFileError, load_npy, path, max_frames=3) == (
        f"{path}: claims 4 frames, more than the limit of 3 (raise it with max_frames= or MOTIONKIT_MAX_FRAMES)")
    huge = bytearray(data)
    huge[huge.index(b"(4, 3)"):huge.index(b"(4, 3)") + 6] = b"(9, 9)"  # claims 648 bytes, holds 96
    path.write_bytes(bytes(huge))
    assert _message(InputFileError, read_npy_header, path, max_bytes=1000) == (
        f"{path}: header claims shape (9, 9) of <f8 (648 bytes) but the file holds 96 bytes of data "
        "(truncated or corrupt)")
    assert _message(InputFileError, read_npy_header, path, max_bytes=600) == (
        f"{path}: header claims shape (9, 9) (648 bytes), more than the limit of 600 "
        "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")
    path.write_bytes(_npy(np.array([{"a": 1}], dtype=object)))
    assert "holds dtype '|O'" in _message(InputFileError, load_npy, path)
    version3 = bytearray(data)
    version3[6] = 3
    path.write_bytes(bytes(version3))
    assert _message(InputFileError, read_npy_header, path) == (
        f"{path}: not a valid .npy file (unsupported .npy format version (3, 0))")
    path.write_bytes(b"not an npy file at all")
    assert _message(InputFileError, load_npy, path).startswith(f"{path}: not a valid .npy file (")


def test_npy_header_limit_over_the_claimed_bytes(tmp_path):
    path = tmp_path / "b.npy"
    data = _npy(np.zeros((10, 10)))  # 800 data bytes
    path.write_bytes(data)
    assert len(data) < 1000
    assert _message(InputFileError, read_npy_header, path, max_bytes=len(data) - 1).endswith(
        "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")
    with zipfile.ZipFile(tmp_path / "c.npz", "w") as archive:  # the claimed-bytes check, on its own
        archive.writestr("x.npy", data)
    with load_npz(tmp_path / "c.npz", max_bytes=len(data) + 200) as npz:
        assert npz.header("x").nbytes == 800
    with load_npz((tmp_path / "c.npz").read_bytes(), max_bytes=799) as npz:
        assert _message(InputFileError, npz.header, "x") == (
            f"<bytes>[x]: {len(data)} uncompressed bytes, more than the 799-byte limit "
            "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")


def test_a_scalar_npy_has_no_frames_to_check(tmp_path):
    (tmp_path / "s.npy").write_bytes(_npy(np.float32(2.5)))
    assert read_npy_header(tmp_path / "s.npy", max_frames=1).shape == ()
    assert load_npy(tmp_path / "s.npy") == np.float32(2.5)


# -- .npz --------------------------------------------------------------------------------------

def _npz(members: dict, *, compression=zipfile.ZIP_STORED) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return buffer.getvalue()


def test_npz_from_a_path_bytes_or_a_stream(tmp_path, monkeypatch):
    monkeypatch.delenv("MOTIONKIT_MAX_INPUT_BYTES", raising=False)
    data = _npz({"a.npy": _npy(np.arange(3)), "b.npy": _npy(np.eye(2)), "notes.txt": b"ignored"})
    (tmp_path / "x.npz").write_bytes(data)
    for source, name in ((tmp_path / "x.npz", str(tmp_path / "x.npz")), (data, "<bytes>"),
                         (bytearray(data), "<bytes>"), (memoryview(data), "<bytes>"), (io.BytesIO(data), "<stream>")):
        with load_npz(source) as archive:
            assert archive.files == ["a", "b"] and "a" in archive and "notes" not in archive
            np.testing.assert_array_equal(archive["b"], np.eye(2))
            assert _message(KeyError, archive.__getitem__, "c") == f"'c is not a member of {name}'"
    with load_npz(io.BytesIO(data), name="clip.npz") as archive:
        assert _message(KeyError, archive.header, "zz") == "'zz is not a member of clip.npz'"
    assert _message(InputFileError, load_npz, b"not a zip", name="n.npz").startswith("n.npz: not a valid .npz archive (")
    assert _message(InputFileError, load_npz, io.BytesIO(b"PK"), ).startswith("<stream>: not a valid .npz archive (")


@pytest.mark.parametrize("kind", ["bytes", "stream", "path"])
def test_npz_limits_reach_every_source(tmp_path, kind):
    data = _npz({"a.npy": _npy(np.zeros((4, 3)))})
    (tmp_path / "x.npz").write_bytes(data)
    source = {"bytes": data, "stream": io.BytesIO(data), "path": tmp_path / "x.npz"}[kind]
    with load_npz(source, max_frames=3) as archive:
        assert "claims 4 frames, more than the limit of 3" in _message(InputFileError, archive.__getitem__, "a")
    source = {"bytes": data, "stream": io.BytesIO(data), "path": tmp_path / "x.npz"}[kind]
    if kind == "path":
        assert "more than the limit of 50" in _message(InputFileError, load_npz, source, max_bytes=50)
    else:
        with load_npz(source, max_bytes=50) as archive:
            assert "more than the 50-byte limit" in _message(InputFileError, archive.__getitem__, "a")


def test_npz_reads_share_one_byte_budget():
    member = _npy(np.zeros(100))  # 800 data bytes
    archive = load_npz(_npz({"a.npy": member, "b.npy": member}), max_bytes=len(member) + 100)
    assert archive["a"].shape == (100,)
    assert _message(InputFileError, archive.__getitem__, "b") == (
        f"<bytes>[b]: {len(member)} uncompressed bytes, more than the {len(member) + 100}-byte limit "
        "(raise it with max_bytes= or MOTIONKIT_MAX_INPUT_BYTES)")
    archive.close()


def test_npz_refuses_duplicate_members_and_closes_on_every_exit(tmp_path):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive, pytest.warns(UserWarning):
        archive.writestr("a.npy", _npy(np.zeros(2)))
        archive.writestr("a.npy", _npy(np.ones(2)))
    (tmp_path / "dup.npz").write_bytes(buffer.getvalue())
    before = _open_fds()
    assert _message(InputFileError, load_npz, tmp_path / "dup.npz") == (
        f"{tmp_path / 'dup.npz'}: the archive lists a member name twice; refused")
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 broken")
    with pytest.raises(InputFileError):
        load_npz(tmp_path / "bad.npz")
    assert _open_fds() == before
    (tmp_path / "ok.npz").write_bytes(_npz({"a.npy": _npy(np.zeros(2))}))
    with load_npz(tmp_path / "ok.npz") as archive:
        assert archive.files == ["a"]
    assert _open_fds() == before


def test_npz_object_members_give_their_pickle_to_a_restricted_reader():
    payload_object = [{"a": 1}, "b"]
    member = _npy(np.array(payload_object, dtype=object))
    archive = load_npz(_npz({"o.npy": member, "v2.npy": _npy(np.array([3], dtype=object), version=(2, 0))}))
    header = archive.header("o", allow_object=True)
    assert header.dtype == np.dtype(object) and header.shape == (2,) and header.nbytes == 0
    assert "holds dtype '|O'" in _message(InputFileError, archive.header, "o")
    assert "holds dtype '|O'" in _message(InputFileError, archive.__getitem__, "o")
    assert pickle.loads(archive.pickled_payload("o")).tolist() == payload_object
    assert pickle.loads(archive.pickled_payload("v2")).tolist() == [3]
    header_end = member.index(b"\n") + 1  # a .npy header ends with its first newline
    small = load_npz(_npz({"o.npy": member}), max_bytes=len(member) + 10)
    assert small.header("o", allow_object=True).data_offset == header_end
    assert small.pickled_payload("o") == member[header_end:]
    # What was read counts against the limit: the member no longer fits.
    assert "uncompressed bytes, more than the" in _message(InputFileError, small.header, "o", allow_object=True)


def test_npz_unreadable_members_are_named():
    member = _npy(np.arange(50.0))
    data = bytearray(_npz({"a.npy": member}, compression=zipfile.ZIP_DEFLATED))
    start = data.index(b"a.npy") + len(b"a.npy")
    data[start + 10:start + 30] = b"\xff" * 20  # corrupt the deflated stream
    archive = load_npz(bytes(data))
    # zlib's own error, not a traceback: a corrupt deflated member is one line naming it.
    for read in (archive.__getitem__, archive.pickled_payload, archive.header):
        assert _message(InputFileError, read, "a").startswith("<bytes>[a]: ")


# -- writes ------------------------------------------------------------------------------------

def test_atomic_write_creates_folders_and_leaves_only_the_file(tmp_path):
    target = tmp_path / "new" / "deep" / "out.bin"
    seen = []

    def write(handle):
        seen.extend(os.listdir(target.parent))
        handle.write(b"data")

    atomic_write(str(target), write)
    assert target.read_bytes() == b"data" and os.listdir(target.parent) == ["out.bin"]
    assert len(seen) == 1 and seen[0].startswith(".out.bin.") and seen[0].endswith(".tmp")


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")

    def fails(handle):
        handle.write(b"half")
        raise ValueError("boom")

    with pytest.raises(ValueError, match="^boom$"):
        atomic_write(target, fails)

    def full(handle):
        raise OSError(28, "No space left on device")

    with pytest.raises(OutputFileError) as error:
        atomic_write(target, full)
    assert str(error.value) == f"cannot write {target}: No space left on device" and error.value.errno == 28
    assert isinstance(error.value, OSError) and isinstance(error.value, MotionkitError)
    mine = OutputFileError(13, "cannot write x: denied")
    with pytest.raises(OutputFileError) as passed:
        atomic_write(target, lambda handle: (_ for _ in ()).throw(mine))
    assert passed.value is mine
    assert target.read_bytes() == b"old" and os.listdir(tmp_path) == ["out.bin"]


def test_an_unwritable_folder_is_an_output_error_naming_the_file(tmp_path):
    (tmp_path / "file").write_text("x")
    target = tmp_path / "file" / "out.npy"
    with pytest.raises(OutputFileError) as error:
        save_npy(target, np.zeros(2))
    assert str(error.value).startswith(f"cannot write {target}: ") and error.value.errno is not None


def test_save_helpers_write_exact_bytes(tmp_path):
    save_json(tmp_path / "a.json", {"b": [1, 2], "a": "é"})
    assert (tmp_path / "a.json").read_bytes() == '{\n  "a": "\\u00e9",\n  "b": [\n    1,\n    2\n  ]\n}\n'.encode()
    assert json.loads((tmp_path / "a.json").read_text()) == {"a": "é", "b": [1, 2]}
    save_text(tmp_path / "t.txt", "café\n")
    assert (tmp_path / "t.txt").read_bytes() == "café\n".encode("utf-8")
    save_npy(tmp_path / "x.npy", [[1, 2]])
    assert (tmp_path / "x.npy").read_bytes() == _npy(np.array([[1, 2]]))
    with pytest.raises(ValueError):
        save_npy(tmp_path / "o.npy", np.array([{}], dtype=object))  # never a pickle
    assert not (tmp_path / "o.npy").exists()


@POSIX
def test_atomic_output_renames_a_readable_file_and_refuses_links_and_folders(tmp_path):
    from motionkit.io import _umask

    previous = os.umask(0o027)
    try:
        assert _umask() == 0o027 and os.umask(0o027) == 0o027  # read without changing it
        target = tmp_path / "video.mp4"
        with atomic_output(target) as temporary:
            assert temporary.parent == tmp_path and temporary.name.startswith(".video.") and temporary.suffix == ".mp4"
            temporary.write_bytes(b"frames")
        assert target.read_bytes() == b"frames" and stat.S_IMODE(target.stat().st_mode) == 0o640
        assert os.listdir(tmp_path) == ["video.mp4"]
    finally:
        os.umask(previous)
    with pytest.raises(RuntimeError), atomic_output(tmp_path / "other.mp4") as temporary:
        temporary.write_bytes(b"x")
        raise RuntimeError("encoder died")
    assert os.listdir(tmp_path) == ["video.mp4"]
    with pytest.raises(OutputFileError) as error, atomic_output(tmp_path / "v2.mp4"):
        raise OSError(5, "Input/output error")
    assert str(error.value) == f"cannot write {tmp_path / 'v2.mp4'}: Input/output error"
    (tmp_path / "link.mp4").symlink_to(target)
    assert _message(ParameterError, lambda: atomic_output(tmp_path / "link.mp4").__enter__()) == (
        f"{tmp_path / 'link.mp4'} is a symbolic link; refusing to write through it")
    (tmp_path / "folder.mp4").mkdir()
    assert _message(ParameterError, lambda: atomic_output(tmp_path / "folder.mp4").__enter__()) == (
        f"{tmp_path / 'folder.mp4'} exists and is not a regular file")
    assert target.read_bytes() == b"frames"
