"""AIST++ naming: one parser and one tempo rule, checked against the published AIST tempo table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.aist_names import (
    CROSSMODAL_TESTVAL_MUSIC,
    aist_music_tempo,
    crossmodal_split,
    music_id_of,
    music_tempo,
    parse_sequence_name,
    sequence_name_in,
)


@pytest.fixture(scope="module")
def published_tempo(test_data_dir):
    return json.loads((test_data_dir / "aist_tempo" / "music_id_tempo.json").read_text())


def test_tempo_of_every_aist_piece_matches_the_published_table(published_tempo):
    assert len(published_tempo) == 60
    for music_id, bpm in published_tempo.items():
        assert music_tempo(music_id) == bpm, music_id
        assert aist_music_tempo(f"gBR_sBM_cAll_d04_{music_id}_ch01") == bpm


def test_ids_outside_the_table_have_no_tempo(published_tempo):
    # Every syntactically possible id m + 2 capitals + digit that is not in the table.
    letters = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
    outside = [f"m{a}{b}{d}" for a in letters for b in letters for d in range(10)]
    outside = [music_id for music_id in outside if music_id not in published_tempo]
    assert all(music_tempo(music_id) is None for music_id in outside)
    with pytest.raises(ParameterError, match="digits 0-5"):
        aist_music_tempo("mBR9")  # mint's formula would extrapolate 170 BPM; no such piece


@pytest.mark.parametrize("name", [
    "gBR_sBM_cAll_d04_mBR0_ch01\n",  # trailing newline ($ would accept it)
    "gBR_sBM_cAll_d04_mBR\u0660_ch01",  # Arabic-Indic digit zero (\d would accept it)
    "xgBR_sBM_cAll_d04_mBR0_ch01",  # glued to another word
    "gBR_sBM_cAll_d04_mBR0_ch01x",
    "take_01_dancer_02_main_v2",  # a FACT-protocol take: 5th field 'main'
    "Mtake_01",
    "sample_000",
])
def test_parser_refuses_names_that_only_look_like_aist(name):
    assert parse_sequence_name(name) is None
    assert music_id_of(name) is None
    assert sequence_name_in(name) is None


@pytest.mark.parametrize("stem, sequence, music_id", [
    # EDGE: test_{name}, and {epoch}_{k}_{name}_slice{i} of its sliced test wavs
    ("test_gBR_sBM_cAll_d04_mBR0_ch02", "gBR_sBM_cAll_d04_mBR0_ch02", "mBR0"),
    ("2000_3_gHO_sBM_cAll_d20_mHO5_ch02_slice4.pkl", "gHO_sBM_cAll_d20_mHO5_ch02", "mHO5"),
    # FACT: {name}_{music}: the music it was generated for, also when it is another piece
    ("gJB_sBM_cAll_d08_mJB5_ch02_mJB5", "gJB_sBM_cAll_d08_mJB5_ch02", "mJB5"),
    ("gJB_sBM_cAll_d08_mJB5_ch02_mPO1", "gJB_sBM_cAll_d08_mJB5_ch02", "mPO1"),
    # Bailando: {name}.pkl saved by np.save -> {name}.pkl.npy; its json names
    ("ep000500/gKR_sBM_cAll_d28_mKR2_ch02.pkl.npy", "gKR_sBM_cAll_d28_mKR2_ch02", "mKR2"),
    ("gKR_sBM_cAll_d28_mKR2_ch02.json", "gKR_sBM_cAll_d28_mKR2_ch02", "mKR2"),
    # mcm sample --name N --num-samples K: {name}_{k:03d}; mirrored copies and slices
    ("gPO_sBM_cAll_d02_mPO2_ch02_000", "gPO_sBM_cAll_d02_mPO2_ch02", "mPO2"),
    ("MgPO_sFM_cAll_d02_mPO2_ch12_slice3", "gPO_sFM_cAll_d02_mPO2_ch12", "mPO2"),
    ("gBR_sBM_cAll_d04_mBR0_ch01_extra", "gBR_sBM_cAll_d04_mBR0_ch01", "mBR0"),
    # a music id with a suffix (no sequence name)
    ("mLO2_001", None, "mLO2"),
    ("gBR_sBM_cAll_d04_mBR9_ch01_000", "gBR_sBM_cAll_d04_mBR9_ch01", None),  # no piece mBR9
])
def test_one_music_rule_for_every_naming_style(stem, sequence, music_id):
    assert sequence_name_in(stem) == sequence
    assert music_id_of(stem) == music_id


def test_crossmodal_rule():
    """The generator rule of the released lists (split_setting.py); the full check against the lists
    is in docs/converters.md (run here on Stanford-TML/EDGE's copy: 980/980 train, 20/20 test)."""
    assert len(CROSSMODAL_TESTVAL_MUSIC) == 10
    assert {music_id[1:3] for music_id in CROSSMODAL_TESTVAL_MUSIC} == {g[1:] for g in
                                                                        ("gBR", "gPO", "gLO", "gMH", "gLH",
                                                                         "gHO", "gWA", "gKR", "gJS", "gJB")}
    assert crossmodal_split("gBR_sBM_cAll_d04_mBR0_ch02") == "test"
    assert crossmodal_split("gBR_sBM_cAll_d04_mBR0_ch01") == "val"
    assert crossmodal_split("gBR_sBM_cAll_d04_mBR0_ch03") is None  # a test piece, other choreography
    assert crossmodal_split("gBR_sFM_cAll_d04_mBR0_ch02") is None  # advanced dance on a test piece
    assert crossmodal_split("gBR_sBM_cAll_d04_mBR2_ch02") is None  # held-out choreography, train piece
    assert crossmodal_split("gBR_sBM_cAll_d04_mBR2_ch08") == "train"
    assert crossmodal_split("gBR_sFM_cAll_d04_mBR2_ch02") == "train"  # advanced: ch02 is its own routine
    assert crossmodal_split("take_01_dancer_02_main_v2") is None


def test_parser_fields():
    fields = parse_sequence_name("gHO_sFM_c01_d20_mHO5_ch13")
    assert (fields.genre, fields.situation, fields.camera, fields.dancer, fields.music_id, fields.choreography) == (
        "gHO", "sFM", "c01", "d20", "mHO5", "ch13")
    assert music_id_of("preds/gHO_sFM_c01_d20_mHO5_ch13.npy") == "mHO5"
    assert music_id_of("mJB3.wav") == "mJB3"


def test_fact_prediction_without_a_music_id_does_not_stop_the_evaluation(tmp_path):
    """A FACT-style name whose 5th field is 'main' once passed a loose parser and then broke a strict one."""
    pytest.importorskip("librosa")
    from scipy.io import wavfile

    from motionkit.audio import music_beats
    from motionkit.evaluation.dance import evaluate_dance, load_prediction
    from motionkit.features import kinematic_beats
    from motionkit.metrics import beat_align_score
    from motionkit.synthetic import click_track, synthesize_dance
    from motionkit.body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, smpl_joints

    name = "take_01_dancer_02_main_v2"
    pred, music = tmp_path / "pred", tmp_path / "music"
    pred.mkdir()
    music.mkdir()
    dance = synthesize_dance(600, bpm=100, seed=4)
    joints = smpl_joints(dance["smpl_poses"].astype(np.float64),
                         translation=dance["smpl_trans"] / dance["smpl_scaling"][0],
                         rest_joints=SMPL_MALE_REST_JOINTS, parents=SMPL_PARENTS_24)
    np.save(pred / f"{name}.npy", joints.astype(np.float32))
    wavfile.write(music / f"{name}.wav", 22050, (click_track(11.0, bpm=100, sample_rate=22050) * 32767).astype(np.int16))
    result = evaluate_dance(pred, music_dir=music, metrics=["bas"], protocol="fact", fps=60)
    joints_60 = load_prediction(pred / f"{name}.npy", fps=60)[0]
    rate, audio = wavfile.read(music / f"{name}.wav")
    beats = music_beats(audio.astype(np.float32) / 32768, sr=rate, variant="fact", start_bpm=None)
    beats = beats[(beats >= 120) & (beats < len(joints_60))]
    motion = kinematic_beats(joints_60, variant="fact")
    expected = beat_align_score(beats, motion[motion >= 120], sigma=3, variant="fact")
    assert result["per_sequence"][0]["bas"] == pytest.approx(expected, abs=1e-12)
    assert np.isfinite(expected)
