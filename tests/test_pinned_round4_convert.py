"""Pinned behaviour of the converters' staging and resume (issue 25).

- A real write failure of ONE file of a clip: the process's file-size limit (``RLIMIT_FSIZE``,
  with ``SIGXFSZ`` ignored, so ``write`` fails with ``EFBIG``) lets the small files of the clip
  be written and the large one fail half-way, as a full disk would.  Nothing of the clip may
  become visible, no temporary may stay, and the clip must not be marked done.
- A rerun with other inputs or options (new music, ``--fix-downsampling``) must redo what they
  change and resume the rest; the expected arrays are those of a fresh run or of the reference
  rule (the 59.94-FPS clip of the HumanML3D build spans ``(end - start) * 2 / 59.94`` s).
"""

from __future__ import annotations

import contextlib
import errno
import resource
import signal
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from motionkit.aist_names import music_tempo
from motionkit.audio import audio_features
from motionkit.convert import aist_conversion, run_conversion
from motionkit.convert.staging import ClipFiles
from motionkit.features import hml263_to_joints, joints_to_hml263
from motionkit.synthetic import click_track, make_aist_corpus, walking, write_wav


LIMIT = 40_000  # bytes: every feature file of the corpus below is larger, every other clip file smaller


@contextlib.contextmanager
def file_size_limit(limit: int):
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    previous = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, previous)


@pytest.mark.parametrize("threads", [0, 3])
def test_a_write_that_fails_in_one_file_leaves_nothing_of_the_clip(tmp_path, threads):
    writer = ThreadPoolExecutor(max_workers=threads) if threads else None
    files = ClipFiles(writer)
    small = tmp_path / "new_joints" / "a.npy"
    large = tmp_path / "new_joint_vecs" / "a.npy"
    text = tmp_path / "texts" / "a.txt"
    files.add_npy(small, np.zeros((4, 3), np.float32))
    files.add_npy(large, np.zeros((200, 263), np.float32))  # 210 kB
    files.add_text(text, "a caption\n")
    with file_size_limit(LIMIT), pytest.raises(OSError) as failure:
        files.commit()
    assert failure.value.errno == errno.EFBIG
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()) == []
    # The same files commit once there is room.
    files.commit()
    if writer is not None:
        writer.shutdown()
    assert np.load(large).shape == (200, 263) and text.read_text() == "a caption\n"
    assert np.load(small).shape == (4, 3)


def test_a_clip_whose_feature_file_cannot_be_written_fails_and_is_not_done(tmp_path):
    root = tmp_path / "aist"
    names = make_aist_corpus(root, durations=(2.0, 2.5), num_ignored=0, num_val=0, num_test=0)["names"]
    out = tmp_path / "out"
    # Compiled before the limit (numba cannot write its cache under it and would compile again).
    hml263_to_joints(joints_to_hml263(walking(8)))
    with file_size_limit(LIMIT):
        summary = run_conversion(aist_conversion(root, out, audio=False), jobs=1, allow_empty_split=True)
    assert summary.counts.ok == 0 and sorted(e.id for e in summary.errors) == sorted(names)
    assert all("File too large" in e.error for e in summary.errors)
    clip_files = [p for p in out.rglob("*.npy") if p.stem in names] + list(out.rglob("*.tmp"))
    assert clip_files == [] and not list((out / ".motionkit" / "done").glob("*.json"))
    # The rerun with room converts every clip (none is taken for done).
    again = run_conversion(aist_conversion(root, out, audio=False), jobs=1, allow_empty_split=True)
    assert again.counts.ok == len(names) and again.resumed == 0


def test_new_music_redoes_the_clips_of_its_track_only(tmp_path):
    root = tmp_path / "aist"
    info = make_aist_corpus(root, durations=(2.0, 2.2), music_ids=("mBR0", "mHO3"), num_ignored=0,
                            num_val=0, num_test=0)
    (on_new_music,) = [n for n in info["names"] if info["music_ids"][n] == "mBR0"]
    (other,) = [n for n in info["names"] if n != on_new_music]
    out = tmp_path / "out"
    run_conversion(aist_conversion(root, out), jobs=1, allow_empty_split=True)
    kept = (out / "audio_features" / f"{other}.npy").read_bytes()
    # Another recording of mBR0 (another tempo): its clip must get the new music's rows.
    signal = click_track(4.0, bpm=132.0, sample_rate=16000, seed=5)
    write_wav(root / "music" / "mBR0.wav", signal, 16000)
    rerun = run_conversion(aist_conversion(root, out), jobs=1, allow_empty_split=True)
    assert (rerun.resumed, rerun.converted) == (1, 1)
    rows = np.load(out / "audio_features" / f"{on_new_music}.npy")
    expected = audio_features(root / "music" / "mBR0.wav", fps=20, start_bpm=music_tempo("mBR0"))
    np.testing.assert_allclose(rows, expected[: len(rows)], rtol=1e-5, atol=1e-4)
    assert (out / "audio_features" / f"{other}.npy").read_bytes() == kept
