"""Kinematic (motion) beats and music beats, the two inputs of the beat alignment score.

Both are returned as frame indices at the motion frame rate (60 FPS in every
AIST++ protocol), so that :func:`motionkit.metrics.beat_align_score` compares
them in frames.

Variants (see ``docs/dance_metrics.md``):

- ``"bailando"`` (Bailando ``utils/beat_align_score.py`` and the data it reads):
  motion beats are the strict local minima of the **mean** joint speed smoothed
  by a Gaussian of sigma = 5 frames; music beats are ``librosa.beat.beat_track``
  on the median-aggregated onset envelope of the HPSS percussive part, at
  ``sr = 512 * fps`` (hop 512, one onset frame per motion frame), default tempo
  prior.
- ``"fact"`` (FACT / mint ``tools/calculate_beat_scores.py`` and
  ``tools/preprocessing.py``): motion beats are minima over +-10 frames of the
  unsmoothed **summed** joint speed; music beats use the raw signal's onset
  envelope and a tempo prior from the AIST++ music name with tightness 100.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_fps
from .bounds import valid_motion
from .stillness import MIN_BEAT_SPEED_RANGE, curve_range_m_per_s

__all__ = ["kinematic_beats", "music_beats", "aist_music_tempo", "BEAT_VARIANTS"]

BEAT_VARIANTS = ("bailando", "fact")
#: Hop length (samples) of the reference onset envelopes: with ``sr = 512 * fps``
#: every onset frame is one motion frame.
HOP_LENGTH = 512
#: Largest accepted audio sample magnitude (int16-scaled floats are fine; 1e38 overflows the STFT).
MAX_AUDIO_AMPLITUDE = 1e6
#: AIST++ genres whose tempo prior is 80 + 10 * digit BPM (mHO: 110 + 5 * digit).
_TEN_BPM_GENRES = ("mBR", "mPO", "mLO", "mMH", "mLH", "mWA", "mKR", "mJS", "mJB")


def _strict_minima(signal: np.ndarray, order: int) -> np.ndarray:
    """Indices ``t`` with ``signal[t]`` strictly below every neighbour within ``order`` frames.

    Neighbour indices are clipped to the signal, so end points are never minima
    (the behaviour of ``scipy.signal.argrelextrema(..., np.less, order, mode="clip")``).
    """
    if signal.shape[0] < 3:
        return np.zeros(0, dtype=np.int64)
    padded = np.pad(signal, order, mode="edge")
    is_minimum = np.ones(signal.shape[0], dtype=bool)
    n = signal.shape[0]
    for shift in range(1, order + 1):
        is_minimum &= signal < padded[order + shift : order + shift + n]
        is_minimum &= signal < padded[order - shift : order - shift + n]
    return np.flatnonzero(is_minimum).astype(np.int64)


def kinematic_beats(
    joints,
    *,
    variant: str = "bailando",
    sigma: float | None = None,
    order: int | None = None,
    fps: float = 60,
    min_speed_range: float = MIN_BEAT_SPEED_RANGE,
) -> np.ndarray:
    """Motion beats: frames where the body's speed has a local minimum.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3)
        Joint positions (metres) at 60 FPS for the AIST++ protocols (resample
        20/30 FPS output first; the beat sigma of the score is in frames).
    variant : {"bailando", "fact"}
        ``"bailando"``: speed ``s[t] = mean_j |p[t+1, j] - p[t, j]|`` for
        ``t = 0..T-2``, smoothed by ``scipy.ndimage.gaussian_filter`` (mode
        "reflect", truncate 4), minima against the immediate neighbours.
        ``"fact"``: envelope ``e[t] = sum_j |p[t, j] - p[t-1, j]|`` with
        ``e[0] = 0`` for ``t = 0..T-1``, no smoothing, minima over +-10 frames.
    sigma : float, optional
        Gaussian sigma in frames (default 5 for "bailando", 0 = no smoothing
        for "fact").
    order : int, optional
        Half-width of the minimum test in frames (default 1 for "bailando",
        10 for "fact").
    fps : float
        Frame rate of ``joints``; only used to express the speed in m/s for
        ``min_speed_range``.
    min_speed_range : float
        No beats are returned when the speed curve (as a mean joint speed,
        after smoothing) varies by less than this many m/s: a frozen or
        near-frozen pose has no beats (:mod:`motionkit.features.stillness`;
        default 0.01 m/s, far below real dancing).  0 disables the check.

    Returns
    -------
    np.ndarray of int64
        Frame indices of the beats, increasing.  For "bailando" index ``t``
        refers to the speed between frames ``t`` and ``t + 1`` (no half-frame
        correction, as in the reference); for "fact" to frame ``t``.

    Raises
    ------
    motionkit.ParameterError
        If ``joints`` is not ``(T, J, 3)`` with ``T >= 2`` or an option is invalid.
    """
    if variant not in BEAT_VARIANTS:
        raise ParameterError(f"variant must be one of {BEAT_VARIANTS}, got {variant!r}")
    sigma = (5.0 if variant == "bailando" else 0.0) if sigma is None else float(sigma)
    order = (1 if variant == "bailando" else 10) if order is None else order
    if not np.isfinite(sigma) or sigma < 0:
        raise ParameterError(f"sigma must be a non-negative number of frames, got {sigma!r}")
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ParameterError(f"order must be a positive int, got {order!r}")
    try:
        min_speed_range = float(min_speed_range)
    except (TypeError, ValueError):
        raise ParameterError(f"min_speed_range must be a non-negative speed in m/s, got {min_speed_range!r}") from None
    if not (np.isfinite(min_speed_range) and min_speed_range >= 0):
        raise ParameterError(f"min_speed_range must be a non-negative speed in m/s, got {min_speed_range!r}")
    positions = valid_motion(joints, min_frames=2)  # float16 widened (scipy's filter refuses it), metres
    if variant == "bailando":
        # Same expression as the reference, so float32 input rounds identically.
        speed = np.mean(np.sqrt(np.sum((positions[1:] - positions[:-1]) ** 2, axis=2)), axis=1)
    else:
        velocity = np.zeros_like(positions, dtype=np.float32)
        velocity[1:] = positions[1:] - positions[:-1]
        speed = np.sum(np.linalg.norm(velocity, axis=2), axis=1)
    if sigma > 0:
        from scipy.ndimage import gaussian_filter

        speed = gaussian_filter(speed, sigma)
    divisor = 1 if variant == "bailando" else positions.shape[1]  # "fact" sums over joints
    if curve_range_m_per_s(speed, fps=valid_fps(fps), per_joint_divisor=divisor) < min_speed_range:
        return np.zeros(0, dtype=np.int64)
    return _strict_minima(speed, int(order))


def aist_music_tempo(name: str) -> float:
    """Tempo prior (BPM) that FACT derives from an AIST++ music id such as ``mBR0``.

    ``80 + 10 d`` for the mBR/mPO/mLO/mMH/mLH/mWA/mKR/mJS/mJB genres and
    ``110 + 5 d`` for mHO, where ``d`` is the id's digit.  Accepts a bare id or a
    sequence / file name that contains one as its 5th underscore field
    (``gBR_sBM_cAll_d04_mBR0_ch01``).
    """
    music_id = _music_id(name)
    genre, digit = music_id[:3], int(music_id[3])
    if genre == "mHO":
        return float(110 + 5 * digit)
    if genre in _TEN_BPM_GENRES:
        return float(80 + 10 * digit)
    raise ParameterError(f"unknown AIST++ music genre {genre!r} in {name!r}")


def _music_id(name: str) -> str:
    stem = str(name).rsplit("/", 1)[-1].split(".", 1)[0]
    fields = stem.split("_")
    candidates = [stem] + ([fields[4]] if len(fields) > 4 else [])
    for candidate in candidates:
        # isascii: str.isdigit() also accepts other scripts' digits ("mBR٠").
        if len(candidate) == 4 and candidate.startswith("m") and candidate.isascii() and candidate[3].isdigit():
            return candidate
    raise ParameterError(
        f"cannot find an AIST++ music id (like 'mBR0') in {name!r}; expected an id or a "
        "sequence name whose 5th underscore field is one"
    )


def music_beats(
    audio, *, sr: float, fps: float = 60, variant: str = "bailando", start_bpm: float | None = None
) -> np.ndarray:
    """Music beats of an audio signal, as frame indices at ``fps``.

    Parameters
    ----------
    audio : array_like, shape (n_samples,)
        Mono audio.
    sr : float
        Sample rate of ``audio`` (Hz).  The signal is resampled (librosa's
        default resampler) to ``512 * fps`` Hz, the rate at which the
        references load the music, unless it is already at that rate.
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
    if variant not in BEAT_VARIANTS:
        raise ParameterError(f"variant must be one of {BEAT_VARIANTS}, got {variant!r}")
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
    if signal.size and float(np.max(np.abs(signal))) > MAX_AUDIO_AMPLITUDE:  # the STFT would overflow float32
        raise ParameterError(
            f"audio samples reach {float(np.max(np.abs(signal))):.3g}; expected amplitudes within "
            f"+-{MAX_AUDIO_AMPLITUDE:g} (usually [-1, 1])"
        )
    import librosa

    target_sr = HOP_LENGTH * fps
    if abs(sr - target_sr) > 1e-6:
        signal = librosa.resample(signal, orig_sr=sr, target_sr=target_sr)
    if variant == "bailando":
        _, percussive = librosa.effects.hpss(signal)
        envelope = librosa.onset.onset_strength(y=percussive, sr=target_sr, aggregate=np.median)
        _, beats = librosa.beat.beat_track(onset_envelope=envelope, sr=target_sr)
    else:
        envelope = librosa.onset.onset_strength(y=signal, sr=target_sr)
        _, beats = librosa.beat.beat_track(
            onset_envelope=envelope,
            sr=target_sr,
            hop_length=HOP_LENGTH,
            start_bpm=120.0 if start_bpm is None else float(start_bpm),
            tightness=100,
        )
    return np.asarray(beats, dtype=np.int64)
