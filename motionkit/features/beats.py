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

from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_choice, valid_fps, valid_int
from .bounds import valid_motion
from .stillness import MIN_BEAT_SPEED_RANGE, curve_range_m_per_s

# music_beats (motionkit.audio) and aist_music_tempo (motionkit.aist_names) are
# re-exported here: the dance metrics have always imported them from this module.
from ..aist_names import aist_music_tempo
from ..audio.beats import BEAT_VARIANTS, music_beats

__all__ = ["kinematic_beats", "kinematic_speed", "music_beats", "aist_music_tempo", "BEAT_VARIANTS"]


def kinematic_speed(positions: np.ndarray, *, variant: str = "bailando", sigma: float | None = None) -> np.ndarray:
    """The speed curve whose minima :func:`kinematic_beats` returns (validated ``(T, J, 3)`` input).

    ``"bailando"``: mean joint speed between frames (metres / frame), length
    ``T - 1``, smoothed by ``scipy.ndimage.gaussian_filter`` (``sigma`` default 5);
    ``"fact"``: summed joint speed with ``e[0] = 0``, length ``T``, unsmoothed by default.
    """
    sigma = (5.0 if variant == "bailando" else 0.0) if sigma is None else float(sigma)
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
    return speed


def kinematic_beats(
    joints,
    *,
    variant: Literal["bailando", "fact"] = "bailando",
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
    valid_choice(variant, BEAT_VARIANTS, name="variant")
    if sigma is not None:  # None: the variant's default, resolved by kinematic_speed
        sigma = float(sigma)
        if not np.isfinite(sigma) or sigma < 0:
            raise ParameterError(f"sigma must be a non-negative number of frames, got {sigma!r}")
    order = (1 if variant == "bailando" else 10) if order is None else order
    order = valid_int(order, name="order")
    try:
        min_speed_range = float(min_speed_range)
    except (TypeError, ValueError):
        raise ParameterError(f"min_speed_range must be a non-negative speed in m/s, got {min_speed_range!r}") from None
    if not (np.isfinite(min_speed_range) and min_speed_range >= 0):
        raise ParameterError(f"min_speed_range must be a non-negative speed in m/s, got {min_speed_range!r}")
    positions = valid_motion(joints, min_frames=2)  # float16 widened (scipy's filter refuses it), metres
    speed = kinematic_speed(positions, variant=variant, sigma=sigma)
    divisor = 1 if variant == "bailando" else positions.shape[1]  # "fact" sums over joints
    if curve_range_m_per_s(speed, fps=valid_fps(fps), per_joint_divisor=divisor) < min_speed_range:
        return np.zeros(0, dtype=np.int64)  # a (near-)frozen pose: its speed minima are noise, not beats
    from scipy.signal import argrelextrema

    # Strict minima against every neighbour within ``order`` frames; clipped
    # neighbours make the end points never minima (as the references' loops).
    return argrelextrema(speed, np.less, order=order, mode="clip")[0].astype(np.int64)


