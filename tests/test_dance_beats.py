"""Kinematic beats, music beats and the beat alignment score (Bailando and FACT variants)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import aist_music_tempo, kinematic_beats, music_beats
from motionkit.synthetic import burst_track
from motionkit.metrics import beat_align_score

CLIPS = ["motion0", "motion1", "motion2", "bounce"]


@pytest.fixture(scope="module")
def ref(test_data_dir):
    data = dict(np.load(test_data_dir / "dance" / "beats.npz"))
    features = np.load(test_data_dir / "dance" / "features.npz")
    for clip in ["motion0", "motion1", "motion2"]:
        data[clip] = features[clip]
    return data


# The generator of the stored beat references (kept under this name: other tests import it from here).
click_track = burst_track


@pytest.mark.parametrize("clip", CLIPS)
def test_kinematic_beats_match_both_references(ref, clip):
    np.testing.assert_array_equal(kinematic_beats(ref[clip]), ref[f"{clip}_beats_bailando"])
    np.testing.assert_array_equal(kinematic_beats(ref[clip], variant="fact"), ref[f"{clip}_beats_fact"])


@pytest.mark.parametrize("clip", CLIPS)
def test_bas_matches_both_references(ref, clip):
    joints, music = ref[clip], ref[f"{clip}_music_beats"]
    # Bailando truncates the music beats to the length of the speed curve (T - 1).
    bailando = beat_align_score(music[music < len(joints) - 1], kinematic_beats(joints), variant="bailando")
    assert bailando == pytest.approx(float(ref[f"{clip}_bas_bailando"]), abs=1e-12)
    # FACT computes in float32.
    fact = beat_align_score(music, kinematic_beats(joints, variant="fact"), variant="fact")
    assert fact == pytest.approx(float(ref[f"{clip}_bas_fact"]), rel=1e-6)


def test_bas_accepts_one_hot_tracks():
    music = np.zeros(100, dtype=bool)
    music[[10, 40, 70]] = True
    motion = np.zeros(100, dtype=bool)
    motion[[12, 40]] = True
    expected = (np.exp(-4 / 18) + 1 + np.exp(-900 / 18)) / 3
    assert beat_align_score(music, motion) == pytest.approx(expected)
    assert beat_align_score(music, motion, variant="fact") == pytest.approx((np.exp(-4 / 18) + 1) / 2)


def stepping_motion(beats, n_frames, *, shift=0.0, seed=0):
    """24 joints walking forward, stopping (speed 0) at frames ``beats + shift``, one beat apart.

    The stops sit a quarter frame after the beat so that the two displacements
    around a stop are not exactly equal (a tie is not a strict minimum).
    """
    rng = np.random.default_rng(seed)
    period = float(np.mean(np.diff(beats)))
    phase = (np.arange(n_frames) - beats[0] - shift - 0.25) / period
    # x(t) = t - sin(2 pi t)/(2 pi): speed 1 - cos(2 pi t) vanishes once per beat.
    forward = 0.3 * (phase - np.sin(2 * np.pi * phase) / (2 * np.pi))
    rest = rng.uniform(-0.5, 0.5, size=(24, 3)) + np.array([0.0, 1.0, 0.0])
    joints = rest[None] + np.zeros((n_frames, 1, 3))
    joints[..., 0] += forward[:, None]
    return joints


@pytest.mark.parametrize("variant", ["bailando", "fact"])
def test_moving_on_the_beat_beats_moving_half_a_beat_off(variant):
    beats = np.arange(20, 600, 30)  # 120 BPM at 60 FPS
    on_beat = stepping_motion(beats, 600)
    off_beat = stepping_motion(beats, 600, shift=15.0)
    scores = [
        beat_align_score(beats[beats < 599], kinematic_beats(m, variant=variant), variant=variant)
        for m in (on_beat, off_beat)
    ]
    assert scores[0] > 0.9 > 0.1 > scores[1]


def test_bailando_and_fact_disagree_on_half_beat_motion():
    # Speed minima twice per beat: every music beat has a motion beat (Bailando ~1)
    # but half of the motion beats fall between music beats (FACT ~0.5).
    beats = np.arange(20, 600, 30)
    phase = (np.arange(600) - 20.25) / 30.0
    joints = np.zeros((600, 24, 3))
    joints[..., 0] += 0.2 * np.cos(2 * np.pi * phase)[:, None]
    music = beats[beats < 599]
    bailando = beat_align_score(music, kinematic_beats(joints), variant="bailando")
    fact = beat_align_score(music, kinematic_beats(joints, variant="fact", order=5), variant="fact")
    assert bailando > 0.9 and 0.4 < fact < 0.6


def test_bas_empty_sets():
    assert beat_align_score([], [10, 20], variant="fact") == 0.0
    assert beat_align_score([10, 20], [], variant="bailando") == 0.0
    with pytest.warns(RuntimeWarning):
        assert np.isnan(beat_align_score([], [10], variant="bailando"))


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: beat_align_score([1, 2], [1], variant="edge"), "variant must be one of"),
        (lambda: beat_align_score([1, 2], [1], sigma=0), "sigma must be a positive number"),
        (lambda: beat_align_score(np.zeros((2, 2)), [1]), r"1-d array .* got shape \(2, 2\)"),
        (lambda: kinematic_beats(np.zeros((10, 24, 3)), variant="x"), "variant must be one of"),
        (lambda: kinematic_beats(np.zeros((10, 24, 3)), order=0), "order must be an integer >= 1, got 0"),
        (lambda: kinematic_beats(np.zeros((10, 24, 3)), order=True), "order must be an integer >= 1, got True"),
        (lambda: music_beats(np.zeros((2, 1000)), sr=30720), r"mono signal .* got shape \(2, 1000\)"),
        (lambda: aist_music_tempo("gBR_sBM_cAll_d04_xx_ch01"), "cannot find an AIST\\+\\+ music id"),
    ],
)
def test_bad_input_raises_parameter_error(call, message):
    with pytest.raises(ParameterError, match=message):
        call()


def test_aist_music_tempo_from_names(test_data_dir):
    # Expected values from the published AIST tempo table (tests/data/aist_tempo), not from the rule.
    import json

    table = json.loads((test_data_dir / "aist_tempo" / "music_id_tempo.json").read_text())
    assert aist_music_tempo("mBR0") == table["mBR0"]
    assert aist_music_tempo("gBR_sBM_cAll_d04_mBR5_ch01") == table["mBR5"]
    assert aist_music_tempo("mHO3.wav") == table["mHO3"]


@pytest.mark.parametrize("seed, bpm", [(0, 100.0), (1, 132.0)])
def test_music_beats_match_reference_recipes(ref, seed, bpm):
    pytest.importorskip("librosa")
    audio = click_track(seed=seed, bpm=bpm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bailando = music_beats(audio, sr=30720, fps=60)
        fact = music_beats(audio, sr=30720, fps=60, variant="fact", start_bpm=bpm)
    np.testing.assert_array_equal(bailando, ref[f"audio{seed}_beats_bailando"])
    np.testing.assert_array_equal(fact, ref[f"audio{seed}_beats_fact_start{int(bpm)}"])
    # The click onsets are at 0.25 s + k * 60 / bpm; beats land within two frames of them.
    onsets = (0.25 + np.arange(0, 8.0 - 0.35, 60.0 / bpm)) * 60
    assert np.min(np.abs(bailando[:, None] - onsets[None]), axis=1).max() <= 2


def test_music_beats_resamples_other_rates(ref):
    pytest.importorskip("librosa")
    audio = click_track(seed=0, bpm=100.0, sr=22050)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        beats = music_beats(audio, sr=22050, fps=60)
    expected = ref["audio0_beats_bailando"]
    assert len(beats) == len(expected) and np.max(np.abs(beats - expected)) <= 1
