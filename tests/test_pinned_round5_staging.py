"""Pins of :class:`motionkit.convert.staging.ClipFiles` (issue 25): where its temporaries live and
what they are called, folders it creates, what it refuses to write, its writer pool, a second commit.

The expectations are the module's contract, checked from outside: the temporary of every file is
named like the ones :func:`motionkit.convert.output_folder.remove_stale_temporaries` cleans up after
a killed run (``.{name}.{random}.tmp``) and sits in the file's own folder (a rename within one
folder is atomic); numpy's own refusal to pickle; the thread that wrote each temporary.
"""

from __future__ import annotations

import os
import re
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import motionkit.convert.staging as staging
from motionkit.convert.output_folder import remove_stale_temporaries
from motionkit.convert.staging import ClipFiles


def _renames(monkeypatch):
    """Record every (temporary, final) rename of a commit, then do it."""
    renames = []
    real_replace = os.replace

    def recording_replace(source, target):
        renames.append((os.fspath(source), os.fspath(target)))
        real_replace(source, target)

    monkeypatch.setattr(staging.os, "replace", recording_replace)
    return renames


def test_each_temporary_is_a_hidden_tmp_file_beside_its_file(tmp_path, monkeypatch):
    renames = _renames(monkeypatch)
    files = ClipFiles()
    files.add_npy(tmp_path / "new_joint_vecs" / "clip.npy", np.arange(6.0).reshape(2, 3))
    files.add_text(tmp_path / "texts" / "clip.txt", "a person dances#a/DET person/NOUN#0.0#0.0\n")
    files.commit()
    assert [os.path.basename(final) for _, final in renames] == ["clip.npy", "clip.txt"]
    for temporary, final in renames:
        name = os.path.basename(final)
        assert os.path.dirname(temporary) == os.path.dirname(final)
        assert re.fullmatch(rf"\.{re.escape(name)}\.[^/]+\.tmp", os.path.basename(temporary)), temporary
        # The cleaner of a killed run recognises exactly this name.
        with open(temporary, "wb"):
            pass
    assert remove_stale_temporaries(tmp_path, ["new_joint_vecs", "texts"]) == 2
    np.testing.assert_array_equal(np.load(tmp_path / "new_joint_vecs" / "clip.npy"), np.arange(6.0).reshape(2, 3))


def test_missing_folders_are_created_at_any_depth(tmp_path):
    target = tmp_path / "out" / "slices" / "deep" / "clip.npy"
    files = ClipFiles()
    files.add_npy(target, np.ones((3, 263), np.float32))
    files.commit()
    assert np.load(target).dtype == np.float32 and np.load(target).shape == (3, 263)


def test_an_object_array_is_refused_not_pickled(tmp_path):
    with pytest.raises(ValueError, match="allow_pickle=False"):
        ClipFiles().add_npy(tmp_path / "clip.npy", np.array([{"not": "numbers"}], dtype=object))
    assert not (tmp_path / "clip.npy").exists()


def test_the_writer_pool_writes_the_temporaries(tmp_path, monkeypatch):
    threads = []
    real_write = staging._write_temporary

    def recording_write(path, data):
        threads.append(threading.current_thread() is threading.main_thread())
        return real_write(path, data)

    monkeypatch.setattr(staging, "_write_temporary", recording_write)
    with ThreadPoolExecutor(2) as pool:
        files = ClipFiles(writer=pool)
        for index in range(3):
            files.add_text(tmp_path / f"{index}.txt", f"{index}\n")
        files.commit()
    assert threads == [False, False, False]
    files = ClipFiles()
    files.add_text(tmp_path / "alone.txt", "x\n")
    files.commit()
    assert threads[-1] is True


def test_a_second_commit_writes_only_what_was_added_since(tmp_path):
    files = ClipFiles()
    files.add_text(tmp_path / "first.txt", "first\n")
    files.commit()
    (tmp_path / "first.txt").write_text("changed by the user\n")
    files.add_text(tmp_path / "second.txt", "second\n")
    files.commit()
    assert (tmp_path / "first.txt").read_text() == "changed by the user\n"
    assert (tmp_path / "second.txt").read_text() == "second\n"
    files.commit()  # nothing pending: nothing written, nothing raised
    assert sorted(p.name for p in tmp_path.iterdir()) == ["first.txt", "second.txt"]
