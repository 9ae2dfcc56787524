"""Nothing lost, nothing half-written: the runner defects of issue 10 (#1, #6-#9, #13-#15, worker crashes)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from motionkit.convert import aist_conversion, run_conversion
from motionkit.convert.dataset import OutputFolderError
from motionkit.convert.output_folder import OutputLock
from motionkit.data import ConvertedFolder
from motionkit.synthetic import make_aist_corpus


def sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def tree(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): sha(p) for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.is_symlink() and ".motionkit" not in p.parts}


@pytest.fixture
def corpus(tmp_path):
    root = tmp_path / "aist"
    # >= 3.25 s: every dance has a training slice (issue 20)
    names = make_aist_corpus(root, durations=(3.4, 3.5, 3.6, 3.3), num_ignored=0)["names"]
    return root, names


@pytest.fixture
def converted(corpus, tmp_path):
    root, names = corpus
    out = tmp_path / "out"
    summary = run_conversion(aist_conversion(root, out), jobs=1)
    assert summary.counts.ok == len(names)
    return out


def test_unreadable_audio_on_rerun_deletes_nothing_anywhere(corpus, converted, tmp_path):
    """#1: the rerun once removed {id}.npy from every folder under OUT, through symlinks."""
    root, _ = corpus
    out = converted
    clip = "gBR_sBM_cAll_d01_mBR0_ch01"
    (out / "samples").mkdir()
    shutil.copy(out / "new_joint_vecs" / f"{clip}.npy", out / "samples" / f"{clip}.npy")
    preds = tmp_path / "preds"
    preds.mkdir()
    shutil.copy(out / "new_joints" / f"{clip}.npy", preds / f"{clip}.npy")
    (out / "linked").symlink_to(preds, target_is_directory=True)
    before, preds_before = tree(out), tree(preds)
    (root / "music" / "mBR0.wav").write_text("not a wav")

    summary = run_conversion(aist_conversion(root, out), jobs=1)
    assert [error.id for error in summary.errors] == [clip]
    assert "cannot read audio" in summary.errors[0].error
    assert tree(preds) == preds_before  # outside OUT, behind a symlink
    after = tree(out)
    for name, digest in before.items():  # the user's copy and the clip's own arrays all survive
        if name.endswith(".npy") and not name.startswith(("Mean", "Std")):
            assert after[name] == digest, name
    # Stale-output rule: the clip's old files stay, but it is no longer listed (its audio changed).
    assert clip not in (out / "full_all.txt").read_text().split()
    assert f"{clip}_slice0" not in (out / "all.txt").read_text().split()
    ConvertedFolder(out)


def test_a_symlinked_output_folder_is_refused(corpus, converted, tmp_path):
    root, _ = corpus
    elsewhere = tmp_path / "elsewhere"
    shutil.move(converted / "texts", elsewhere)
    (converted / "texts").symlink_to(elsewhere, target_is_directory=True)
    before = tree(elsewhere)
    with pytest.raises(OutputFolderError, match="symlink"):
        run_conversion(aist_conversion(root, converted), jobs=1, overwrite=True)
    assert tree(elsewhere) == before


def test_a_name_ending_in_a_newline_is_an_error_not_an_id(corpus, tmp_path):
    """#6: ``$`` accepted a trailing newline; the id was then listed twice."""
    root, names = corpus
    shutil.copy(root / "motions" / f"{names[0]}.pkl", root / "motions" / f"{names[0]}\n.pkl")
    out = tmp_path / "out"
    summary = run_conversion(aist_conversion(root, out), jobs=1)
    assert [error.id for error in summary.errors] == [names[0] + "\n"]
    assert (out / "full_all.txt").read_text().split("\n")[:-1] == sorted(names)
    ConvertedFolder(out)  # opens: no id is listed twice


def test_stale_temporaries_of_a_killed_run_are_ours_only(corpus, converted, tmp_path):
    """#8: only regular files named like our temporaries, in our folders."""
    root, _ = corpus
    ours = converted / "new_joint_vecs" / ".gBR_sBM_cAll_d01_mBR0_ch01.npy.k2j4_x9q.tmp"
    ours.write_bytes(b"half")
    state = converted / ".motionkit" / "done" / ".gBR_sBM_cAll_d01_mBR0_ch01.json.abc123de.tmp"
    state.write_bytes(b"half")
    user_file = converted / "new_joint_vecs" / "notes.tmp"
    user_file.write_text("mine")
    user_hidden = converted / "new_joint_vecs" / ".draft.md.abc123de.tmp"  # not a kind of file we write
    user_hidden.write_text("mine")
    (converted / "samples").mkdir()
    elsewhere = converted / "samples" / ".x.npy.abc123de.tmp"
    elsewhere.write_text("not in our folders")
    target = tmp_path / "target.txt"
    target.write_text("keep")
    link = converted / "new_joints" / ".y.npy.abc123de.tmp"
    link.symlink_to(target)
    run_conversion(aist_conversion(root, converted), jobs=1)
    assert not ours.exists() and not state.exists()
    assert user_file.read_text() == "mine" and user_hidden.read_text() == "mine" and elsewhere.exists()
    assert link.is_symlink() and target.read_text() == "keep"


