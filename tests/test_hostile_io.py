"""Issue 10 #3 / #10: bounded readers of motionkit.io (regular files only, headers checked before data)."""

import os
import signal
import zipfile
from pathlib import Path

import numpy as np
import pytest
from numpy.lib import format as npy_format

from motionkit.io import (
    DEFAULT_MAX_FRAMES,
    InputFileError,
    load_npy,
    load_npz,
    read_npy_header,
    read_regular_file,
)


@pytest.fixture(autouse=True)
def _no_hang():
    """A reader that blocks (a FIFO opened without O_NONBLOCK) fails the test instead of hanging it."""

    def fail(*_):
        raise TimeoutError("reader blocked")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def npy_with_header(path, shape, dtype="<f4", data=b""):
    """A .npy file whose header claims ``shape`` followed by ``data`` (as a hostile writer makes it)."""
    with open(path, "wb") as handle:
        npy_format.write_array_header_1_0(
            handle, {"descr": dtype, "fortran_order": False, "shape": tuple(shape)}
        )
        handle.write(data)
    return path


def test_plain_arrays_round_trip(tmp_path, rng):
    for array in (rng.normal(size=(40, 263)).astype(np.float32), np.arange(7), np.zeros((0, 3)), np.float64(3.0),
                  np.asfortranarray(rng.normal(size=(5, 4)))):
        path = tmp_path / "a.npy"
        np.save(path, array)
        loaded = load_npy(path)
        np.testing.assert_array_equal(loaded, array)
        assert loaded.dtype == array.dtype
        header = read_npy_header(path)
        assert header.shape == np.shape(array) and header.nbytes == np.asarray(array).nbytes


def test_empty_file_is_a_one_line_error_naming_it(tmp_path):
    empty = tmp_path / "empty.npy"
    empty.write_bytes(b"")
    with pytest.raises(InputFileError, match=r"empty\.npy: not a valid \.npy file"):
        load_npy(empty)


def test_a_header_claiming_1e9_frames_is_refused_before_allocating(tmp_path):
    path = npy_with_header(tmp_path / "huge.npy", (10**9, 263), data=b"\x00" * 64)
    with pytest.raises(InputFileError, match=r"huge\.npy: header claims shape \(1000000000, 263\)"):
        load_npy(path)
    # Within the limits but more than the file holds: truncated.
    short = npy_with_header(tmp_path / "short.npy", (100, 263), data=b"\x00" * 64)
    with pytest.raises(InputFileError, match=r"short\.npy: header claims .* but the file holds 64 bytes"):
        load_npy(short)


def test_frame_limit_default_keyword_and_environment(tmp_path, monkeypatch):
    path = tmp_path / "long.npy"
    np.save(path, np.zeros((DEFAULT_MAX_FRAMES + 1, 1), dtype=np.uint8))
    with pytest.raises(InputFileError, match=f"claims {DEFAULT_MAX_FRAMES + 1} frames"):
        load_npy(path)
    assert load_npy(path, max_frames=DEFAULT_MAX_FRAMES + 1).shape[0] == DEFAULT_MAX_FRAMES + 1
    monkeypatch.setenv("MOTIONKIT_MAX_FRAMES", str(DEFAULT_MAX_FRAMES + 1))
    assert load_npy(path).shape[0] == DEFAULT_MAX_FRAMES + 1
    monkeypatch.setenv("MOTIONKIT_MAX_FRAMES", "ten")
    with pytest.raises(Exception, match="MOTIONKIT_MAX_FRAMES must be a positive integer"):
        load_npy(path)


def test_byte_limit_keyword_and_environment(tmp_path, monkeypatch):
    path = tmp_path / "a.npy"
    np.save(path, np.zeros(1000))
    with pytest.raises(InputFileError, match=r"a\.npy: 8128 bytes, more than the limit of 8000"):
        load_npy(path, max_bytes=8000)
    monkeypatch.setenv("MOTIONKIT_MAX_INPUT_BYTES", "8000")
    with pytest.raises(InputFileError, match="limit of 8000"):
        read_regular_file(path)
    assert len(read_regular_file(path, max_bytes=9000)) == 8128


