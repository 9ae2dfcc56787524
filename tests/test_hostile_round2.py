"""Issue 21: hostile inputs, round 2 -- the commands added since round 1 keep the promises of docs/threat_model.md.

Each test builds the hostile file for real (a pickle that calls ``os.system``,
a FIFO, a ``/dev/zero`` link, a zip bomb, a long silent FLAC) and runs the
library call or the command on it; the ones about memory run in a subprocess
under ``RLIMIT_AS`` with a timeout.  The numbered comments refer to the items
of the issue.
"""

from __future__ import annotations

import os
import pickle
import signal
import zipfile

import numpy as np
import pytest

from motionkit import ParameterError

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX special files")


@pytest.fixture(autouse=True)
def _no_hang():
    """A reader that blocks (a FIFO opened without O_NONBLOCK) fails the test instead of hanging it."""

    def fail(*_):
        raise TimeoutError("reader blocked")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


class _RunsCommand:
    """Pickles to a call of ``os.system(command)``: what a hostile GloVe file holds."""

    def __init__(self, command: str):
        self.command = command

    def __reduce__(self):
        return os.system, (self.command,)


# --------------------------------------------------------------------------- 1. code execution


def _glove_folder(folder, *, words=None, index=None):
    folder.mkdir(exist_ok=True)
    np.save(folder / "our_vab_data.npy", np.arange(9, dtype=np.float32).reshape(3, 3))
    (folder / "our_vab_words.pkl").write_bytes(pickle.dumps(["sos", "eos", "unk"] if words is None else words))
    (folder / "our_vab_idx.pkl").write_bytes(pickle.dumps({"sos": 0, "eos": 1, "unk": 2} if index is None else index))
    return folder


def test_glove_pickles_are_read_without_running_code(tmp_path):
    from motionkit.t2m import load_word_vectors

    vectors = load_word_vectors(_glove_folder(tmp_path / "ok"))
    np.testing.assert_array_equal(vectors["eos"], [3.0, 4.0, 5.0])
    marker = tmp_path / "owned"
    for name in ("words", "index"):
        hostile = {name: [_RunsCommand(f"touch {marker}")]}
        folder = _glove_folder(tmp_path / name, **hostile)
        with pytest.raises(ParameterError, match=r"refused to load global (posix|os)\.system"):
            load_word_vectors(folder)
        assert not marker.exists()


@pytest.mark.parametrize("words, index, message", [
    ({"sos": 0}, None, r"words\.pkl: expected a list of words \(str\), got dict"),
    (["sos", 3], None, r"words\.pkl: expected a list of words"),
    (None, ["sos"], r"idx\.pkl: expected a dict word -> row, got list"),
    (None, {"sos": 0, "eos": 7, "unk": 2}, r"idx\.pkl: entry 'eos': 7 is not a row of the 3 vectors"),
    (None, {"sos": 0, "eos": True, "unk": 2}, r"idx\.pkl: entry 'eos': True is not a row"),
    (None, {"sos": 0, "unk": 2}, r"idx\.pkl has no row for 1 words .* \(first 'eos'\)"),
])
def test_glove_files_must_hold_a_word_list_and_a_word_index(tmp_path, words, index, message):
    from motionkit.t2m import load_word_vectors

    with pytest.raises(ParameterError, match=message):
        load_word_vectors(_glove_folder(tmp_path / "g", words=words, index=index))


def test_glove_special_files_are_refused_by_kind(tmp_path):
    from motionkit.t2m import load_word_vectors

    folder = _glove_folder(tmp_path / "g")
    (folder / "our_vab_words.pkl").unlink()
    os.mkfifo(folder / "our_vab_words.pkl")
    with pytest.raises(ParameterError, match=r"our_vab_words\.pkl: not a regular file \(a FIFO\)"):
        load_word_vectors(folder)
    (folder / "our_vab_data.npy").unlink()
    (folder / "our_vab_data.npy").symlink_to("/dev/zero")
    with pytest.raises(ParameterError, match=r"our_vab_data\.npy: not a regular file \(a character device\)"):
        load_word_vectors(folder)
