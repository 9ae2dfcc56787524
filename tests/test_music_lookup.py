"""``find_music`` (eval --music, render, plot beats): one rule for the names samplers and peer repositories write."""

from __future__ import annotations

import pytest

from motionkit import ParameterError
from motionkit.evaluation.dance import find_music

SEQUENCE = "gPO_sBM_cAll_d10_mPO1_ch02"


@pytest.fixture()
def music_dir(tmp_path):
    folder = tmp_path / "music"
    folder.mkdir()
    for stem in ("mPO1", "mBR0", SEQUENCE, f"test_{SEQUENCE}"):
        (folder / f"{stem}.wav").write_bytes(b"RIFF")
    return folder


@pytest.mark.parametrize("clip, expected", [
    (f"test_{SEQUENCE}", f"test_{SEQUENCE}.wav"),  # EDGE: its own wav first
    (f"{SEQUENCE}_000", f"{SEQUENCE}.wav"),  # mcm sample --num-samples 3: the sequence's own wav
    (f"M{SEQUENCE}_slice2", f"{SEQUENCE}.wav"),
    (f"{SEQUENCE}_mPO1", f"{SEQUENCE}.wav"),  # FACT, paired
    (f"{SEQUENCE}_mBR0", "mBR0.wav"),  # FACT, another piece: never the sequence's own music
    ("gPO_sBM_cAll_d11_mPO1_ch02_001", "mPO1.wav"),  # no own wav: the shared piece
    ("mBR0_003", "mBR0.wav"),
])
def test_music_of_each_naming_style(music_dir, clip, expected):
    assert find_music(music_dir, clip).name == expected


def test_look_alike_names_get_no_music(music_dir):
    with pytest.raises(ParameterError, match="no music for 'take_01_dancer_02_main_v2'"):
        find_music(music_dir, "take_01_dancer_02_main_v2")
    with pytest.raises(ParameterError, match="no music for"):
        find_music(music_dir, "xgPO_sBM_cAll_d10_mPO1_ch02")


def test_a_special_file_as_music_is_refused_by_name_not_reported_missing(tmp_path):
    """Issue 21 #11: a FIFO as --music, or as a clip's wav in the folder, is named as a FIFO when read."""
    import os

    from motionkit.evaluation.dance import beats_of_music

    fifo = tmp_path / "song.wav"
    os.mkfifo(fifo)
    assert find_music(fifo, SEQUENCE) == fifo
    folder = tmp_path / "music"
    folder.mkdir()
    os.mkfifo(folder / f"{SEQUENCE}.wav")
    assert find_music(folder, SEQUENCE) == folder / f"{SEQUENCE}.wav"
    for path in (fifo, folder / f"{SEQUENCE}.wav"):
        with pytest.raises(ParameterError, match="not a regular file \\(a FIFO\\)"):
            beats_of_music(path, "bailando", SEQUENCE)
