"""Pinned behaviour of the shared helpers (issue 25): AIST++ names, validators, the job pool.

Expected values are the AIST++ naming convention and tempo table written out, and messages /
results worked out by hand.
"""

from __future__ import annotations

import pytest

from motionkit.aist_names import music_id_of, music_tempo, parse_sequence_name


def test_sequence_name_fields_as_a_dict():
    assert parse_sequence_name("gBR_sBM_cAll_d04_mBR0_ch01").as_dict() == {
        "genre": "gBR", "situation": "sBM", "camera": "cAll", "dancer": "d04", "music_id": "mBR0",
        "choreography": "ch01"}


@pytest.mark.parametrize("value", [None, 5, 4.0, b"gBR_sBM_cAll_d04_mBR0_ch01", ["mBR0"]])
def test_names_that_are_not_strings_have_no_fields_and_no_tempo(value):
    assert parse_sequence_name(value) is None
    assert music_tempo(value) is None


@pytest.mark.parametrize(("name", "music_id"), [
    ("C:\\aist\\motions\\gBR_sBM_cAll_d04_mBR0_ch01.pkl", "mBR0"),   # a Windows path
    ("pred\\MgHO_sBM_cAll_d20_mHO3_ch04.npy", "mHO3"),
    ("a/b\\c/gJB_sBM_cAll_d08_mJB2_ch03.tar.gz", "mJB2"),
    ("a.b/gJB_sBM_cAll_d08_mJB2_ch03", "mJB2"),                      # a dot in a folder name
    ("mPO1.wav", "mPO1"),
    ("dir\\mPO1.beats.npy", "mPO1"),
])
def test_music_id_of_paths(name, music_id):
    assert music_id_of(name) == music_id