@pytest.mark.parametrize("array", [np.array([1, "x"], dtype=object), np.zeros(3, dtype=[("a", "O"), ("b", "f8")]),
                                   np.zeros(3, dtype=[("a", "f8"), ("b", "i4")]), np.array(["ab", "cd"])])
def test_non_numeric_dtypes_are_refused_from_the_header(tmp_path, array):
    path = tmp_path / "weird.npy"
    np.save(path, array, allow_pickle=True)
    with pytest.raises(InputFileError, match=r"weird\.npy: holds dtype .*expected a numeric array"):
        load_npy(path)


def test_special_files_are_refused_without_reading(tmp_path):
    zero = tmp_path / "zero.npy"
    zero.symlink_to("/dev/zero")
    with pytest.raises(InputFileError, match=r"zero\.npy: not a regular file \(a character device\)"):
        load_npy(zero)
    fifo = tmp_path / "fifo.npy"
    os.mkfifo(fifo)
    with pytest.raises(InputFileError, match=r"fifo\.npy: not a regular file \(a FIFO\)"):
        read_npy_header(fifo)
    with pytest.raises(InputFileError, match="a folder"):
        read_regular_file(tmp_path)
    linked = tmp_path / "linked.npy"
    np.save(tmp_path / "real.npy", np.arange(3))
    linked.symlink_to(tmp_path / "real.npy")  # a link to a regular file is fine
    np.testing.assert_array_equal(load_npy(linked), np.arange(3))


