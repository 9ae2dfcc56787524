"""Pins for the round-5 mutation survivors of ``motionkit.audio.onsets``.

Expected onsets come from ``librosa.onset.onset_detect`` called here directly with
the reference's arguments on a signal built here, expected audio from
``librosa.load`` called directly on a wav written here, refusals are the
validators' documented messages in full; none is computed by the function under
test.
"""

import re

import librosa
import numpy as np
import pytest
import soundfile

from motionkit import ParameterError
from motionkit.audio import load_speech, speech_onsets


def _refused(message, function, *args, **kwargs):
    with pytest.raises(ParameterError, match="^" + re.escape(message) + "$"):
        function(*args, **kwargs)


def _bursts(n_samples, sr=16000):
    """A 440 Hz tone switched on and off every 2000 samples (onsets librosa finds)."""
    t = np.arange(n_samples) / sr
    return (np.sin(2 * np.pi * 440 * t) * (np.arange(n_samples) % 4000 > 2000)).astype(np.float32)


def _reference(signal, hop_length=512, sr=16000):
    return librosa.onset.onset_detect(y=signal, sr=sr, hop_length=hop_length, units="time")


# ---- _valid_signal -----------------------------------------------------------------------------

def test_complex_bool_and_text_signals_are_refused():
    _refused("audio must be a real mono signal of shape (n_samples,), got complex128 (3,)",
             speech_onsets, np.array([0.0, 1j, 0.5]))
    _refused("audio must be a real mono signal of shape (n_samples,), got bool (3,)",
             speech_onsets, np.array([True, False, True]))
    _refused("audio must be a real mono signal of shape (n_samples,), got <U1 (2,)",
             speech_onsets, np.array(["a", "b"]))


def test_non_finite_and_beyond_float32_samples_are_refused_quietly():
    message = "audio contains NaN or inf samples (or samples beyond the float32 range)"
    _refused(message, speech_onsets, np.array([0.0, np.nan, 0.0]))
    # 1e39 is finite in float64 but overflows float32 (max 3.4e38): refused as non-finite after the
    # reference's float32 cast, and the cast's overflow is not an error under errstate(all="raise").
    with np.errstate(all="raise"):
        _refused(message, speech_onsets, np.array([0.0, 1e39, 0.0]))


def test_amplitude_limit_is_strict_at_an_exact_tie():
    # 1e6 is exact in float32: a signal reaching it is accepted, one float32 step above is refused.
    at_limit = np.zeros(100, dtype=np.float32)
    at_limit[10] = 1e6
    assert speech_onsets(at_limit).shape == (0,)
    above = at_limit.copy()
    above[10] = np.nextafter(np.float32(1e6), np.float32(np.inf))
    _refused("audio samples exceed +-1e+06 (usually [-1, 1])", speech_onsets, above)


# ---- speech_onsets -----------------------------------------------------------------------------

def test_sr_and_hop_length_refusals_name_them():
    _refused("sr must be a positive number, got 0", speech_onsets, np.zeros(1000), sr=0)
    _refused("hop_length must be an integer >= 1, got 0", speech_onsets, np.zeros(1000), hop_length=0)


def test_shorter_than_one_hop_is_an_empty_float64_array():
    onsets = speech_onsets(np.ones(511, dtype=np.float32))
    assert onsets.shape == (0,) and onsets.dtype == np.float64


@pytest.mark.filterwarnings("ignore:n_fft=2048 is too large")
def test_exactly_one_hop_is_detected():
    # hop 1200 at 16 kHz: the envelope's pad is 1 frame, so a 1200-sample signal (2 frames) with noise
    # in its second half has one onset, at frame 1 (0.075 s).
    signal = np.zeros(1200, dtype=np.float32)
    signal[600:] = np.random.default_rng(0).standard_normal(600).astype(np.float32) * 0.5
    expected = _reference(signal, hop_length=1200)
    assert expected.tolist() == [0.075]
    assert speech_onsets(signal, hop_length=1200).tolist() == expected.tolist()


def test_hop_length_reaches_librosa():
    signal = _bursts(16000)
    at_256, at_512 = _reference(signal, hop_length=256), _reference(signal, hop_length=512)
    assert at_256.tolist() != at_512.tolist()
    assert speech_onsets(signal, hop_length=256).tolist() == at_256.tolist()
    assert speech_onsets(signal).tolist() == at_512.tolist()


def test_onsets_of_silence_are_float64():
    # librosa 0.10 returns an int array when the envelope is all zero; the result is float64 always.
    onsets = speech_onsets(np.zeros(4096))
    assert onsets.shape == (0,) and onsets.dtype == np.float64
    assert speech_onsets(_bursts(8000)).dtype == np.float64


# ---- load_speech -------------------------------------------------------------------------------

def test_load_resamples_to_16k_and_mixes_to_mono(tmp_path):
    path = tmp_path / "stereo_8k.wav"
    left, right = _bursts(8000, sr=8000), 0.5 * _bursts(8000, sr=8000)
    soundfile.write(path, np.stack([left, right], axis=1), 8000)
    expected, expected_sr = librosa.load(path, sr=16000, mono=True)
    assert expected_sr == 16000 and expected.shape == (16000,)
    audio = load_speech(path)
    assert audio.shape == (16000,) and audio.dtype == np.float32
    assert np.array_equal(audio, expected)


def test_load_sr_refusal_names_sr(tmp_path):
    path = tmp_path / "tone.wav"
    soundfile.write(path, _bursts(800), 16000)
    _refused("sr must be a positive number, got 0", load_speech, path, sr=0)


def test_unreadable_audio_names_the_path_and_the_error_type(tmp_path):
    path = tmp_path / "bad.wav"
    path.write_bytes(b"not a wav file at all")
    with open(path, "rb") as handle, pytest.raises(Exception) as direct:
        librosa.load(handle, sr=16000, mono=True)
    prefix = f"{path}: cannot read audio ({type(direct.value).__name__}: "
    assert type(direct.value).__name__ != "NoneType"
    with pytest.raises(ParameterError, match="^" + re.escape(prefix) + r".*Format not recognised.*\)$"):
        load_speech(path)
