"""Speech onsets: the audio side of the co-speech beat consistency (BC).

EMAGE / BEAT2 (PantoMatrix ``emage_evaltools/mertic.py``, ``BC.load_audio``):
the wav is loaded at 16 kHz (``librosa.load(path, sr=16000)``, librosa's
default resampler), cut to the scored samples, and its onsets are
``librosa.onset.onset_detect(y, sr=16000, hop_length=512, units="time")`` in
seconds from the start of the cut.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_fps, valid_int
from .beats import MAX_AUDIO_AMPLITUDE
from .constants import HOP_LENGTH

__all__ = ["SPEECH_SR", "speech_onsets", "load_speech"]

#: Sample rate of BEAT2's ``wave16k/`` and of the reference's onset detection (Hz).
SPEECH_SR = 16000


def _valid_signal(audio) -> np.ndarray:
    signal = np.asarray(audio)
    if signal.ndim != 1 or not np.issubdtype(signal.dtype, np.number) or np.iscomplexobj(signal):
        raise ParameterError(f"audio must be a real mono signal of shape (n_samples,), got {signal.dtype} "
                             f"{signal.shape}")
    with np.errstate(over="ignore", invalid="ignore"):
        signal = np.ascontiguousarray(signal, dtype=np.float32)  # the reference casts to float32
    if not np.all(np.isfinite(signal)):
        raise ParameterError("audio contains NaN or inf samples (or samples beyond the float32 range)")
    if signal.size and float(np.max(np.abs(signal))) > MAX_AUDIO_AMPLITUDE:
        raise ParameterError(f"audio samples exceed +-{MAX_AUDIO_AMPLITUDE:g} (usually [-1, 1])")
    return signal


def speech_onsets(audio, *, sr: float = SPEECH_SR, hop_length: int = HOP_LENGTH) -> np.ndarray:
    """Onset times of a speech signal, in seconds from its first sample.

    Parameters
    ----------
    audio : array_like, shape (n_samples,)
        Mono audio (cast to float32, as the reference does).
    sr : float
        Its sample rate (16 kHz in the protocol).
    hop_length : int
        Hop of the onset envelope (512 samples = 32 ms at 16 kHz).

    Returns
    -------
    np.ndarray, shape (n_onsets,), float64
        ``librosa.onset.onset_detect(..., units="time")``; empty for silence or
        a signal shorter than one hop.
    """
    signal = _valid_signal(audio)
    sr = valid_fps(sr, name="sr")
    hop_length = valid_int(hop_length, name="hop_length")
    if signal.size < hop_length:
        return np.zeros(0)
    import librosa

    onsets = librosa.onset.onset_detect(y=signal, sr=sr, hop_length=hop_length, units="time")
    return np.asarray(onsets, dtype=np.float64)


def load_speech(path, *, sr: float = SPEECH_SR) -> np.ndarray:
    """A wav file as mono float32 at ``sr`` Hz (``librosa.load(path, sr=sr)``: resampled when needed)."""
    import librosa

    from ..io import open_regular_file

    try:
        with open_regular_file(path) as handle:  # regular files only, size-limited
            audio, _ = librosa.load(handle, sr=valid_fps(sr, name="sr"), mono=True)
    except ParameterError:
        raise
    except Exception as error:  # librosa / soundfile raise many types for a bad file
        raise ParameterError(f"{path}: cannot read audio ({type(error).__name__}: {error})") from None
    return np.asarray(audio, dtype=np.float32)
