"""Beat alignment score (BAS) between music beats and motion beats.

Two published, incompatible definitions; the variant must be reported with the
number (a clip that moves on every half beat scores ~0.95 with one and ~0.5
with the other):

- ``variant="bailando"`` (Bailando ``utils/beat_align_score.py::BA``; the "BAS"
  column of most AIST++ tables): for every **music** beat, the distance to the
  nearest motion beat, ``mean(exp(-d^2 / (2 sigma^2)))``.
- ``variant="fact"`` (FACT / mint ``tools/calculate_beat_scores.py``, the
  "BeatAlign" of the FACT paper): for every **motion** beat, the distance to the
  nearest music beat.

Distances and ``sigma`` are in frames (3 frames at 60 FPS = 50 ms in both).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_choice

__all__ = ["beat_align_score", "beat_alignment_pairs", "BAS_VARIANTS"]

BAS_VARIANTS = ("bailando", "fact")


def _beat_frames(beats, name: str) -> np.ndarray:
    try:
        array = np.asarray(beats)
    except (ValueError, TypeError) as error:  # ragged nested lists
        raise ParameterError(f"{name} must be a 1-d array of beat frame indices ({error})") from None
    if array.dtype == bool:
        # A one-hot beat track (one flag per frame), as the references store them.
        if array.ndim != 1:
            raise ParameterError(f"{name} as a one-hot track must be 1-d, got shape {array.shape}")
        return np.flatnonzero(array).astype(np.float64)
    if array.dtype.kind not in "iuf":
        # Strings, objects, dates and complex numbers are not frame indices (say so, not "shape").
        raise ParameterError(
            f"{name} must hold real frame indices (ints or fractional frames), got dtype {array.dtype}"
        )
    if array.ndim != 1:
        raise ParameterError(f"{name} must be a 1-d array of beat frame indices, got shape {array.shape}")
    array = array.astype(np.float64)
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"{name} contains NaN or inf")
    if np.any(array < 0):
        raise ParameterError(
            f"{name} contains negative frame indices (first: {array[array < 0][0]:g}); beats are frames >= 0"
        )
    return array


def _queries_and_targets(music_beats, motion_beats, sigma, variant: str) -> tuple:
    """Validated ``(queries, targets, sigma)``: the beats a variant averages over, and the other set."""
    valid_choice(variant, BAS_VARIANTS, name="variant")
    try:
        sigma = float(sigma)
    except (TypeError, ValueError):
        raise ParameterError(f"sigma must be a positive number of frames, got {sigma!r}") from None
    if not np.isfinite(sigma) or sigma <= 0:
        raise ParameterError(f"sigma must be a positive number of frames, got {sigma!r}")
    music = _beat_frames(music_beats, "music_beats")
    motion = _beat_frames(motion_beats, "motion_beats")
    queries, targets = (music, motion) if variant == "bailando" else (motion, music)
    return queries, targets, sigma


def beat_align_score(music_beats, motion_beats, *, sigma: float = 3, variant: str = "bailando") -> float:
    """Beat alignment score of one clip.

    Parameters
    ----------
    music_beats : array_like
        Music beat positions in motion frames (ints, or fractional frames), or
        a boolean one-hot track.  Restrict them to the scored frames first
        (Bailando truncates them to the length of the speed curve, ``T - 1``).
    motion_beats : array_like
        Motion beats in the same frame units
        (:func:`motionkit.features.kinematic_beats`), or a one-hot track.
    sigma : float
        Gaussian width in frames (3 at 60 FPS in every reference).
    variant : {"bailando", "fact"}
        ``"bailando"``: mean over music beats; ``"fact"``: mean over motion beats.

    Returns
    -------
    float
        Score in ``[0, 1]``.  When the set that is averaged over is empty:
        ``"fact"`` returns 0.0 (as its reference does); ``"bailando"`` returns NaN
        with a warning (its reference divides by zero).  When the other set is
        empty every distance is infinite and the score is 0.0 (Bailando's
        reference crashes there).

    Raises
    ------
    motionkit.ParameterError
        If an input is not 1-d numeric / boolean, or ``sigma`` is not positive.
    """
    queries, targets, sigma = _queries_and_targets(music_beats, motion_beats, sigma, variant)
    if queries.size == 0:
        if variant == "fact":
            return 0.0
        warnings.warn(
            "no music beats: the Bailando beat alignment score is undefined (NaN)", RuntimeWarning, stacklevel=2
        )
        return float("nan")
    if targets.size == 0:
        return 0.0
    return float(np.mean(_matched_scores(queries, targets, sigma)[2]))


def _matched_scores(queries: np.ndarray, targets: np.ndarray, sigma: float):
    ordered = np.sort(targets)
    right = np.clip(np.searchsorted(ordered, queries), 0, ordered.size - 1)
    left = np.clip(right - 1, 0, ordered.size - 1)
    # Ties go to the earlier target, as np.minimum of the two distances would score them.
    left_is_nearer = np.abs(queries - ordered[left]) <= np.abs(queries - ordered[right])
    nearest = np.where(left_is_nearer, ordered[left], ordered[right])
    with np.errstate(over="ignore", under="ignore"):  # huge distances / sigma: exp underflows to 0, as it should
        return queries, nearest, np.exp(-((queries - nearest) ** 2) / (2.0 * sigma**2))


def beat_alignment_pairs(music_beats, motion_beats, *, sigma: float = 3, variant: str = "bailando"):
    """The matched beat pairs that :func:`beat_align_score` averages (for plots).

    Parameters are those of :func:`beat_align_score`.

    Returns
    -------
    queries, nearest, scores : np.ndarray, shape (N,)
        Each averaged beat (music beats for ``"bailando"``, motion beats for
        ``"fact"``), its nearest beat of the other set (frames) and its Gaussian
        score ``exp(-d^2 / (2 sigma^2))``; ``beat_align_score`` is
        ``scores.mean()``.  Empty arrays when either set is empty.
    """
    queries, targets, sigma = _queries_and_targets(music_beats, motion_beats, sigma, variant)
    if queries.size == 0 or targets.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    return _matched_scores(queries, targets, sigma)
