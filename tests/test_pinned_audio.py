"""music_beats against the references' own librosa calls, on audio where their arguments matter (issue 16).

The expectations are librosa called the way the reference code calls it (each test names the file), not
motionkit's code.  The inputs are built so that the value pinned moves when one argument of that call moves:

- seeded white noise has no beat, so the tracked beats rest on the tempo prior, the tracker's ``sr`` (the
  frame rate that turns the prior into frames) and the tightness; each test checks that its input separates
  the reference's argument from a nearby one (on librosa 0.11, the version motionkit is tested with);
- tone bursts just below the Nyquist frequency lie above the pass band of librosa's resampler (soxr HQ), so
  resampling removes them; whether the audio was resampled then decides which rhythm is tracked.
"""

from __future__ import annotations

import warnings

import librosa
import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.aist_names import aist_music_tempo
from motionkit.audio import music_beats

SR = 512 * 60  # the references' loading rate at 60 fps (hop 512)
#: librosa 0.11 is the version on which the inputs below were chosen to separate the argument values.
LIBROSA_0_11 = librosa.__version__.startswith("0.11.")


def _noise(seed: int, seconds: float) -> np.ndarray:
    return (0.1 * np.random.default_rng(seed).standard_normal(int(seconds * SR))).astype(np.float32)


def _fact_reference(audio: np.ndarray, sr: float, **beat_track) -> np.ndarray:
    """mint ``tools/preprocessing.py`` (``cache_audio_features``): onset strength of the loaded signal, then
    ``beat_track(onset_envelope=envelope, sr=SR, hop_length=512, start_bpm=..., tightness=100)``."""
    envelope = librosa.onset.onset_strength(y=audio, sr=sr)
    return librosa.beat.beat_track(onset_envelope=envelope, sr=sr, hop_length=512, **beat_track)[1]


# --- the tracker's arguments -------------------------------------------------------------------

def test_fact_beats_without_a_prior_use_librosas_default_120_bpm():
    audio = _noise(57, 4.0)
    # start_bpm left out: librosa's default (120), the default music_beats documents for "fact"
    expected = _fact_reference(audio, SR, tightness=100)
    np.testing.assert_array_equal(music_beats(audio, sr=SR, variant="fact"), expected)
    if LIBROSA_0_11:  # the input is one on which the prior's value matters
        assert not np.array_equal(expected, _fact_reference(audio, SR, start_bpm=121.0, tightness=100))


def test_fact_beats_track_with_facts_tightness_100():
    audio = _noise(59, 4.0)
    tempo = aist_music_tempo("mLH4")  # 120 BPM
    expected = _fact_reference(audio, SR, start_bpm=tempo, tightness=100)
    np.testing.assert_array_equal(music_beats(audio, sr=SR, variant="fact", start_bpm=tempo), expected)
    if LIBROSA_0_11:
        assert not np.array_equal(expected, _fact_reference(audio, SR, start_bpm=tempo, tightness=101))


def test_bailando_beats_track_at_the_loading_rate():
    # Bailando extractor.py: hpss(audio), onset_strength(percussive, aggregate=np.median, sr=sr),
    # beat_track(onset_envelope=onset_env, sr=sr) with sr = 30720, the rate _prepro_aistpp.py loads at.
    audio = _noise(3, 3.0)
    _, percussive = librosa.effects.hpss(audio)
    envelope = librosa.onset.onset_strength(y=percussive, aggregate=np.median, sr=SR)
    expected = librosa.beat.beat_track(onset_envelope=envelope, sr=SR)[1]
    np.testing.assert_array_equal(music_beats(audio, sr=SR, fps=60), expected)
    if LIBROSA_0_11:  # at librosa's default 22050 Hz the 120-BPM prior is another number of frames
        assert not np.array_equal(expected, librosa.beat.beat_track(onset_envelope=envelope)[1])


# --- resampling --------------------------------------------------------------------------------

FPS = 12.5  # KIT-ML's frame rate: audio at 512 * 12.5 = 6400 Hz


