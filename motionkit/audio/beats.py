"""Music beats of an audio signal, as frame indices at the motion frame rate.

Variants (see ``docs/dance_metrics.md``):

- ``"bailando"`` (Bailando ``utils/beat_align_score.py`` and the data it reads):
  ``librosa.beat.beat_track`` on the median-aggregated onset envelope of the
  HPSS percussive part, at ``sr = 512 * fps`` (hop 512, one onset frame per
  motion frame), default tempo prior.
- ``"fact"`` (FACT / mint ``tools/preprocessing.py``): the raw signal's onset
  envelope and a tempo prior from the AIST++ music name
  (:func:`motionkit.aist_names.aist_music_tempo`) with tightness 100.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_choice, valid_fps
from .constants import HOP_LENGTH

#: Largest accepted audio sample magnitude (int16-scaled floats are fine; 1e38 overflows the STFT).
MAX_AUDIO_AMPLITUDE = 1e6

__all__ = ["music_beats", "BEAT_VARIANTS"]

BEAT_VARIANTS = ("bailando", "fact")


def music_beats(
    audio, *, sr: float, fps: float = 60, variant: Literal["bailando", "fact"] = "bailando", start_bpm: float | None = None
) -> np.ndarray:
    """Music beats of an audio signal, as frame indices at ``fps``.

    Parameters
    ----------
    audio : array_like, shape (n_samples,)
        Mono audio.
    sr : float
        Sample rate of ``audio`` (Hz).  The signal is resampled (librosa's
        default resampler) to ``512 * fps`` Hz, the rate at which the
        references load the music, unless it is already at that rate (within
        2**-20 Hz, about 1e-6 Hz).
    fps : float
        Motion frame rate; one onset frame (hop 512) per motion frame.
    variant : {"bailando", "fact"}
        ``"bailando"``: HPSS percussive part, median-aggregated onset strength,
        ``beat_track`` with librosa's defaults (start_bpm 120, tightness 100).
        ``"fact"``: onset strength of the raw signal (mean aggregation),
        ``beat_track(start_bpm=start_bpm, tightness=100)``.
    start_bpm : float, optional
        Tempo prior for ``"fact"`` (use :func:`aist_music_tempo` for AIST++
        music; default 120, librosa's default).  Ignored by ``"bailando"``.

    Returns
    -------
    np.ndarray of int64
        Beat frame indices at ``fps``.

    Notes
    -----
    Bailando loaded the wav files with essentia's ``MonoLoader`` (its own
    resampler); beats of resampled audio can differ from those by a frame.
    Beat tracking also drifts across librosa versions; motionkit is tested with
    librosa 0.11.  Importing librosa is deferred to this call.
    """
    valid_choice(variant, BEAT_VARIANTS, name="variant")
    sr = valid_fps(sr, name="sr")
    fps = valid_fps(fps)
    signal = np.asarray(audio)
    if signal.ndim != 1 or signal.shape[0] < HOP_LENGTH or not np.issubdtype(signal.dtype, np.number):
        raise ParameterError(
            f"audio must be a mono signal of shape (n_samples,) with at least {HOP_LENGTH} samples, "
            f"got shape {signal.shape}"
        )
    with np.errstate(over="ignore", invalid="ignore"):
        signal = np.ascontiguousarray(signal, dtype=np.float32)  # librosa works in float32
    if not np.all(np.isfinite(signal)):
        raise ParameterError("audio contains NaN or inf samples (or samples beyond the float32 range)")
    peak = float(np.max(np.abs(signal)))
    if peak > MAX_AUDIO_AMPLITUDE:  # the STFT would overflow float32
        raise ParameterError(
            f"audio samples reach {peak:.3g}; expected amplitudes within +-{MAX_AUDIO_AMPLITUDE:g} (usually [-1, 1])"
        )
    import librosa

    target_sr = HOP_LENGTH * fps
    try:
        beats = _track_beats(librosa, signal, sr, target_sr, variant, start_bpm)
    except librosa.util.exceptions.ParameterError as error:
        # e.g. HPSS of a few hundred near-constant samples gives NaN, which the STFT refuses.
        raise ParameterError(f"cannot track beats in this audio ({error})") from None
    return np.asarray(beats, dtype=np.int64)


def _track_beats(librosa, signal, sr, target_sr, variant, start_bpm):
    # Rates within 2**-20 Hz count as equal; a power of two, so the bound is exact near any audio rate.
    if abs(sr - target_sr) > 2.0**-20:
        signal = librosa.resample(signal, orig_sr=sr, target_sr=target_sr)
    if variant == "bailando":
        _, percussive = librosa.effects.hpss(signal)
        envelope = librosa.onset.onset_strength(y=percussive, sr=target_sr, aggregate=np.median)
        return librosa.beat.beat_track(onset_envelope=envelope, sr=target_sr)[1]
    envelope = librosa.onset.onset_strength(y=signal, sr=target_sr)
    return librosa.beat.beat_track(
        onset_envelope=envelope,
        sr=target_sr,
        hop_length=HOP_LENGTH,
        start_bpm=120.0 if start_bpm is None else float(start_bpm),
        tightness=100,
    )[1]