def test_io_error_on_overwrite_keeps_the_lists_of_what_is_valid(corpus, converted, monkeypatch):
    """#9: an I/O error once rewrote every split list empty while all arrays were intact."""
    root, names = corpus
    lists = {name: (converted / name).read_text() for name in ("all.txt", "train.txt", "val.txt", "test.txt",
                                                                "full_all.txt", "full_train.txt")}
    arrays = tree(converted)

    def failing_commit(self):
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr("motionkit.convert.staging.ClipFiles.commit", failing_commit)
    summary = run_conversion(aist_conversion(root, converted), jobs=1, overwrite=True)
    assert len(summary.errors) == len(names)
    assert all("Read-only" in error.error and "kept" in error.error for error in summary.errors)
    assert {name: (converted / name).read_text() for name in lists} == lists
    assert {k: v for k, v in tree(converted).items() if k.endswith(".npy") and "/" in k} == \
        {k: v for k, v in arrays.items() if k.endswith(".npy") and "/" in k}


def test_two_conversions_into_one_folder_are_refused(corpus, converted):
    """#15: the second one says another conversion holds the folder."""
    root, _ = corpus
    with OutputLock(converted):
        with pytest.raises(OutputFolderError, match="another motionkit conversion"):
            run_conversion(aist_conversion(root, converted), jobs=1)
    run_conversion(aist_conversion(root, converted), jobs=1)  # released


def test_unwritable_output_is_one_line(corpus, tmp_path):
    """#10 (converter side): a folder that cannot be created is an OutputFolderError naming it."""
    root, _ = corpus
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(OutputFolderError, match="cannot write the output folder"):
        run_conversion(aist_conversion(root, blocker / "out"), jobs=1)


def test_ctrl_c_exits_130(corpus, tmp_path, monkeypatch, capsys):
    """#14: 130 (128 + SIGINT), not 1 (= some sequences failed)."""
    from motionkit_cli.main import main

    root, _ = corpus

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("motionkit.convert.run_conversion", interrupted)
    with pytest.raises(SystemExit) as exit_info:
        main(["convert", "aist++", str(root), str(tmp_path / "out"), "--quiet"])
    assert exit_info.value.code == 130
    assert "Interrupted" in capsys.readouterr().err


class CrashOn:
    """A loader that kills its own worker process (as a segfault would) for one clip."""

    def __init__(self, loader, clip_id):
        self.loader, self.clip_id = loader, clip_id

    def __call__(self, clip, raw):
        if clip.seq_id == self.clip_id:
            os.kill(os.getpid(), signal.SIGKILL)
        return self.loader(clip, raw)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_a_worker_crash_fails_its_file_not_the_corpus(corpus, tmp_path):
    root, names = corpus
    conversion = aist_conversion(root, tmp_path / "out", audio=False)
    conversion.scan.loader = CrashOn(conversion.scan.loader, names[1])
    summary = run_conversion(conversion, jobs=2)
    assert [error.id for error in summary.errors] == [names[1]]
    assert "worker process died" in summary.errors[0].error
    assert summary.counts.ok == len(names) - 1


_ORPHAN_SCRIPT = textwrap.dedent('''
    import os, sys, time
    from motionkit.convert import aist_conversion, run_conversion

    class Sleepy:
        def __init__(self, folder):
            self.folder = folder
        def __call__(self, clip, raw):
            open(os.path.join(self.folder, str(os.getpid())), "w").close()
            time.sleep(120)

    root, out, pids = sys.argv[1:4]
    conversion = aist_conversion(root, out, audio=False)
    conversion.scan.loader = Sleepy(pids)
    run_conversion(conversion, jobs=2)
''')


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in status  # a zombie has exited


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_when_the_converter_is_killed(corpus, tmp_path):
    """#7: after SIGKILL of the main process, two workers once kept running for minutes."""
    root, _ = corpus
    pids = tmp_path / "pids"
    pids.mkdir()
    script = tmp_path / "convert.py"
    script.write_text(_ORPHAN_SCRIPT)
    parent = subprocess.Popen([sys.executable, str(script), str(root), str(tmp_path / "out"), str(pids)])
    try:
        deadline = time.monotonic() + 60
        while len(list(pids.iterdir())) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        workers = [int(p.name) for p in pids.iterdir()]
        assert len(workers) == 2
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)
