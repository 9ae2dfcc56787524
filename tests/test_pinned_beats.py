"""Kinematic and music beats: closed forms, scipy cross-checks and input checks (issue 16)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d
from scipy.signal import argrelextrema

from motionkit import ParameterError
from motionkit.features import aist_music_tempo, kinematic_beats, music_beats


def _one_joint_walk(steps) -> np.ndarray:
    """A single joint moving along x by the given per-frame steps (metres)."""
    x = np.concatenate([[0.0], np.cumsum(steps)])
    joints = np.zeros((len(x), 1, 3))
    joints[:, 0, 0] = x
    return joints


# --- music ids --------------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("name", "bpm"),
    [
        ("mBR0", 80.0),
        ("gBR_sBM_cAll_d04_mBR3_ch01", 110.0),
        ("mHO2", 120.0),  # House: 110 + 5 d
        ("/data/aist/music/mJB5.wav", 130.0),
        ("some/dir/mHO4.16k.wav", 130.0),
        ("gWA_sFM_cAll_d25_mWA1_ch04.pkl", 90.0),
    ],
)
def test_aist_music_tempo_from_ids_names_and_paths(name, bpm):
    assert aist_music_tempo(name) == bpm


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("gBR_sBM_cAll_d04", r"cannot find an AIST\+\+ music id.*'gBR_sBM_cAll_d04'.*like gBR_sBM_cAll_d04_mBR0_ch01$"),
        # Five fields are not an AIST++ sequence name (one strict naming rule, motionkit.aist_names).
        ("gHO_sBM_cAll_d19_mHO2", r"cannot find an AIST\+\+ music id.*'gHO_sBM_cAll_d19_mHO2'"),
        ("xBR5", r"cannot find an AIST\+\+ music id.*'xBR5'"),
        ("mXX3", r"cannot find an AIST\+\+ music id \(mBR0 \.\. mJB5, digits 0-5\) in 'mXX3'"),
        ("mBR9", r"cannot find an AIST\+\+ music id.*'mBR9'"),  # no ninth piece: no tempo
    ],
)
def test_aist_music_tempo_refuses_unknown_names(name, message):
    with pytest.raises(ParameterError, match=message):
        aist_music_tempo(name)


# --- kinematic beats ----------------------------------------------------------------------------

def test_minima_of_the_shortest_signals():
    # Speeds (1, 0, 1): one strict minimum in the middle (three values are enough).
    beats = kinematic_beats(_one_joint_walk([1.0, 0.0, 1.0]), sigma=0)
    np.testing.assert_array_equal(beats, [1])
    assert beats.dtype == np.int64
    # Two frames give one speed value: no minimum, an empty int64 array.
    empty = kinematic_beats(_one_joint_walk([1.0]))
    assert empty.shape == (0,) and empty.dtype == np.int64


def test_minima_are_strict_and_default_order_is_one():
    np.testing.assert_array_equal(kinematic_beats(_one_joint_walk([2, 1, 1, 2]), sigma=0), [])
    # Minima two frames apart are both found with the immediate-neighbour test.
    np.testing.assert_array_equal(kinematic_beats(_one_joint_walk([3, 1, 2, 0.5, 3]), sigma=0), [1, 3])
    np.testing.assert_array_equal(kinematic_beats(_one_joint_walk([3, 1, 2, 0.5, 3]), sigma=0, order=2), [3])


@pytest.mark.parametrize("sigma", [0.5, 2.0, None])
def test_bailando_beats_equal_scipy_pipeline(sigma, rng):
    # Mean joint speed, scipy's Gaussian filter, argrelextrema(np.less) with clipped ends.
    joints = np.cumsum(rng.normal(scale=0.02, size=(200, 5, 3)), axis=0)
    speed = np.linalg.norm(np.diff(joints, axis=0), axis=-1).mean(axis=1)
    smoothed = gaussian_filter1d(speed, 5.0 if sigma is None else sigma, mode="reflect", truncate=4.0)
    expected = argrelextrema(smoothed, np.less, order=1, mode="clip")[0]
    options = {} if sigma is None else {"sigma": sigma}
    np.testing.assert_array_equal(kinematic_beats(joints, **options), expected)


def test_fact_envelope_is_accumulated_in_float32():
    # Steps 1 and 1 + 1e-9 are equal in float32 (the reference's velocity buffer),
    # so frame 2 is not a strict minimum of the envelope (0, 2, 1, 1 + 1e-9, 3).
    joints = _one_joint_walk([2.0, 1.0, 1.0 + 1e-9, 3.0])
    np.testing.assert_array_equal(kinematic_beats(joints, variant="fact", order=1), [])
    np.testing.assert_array_equal(kinematic_beats(_one_joint_walk([2.0, 1.0, 1.5, 3.0]), variant="fact", order=1), [2])


@pytest.mark.parametrize(
    ("joints", "options", "message"),
    [
        (np.zeros((5, 1, 3)), {"variant": "edge"}, r"\bvariant\b.*'edge'"),
        (np.zeros((5, 1, 3)), {"sigma": -1.0}, r"\bsigma\b.*-1\.0"),
        (np.zeros((5, 1, 3)), {"sigma": float("inf")}, r"\bsigma\b.*inf"),
        (np.zeros((5, 1, 3)), {"order": 0}, r"\border\b.*\b0\b"),
        (np.zeros((5, 1, 3)), {"order": 2.5}, r"\border\b.*2\.5"),
        (np.zeros((5, 1, 3)), {"order": True}, r"\border\b.*True"),
        (np.zeros((1, 1, 3)), {}, r"frame"),
    ],
)
def test_kinematic_beats_bad_options(joints, options, message):
    with pytest.raises(ParameterError, match=message):
        kinematic_beats(joints, **options)


# --- music beats ------------------------------------------------------------------------------

def _click_track(sr: float, seconds: float = 8.0, period: float = 0.5, first: float = 0.25) -> np.ndarray:
    audio = np.zeros(int(sr * seconds), dtype=np.float32)
    click = np.hanning(64) * np.sin(2 * np.pi * 2000 * np.arange(64) / sr)
    for start in np.arange(first, seconds - 0.01, period):
        i = int(round(start * sr))
        audio[i : i + 64] += click.astype(np.float32)
    return audio


def _near_clicks(beats, fps: float, period: float = 0.5, first: float = 0.25) -> float:
    """Fraction of beats within 2 frames of a click."""
    clicks = (first + period * np.arange(40)) * fps
    return float(np.mean(np.min(np.abs(beats[:, None] - clicks[None]), axis=1) <= 2.0))


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["bailando", "fact"])
@pytest.mark.parametrize(("sr", "fps"), [(512 * 60, None), (22050, None), (512 * 30, 30)])
def test_music_beats_of_a_click_track_sit_on_the_clicks(variant, sr, fps):
    options = {"variant": variant}
    if fps is not None:
        options["fps"] = fps
    if variant == "fact":
        options["start_bpm"] = 120.0
    beats = music_beats(_click_track(sr), sr=sr, **options)
    assert beats.dtype == np.int64
    assert len(beats) >= 10
    assert _near_clicks(beats, fps or 60) >= 0.9


@pytest.mark.parametrize(
    ("audio", "options", "message"),
    [
        (np.zeros(1024), {"sr": 0}, r"\bsr\b.*\b0\b"),
        (np.zeros(1024), {"sr": 30720, "variant": "edge"}, r"\bvariant\b.*'edge'"),
        (np.zeros(100), {"sr": 30720}, r"at least 512 samples, got shape \(100,\)"),
        (np.zeros((600, 2)), {"sr": 30720}, r"mono signal.*\(600, 2\)"),
        (np.array(["a"] * 600), {"sr": 30720}, r"mono signal"),
        (np.full(1024, np.nan), {"sr": 30720}, r"^audio contains NaN or inf samples \(or samples beyond the float32 range\)$"),
    ],
)
def test_music_beats_bad_input(audio, options, message):
    with pytest.raises(ParameterError, match=message):
        music_beats(audio, **options)


@pytest.mark.slow
def test_fact_music_beats_default_to_a_120_bpm_prior():
    audio = _click_track(512 * 60)
    np.testing.assert_array_equal(music_beats(audio, sr=512 * 60, variant="fact"),
                                  music_beats(audio, sr=512 * 60, variant="fact", start_bpm=120.0))


def test_music_beats_accepts_the_shortest_audio():
    assert music_beats(np.zeros(512, dtype=np.float32), sr=512 * 60).dtype == np.int64