def zip_bomb(path, uncompressed_bytes, claimed_shape=None):
    """An .npz whose ``poses.npy`` inflates to ``uncompressed_bytes`` of zeros (kilobytes on disk)."""
    rows = uncompressed_bytes // (165 * 8)
    shape = claimed_shape or (rows, 165)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        with archive.open("poses.npy", "w", force_zip64=True) as member:
            npy_format.write_array_header_1_0(member, {"descr": "<f8", "fortran_order": False, "shape": shape})
            block = b"\x00" * (1 << 20)
            for _ in range(rows * 165 * 8 // len(block)):
                member.write(block)
        archive.writestr("trans.npy", b"")
    return path


def test_zip_bomb_is_refused_from_the_member_header(tmp_path):
    path = zip_bomb(tmp_path / "bomb.npz", 64 << 20)
    assert path.stat().st_size < 200_000
    with load_npz(path, max_bytes=16 << 20) as archive:
        assert set(archive.files) == {"poses", "trans"}
        with pytest.raises(InputFileError, match=r"bomb\.npz\[poses\]: \d+ uncompressed bytes, more than"):
            archive["poses"]
        with pytest.raises(InputFileError, match=r"bomb\.npz\[trans\]: not a valid \.npy"):
            archive["trans"]
    lying = zip_bomb(tmp_path / "lying.npz", 4 << 20, claimed_shape=(10**8, 165))
    with load_npz(lying) as archive, pytest.raises(InputFileError, match=r"lying\.npz\[poses\]: header claims"):
        archive["poses"]


def test_npz_members_round_trip_and_duplicates_are_refused(tmp_path, rng):
    poses = rng.normal(size=(30, 165))
    np.savez_compressed(tmp_path / "ok.npz", poses=poses, fps=np.float64(30))
    with load_npz(tmp_path / "ok.npz") as archive:
        np.testing.assert_array_equal(archive["poses"], poses)
        assert float(archive["fps"]) == 30.0
    with zipfile.ZipFile(tmp_path / "dup.npz", "w") as archive:
        archive.writestr("poses.npy", b"a")
        with pytest.warns(UserWarning):
            archive.writestr("poses.npy", b"b")
    with pytest.raises(InputFileError, match="lists a member name twice"):
        load_npz(tmp_path / "dup.npz")
    (tmp_path / "not.npz").write_bytes(b"PK\x03\x04 garbage")
    with pytest.raises(InputFileError, match=r"not\.npz: not a valid \.npz archive"):
        load_npz(tmp_path / "not.npz")


def test_body_model_with_string_arrays_is_a_named_error(tmp_path):
    import pickle

    from motionkit import MotionkitError
    from motionkit.body import load_body_model

    # An .npz refuses string members at its header; a .pkl can hold plain lists of strings.
    model = {"v_template": [["a", "b", "c"]], "shapedirs": np.zeros((1, 3, 10)),
             "J_regressor": np.zeros((24, 1)), "kintree_table": np.zeros((2, 24), dtype=np.int64)}
    path = tmp_path / "strings.pkl"
    path.write_bytes(pickle.dumps(model, protocol=2))
    with pytest.raises(MotionkitError, match=r"strings\.pkl: non-numeric model arrays"):
        load_body_model(path)


def test_unwritable_outputs_are_one_line_errors_naming_the_file(tmp_path):
    from click.testing import CliRunner

    from motionkit.io import OutputFileError, atomic_output, atomic_write
    from motionkit_cli.main import cli

    # /proc refuses new files even for root (permission bits do not stop root).
    target = Path("/proc/motionkit-test-output.npy")
    with pytest.raises(OutputFileError, match=r"^cannot write /proc/motionkit-test-output\.npy: "):
        atomic_write(target, lambda handle: handle.write(b"x"))
    with pytest.raises(OSError):  # still an OSError for callers that handle I/O errors
        with atomic_output(target):
            pass
    motion = tmp_path / "walk.npy"
    from motionkit.synthetic import walking

    np.save(motion, walking(30))
    result = CliRunner().invoke(cli, ["export", "bvh", str(motion), "/proc/motionkit-test.bvh"])
    assert result.exit_code == 1
    assert result.output.strip().splitlines()[-1] == (
        "Error: cannot write /proc/motionkit-test.bvh: No such file or directory")


def test_text_files_are_bounded_utf8_from_regular_files(tmp_path, monkeypatch):
    from motionkit.io import read_json_file, read_text_file

    csv = tmp_path / "index.csv"
    csv.write_bytes(b"\xef\xbb\xbfsource_path,new_name\r\n")  # a spreadsheet's UTF-8 BOM is dropped
    assert read_text_file(csv) == "source_path,new_name\r\n"
    (tmp_path / "latin1.txt").write_bytes("caf\xe9".encode("latin-1"))
    with pytest.raises(InputFileError, match=r"latin1\.txt: not UTF-8 text \(byte 3: unexpected end of data"):
        read_text_file(tmp_path / "latin1.txt")
    monkeypatch.setenv("MOTIONKIT_MAX_TEXT_BYTES", "10")
    with pytest.raises(InputFileError, match=r"index\.csv: 25 bytes, more than the limit of 10 .*MOTIONKIT_MAX_TEXT_BYTES"):
        read_text_file(csv)
    assert read_text_file(csv, max_bytes=100).startswith("source")
    monkeypatch.delenv("MOTIONKIT_MAX_TEXT_BYTES")
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    with pytest.raises(InputFileError, match=r"fifo\.json: not a regular file \(a FIFO\)"):
        read_json_file(fifo)
    (tmp_path / "deep.json").write_text("[" * 200_000)
    with pytest.raises(InputFileError, match=r"deep\.json: JSON nested too deeply"):
        read_json_file(tmp_path / "deep.json")
    (tmp_path / "bad.json").write_text("{'fps': 20}")
    with pytest.raises(InputFileError, match=r"bad\.json: not valid JSON"):
        read_json_file(tmp_path / "bad.json")


def test_npz_text_members_are_short_strings_only(tmp_path):
    np.savez(tmp_path / "a.npz", gender=np.array("female"), old=np.array(b"male"), poses=np.zeros((2, 3)),
             long=np.array("x" * 5000))
    with load_npz(tmp_path / "a.npz") as archive:
        assert archive.text("gender") == "female" and archive.text("old") == b"male"
        with pytest.raises(InputFileError, match=r"a\.npz\[poses\]: expected one string, got dtype '<f8'"):
            archive.text("poses")
        with pytest.raises(InputFileError, match=r"a\.npz\[long\]: a text member of 20000 bytes, more than the 1024"):
            archive.text("long")
        with pytest.raises(InputFileError, match=r"a\.npz\[gender\]: holds dtype '<U6'"):
            archive["gender"]  # numeric reads still refuse strings