def _bursts_over_a_steady_tone(seconds: float = 8.0) -> np.ndarray:
    """Tone bursts at 0.4965 * 6400 Hz every 0.48 s (6 frames), over a steady 62.5 Hz tone whose amplitude
    swells by 5 % every 0.8 s (10 frames).  The bursts, 30 dB below the tone, dominate the onset envelope;
    resampling (soxr HQ: ~-70 dB there) drops them under the envelope's 80-dB floor, leaving the swells."""
    sr = 512 * FPS
    t = np.arange(int(seconds * sr)) / sr
    amplitude = np.full(t.size, 0.5)
    swell = int(0.2 * sr)
    for start in np.arange(0.4, seconds - 0.3, 0.8):
        i = int(start * sr)
        amplitude[i:i + swell] += 0.025 * np.hanning(swell)
    audio = amplitude * np.sin(2 * np.pi * 5 * FPS * t)
    length = int(0.1 * sr)
    burst = 0.015 * np.hanning(length) * np.sin(2 * np.pi * 0.4965 * np.arange(length))
    for start in np.arange(0.3, seconds - 0.2, 0.48):
        i = int(start * sr)
        audio[i:i + length] += burst
    return audio.astype(np.float32)


@pytest.mark.parametrize("offset", [2.0**-20, -(2.0**-20), 6.5e-7])
def test_audio_within_2_to_the_minus_20_hz_of_the_rate_is_used_as_it_is(offset):
    audio = _bursts_over_a_steady_tone()
    expected = _fact_reference(audio, 512 * FPS, start_bpm=120.0, tightness=100)
    beats = music_beats(audio, sr=512 * FPS + offset, fps=FPS, variant="fact", start_bpm=120.0)
    np.testing.assert_array_equal(beats, expected)
    assert np.median(np.diff(beats)) == 6  # the bursts' rhythm
    # soxr would not pass these bursts through: |ratio - 1| >= 2**-34 at 6400 Hz
    resampled = librosa.resample(audio, orig_sr=512 * FPS + offset, target_sr=512 * FPS)
    assert np.median(np.diff(_fact_reference(resampled, 512 * FPS, start_bpm=120.0, tightness=100))) == 10


@pytest.mark.parametrize("sr", [512 * FPS + 0.5, 512 * FPS - 1.5])
def test_audio_at_another_rate_is_resampled_as_librosa_load_does(sr):
    # The references load the music with librosa.load(path, sr=30720) (mint tools/preprocessing.py): librosa's
    # default resampler, soxr HQ, which removes the bursts above its pass band.
    audio = _bursts_over_a_steady_tone()
    expected = _fact_reference(librosa.resample(audio, orig_sr=sr, target_sr=512 * FPS), 512 * FPS,
                               start_bpm=120.0, tightness=100)
    beats = music_beats(audio, sr=sr, fps=FPS, variant="fact", start_bpm=120.0)
    np.testing.assert_array_equal(beats, expected)
    assert np.median(np.diff(beats)) == 10  # the swells' rhythm: the bursts are gone


# --- input checks ------------------------------------------------------------------------------

def test_signalling_nan_is_refused_without_a_warning():
    audio = np.zeros(2048)
    audio.view(np.uint64)[7] = 0x7FF0000000000001  # a signalling NaN: its float32 cast raises "invalid"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the cast's invalid-value flag is handled, not warned about
        with pytest.raises(ParameterError,
                           match=r"^audio contains NaN or inf samples \(or samples beyond the float32 range\)$"):
            music_beats(audio, sr=SR)


def test_librosa_refusals_are_reported_as_untrackable_audio():
    # librosa's tempo estimator autocorrelates 8 s of onset frames: below 1/8 frame per second that is no
    # frame at all, and librosa refuses (win_length)
    audio = _noise(0, 0.2)
    with pytest.raises(ParameterError, match=r"^cannot track beats in this audio \(.+\)$"):
        music_beats(audio, sr=512 * 0.1, fps=0.1, variant="fact")
