"""AIST++ naming: one parser and one tempo rule, checked against the published AIST tempo table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.aist_names import aist_music_tempo, music_id_of, music_tempo, parse_sequence_name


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
    "xgBR_sBM_cAll_d04_mBR0_ch01",
    "gBR_sBM_cAll_d04_mBR0_ch01_extra",
])
def test_parser_refuses_names_that_only_look_like_aist(name):
    assert parse_sequence_name(name) is None
    assert music_id_of(name) is None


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
