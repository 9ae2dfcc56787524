"""Co-speech beat consistency (BC): speech onsets against the motion beats of the upper body.

Reference: PantoMatrix ``emage_evaltools/mertic.py`` (EMAGE, CVPR 2024), class
``BC``; the BEAT (ECCV 2022) ``utils/metric.py::alignment`` is its older form.
Per clip:

1. joint velocities by central differences (one-sided at both ends), in
   units per second (``fps``);
2. per-joint speed divided by a per-joint scale: the dataset's mean speed
   (``mean_vel_smplxflame_30.npy``) or, without it, the largest speed of the
   clip (the reference warns and does this);
3. motion beats of each scored joint: local minima of its speed over the
   scored frames (``argrelextrema(speed, np.less, order=7)``), kept where the
   normalised speed exceeds 0.10;
4. per joint, for every speech onset the time to the nearest motion beat ``d``,
   ``mean(exp(-d^2 / (2 sigma^2)))`` with ``sigma = 0.3 s``; a joint without a
   motion beat scores 0 and still counts in the mean over the 13 upper-body
   joints ``[3, 6, 9, 12..21]``.

Quirks reproduced by default, each with the option that removes it
(``docs/cospeech_metrics.md``):

- the threshold of step 3 is looked up at the beat's frame index *within the
  scored range* in the *whole-clip* speed, i.e. ``start`` frames early
  (``fix_threshold_offset=True`` looks it up at the beat's own frame);
- a joint with no beat counts as 0 in the mean (``empty="skip"`` leaves it out);
- the score averages over the onsets (audio -> motion,
  ``direction="motion_to_audio"`` averages over the motion beats instead);
- central differences (``velocity="forward"``: BEAT 2022's forward differences).
"""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np
from scipy.signal import argrelextrema

from ..exceptions import ParameterError
from ..util import valid_choice, valid_finite, valid_fps, valid_int, valid_joints, valid_positive
from .validation import clip_list, real_array

__all__ = ["BC_UPPER_BODY", "motion_speed", "speech_motion_beats", "beat_consistency", "BC_SIGMA", "BC_ORDER",
           "BC_THRESHOLD"]

#: The upper-body joints BC scores: spine1..3, neck, collars, head, shoulders, elbows, wrists (SMPL-X ids).
BC_UPPER_BODY = (3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21)
#: Width of the Gaussian (seconds), extremum half-window (frames) and speed threshold of the reference.
BC_SIGMA, BC_ORDER, BC_THRESHOLD = 0.3, 7, 0.10
VELOCITIES = ("central", "forward")
DIRECTIONS = ("audio_to_motion", "motion_to_audio")
EMPTY_JOINTS = ("zero", "skip")


def motion_speed(positions, *, fps: float = 30.0, velocity: Literal["central", "forward"] = "central") -> np.ndarray:
    """Per-joint speed of a motion (units of ``positions`` per second).

    Parameters
    ----------
    positions : array_like, shape (T, J, 3)
    fps : float
    velocity : {"central", "forward"}
        ``"central"``: ``np.gradient`` (central differences, one-sided at the
        ends; T rows, the reference's).  ``"forward"``: ``x[t + 1] - x[t]``
        (T - 1 rows, BEAT 2022's), times ``fps``.

    Returns
    -------
    np.ndarray, shape (T, J) or (T - 1, J), float64
    """
    valid_choice(velocity, VELOCITIES, name="velocity")
    positions = valid_joints(positions, name="positions", min_frames=2).astype(np.float64)
    valid_finite(positions, "positions")
    fps = valid_fps(fps)
    if velocity == "central":
        velocities = np.gradient(positions, 1.0 / fps, axis=0)
    else:
        velocities = np.diff(positions, axis=0) * fps
    return np.linalg.norm(velocities, axis=2)


def _speed_scale(speed: np.ndarray, scale) -> np.ndarray:
    if scale is None:
        return np.asarray(speed.max())  # may be 0 for a motionless clip: NaN speeds, no beats
    scale = np.asarray(scale, dtype=np.float64)
    if scale.ndim == 1:
        if scale.shape[0] < speed.shape[1]:
            raise ParameterError(f"the mean speeds cover {scale.shape[0]} joints, the motion has {speed.shape[1]}")
        scale = scale[: speed.shape[1]]
    elif scale.ndim != 0:
        raise ParameterError(f"speed scale must be a number or one value per joint, got shape {scale.shape}")
    valid_finite(scale, "speed scale")
    if np.any(scale <= 0):
        raise ParameterError("speed scales must be > 0")
    return scale


def speech_motion_beats(positions, *, fps: float = 30.0, speed_scale=None, joints=BC_UPPER_BODY,
                        start: int = 0, stop: int | None = None, order: int = BC_ORDER,
                        threshold: float = BC_THRESHOLD, velocity: Literal["central", "forward"] = "central",
                        fix_threshold_offset: bool = False) -> list:
    """Motion beats of the scored joints: minima of their normalised speed within ``[start, stop)``.

    Parameters
    ----------
    positions : array_like, shape (T, J, 3)
        Joint positions (metres), ``J`` covering every index of ``joints``.
    fps : float
        Frame rate (30 for BEAT2).
    speed_scale : array_like of shape (J,) or float, optional
        The speeds are divided by it: the dataset's per-joint mean speed
        (``mean_vel_smplxflame_30.npy``, extra entries ignored).  ``None``:
        the largest speed of this clip, over all joints and frames (the
        reference's fallback without the file).
    joints : sequence of int
        Joints scored (default :data:`BC_UPPER_BODY`).
    start, stop : int
        Scored frames (the protocol skips 2 s at both ends: 60 and T - 60).
    order : int
        Half-width of the extremum window (``argrelextrema(order=7)``).
    threshold : float
        A minimum counts only where the normalised speed exceeds it.
    velocity : {"central", "forward"}
        See :func:`motion_speed`.
    fix_threshold_offset : bool
        ``False`` (reference): the threshold is checked at the beat's index
        *within the scored range*, i.e. ``start`` frames before the beat.
        ``True``: at the beat's own frame.

    Returns
    -------
    list of np.ndarray of int64
        One array per scored joint: beat frames counted from ``start``.
    """
    speed = motion_speed(positions, fps=fps, velocity=velocity)
    with np.errstate(invalid="ignore"):  # a motionless clip with speed_scale=None: 0 / 0, no beat (as the reference)
        normalised = speed / _speed_scale(speed, speed_scale)
    joints = [valid_int(joint, name="joint index", minimum=0) for joint in joints]
    if max(joints, default=0) >= speed.shape[1]:
        raise ParameterError(f"joint {max(joints)} is scored but the motion has {speed.shape[1]} joints")
    start = valid_int(start, name="start", minimum=0)
    stop = len(normalised) if stop is None else valid_int(stop, name="stop", minimum=0)
    order = valid_int(order, name="order")
    scored = normalised[start:stop][:, joints]
    frames, columns = argrelextrema(scored, np.less, order=order, axis=0)
    checked_at = frames + start if fix_threshold_offset else frames
    # The reference's ``j in np.where(vel > threshold)``: an index past the clip is never above it.
    inside = checked_at < len(normalised)
    above = np.zeros_like(inside)
    # int64 joints: ``np.asarray([])`` would be float and refuse to index when no joint is scored.
    above[inside] = normalised[checked_at[inside], np.asarray(joints, dtype=np.int64)[columns[inside]]] > threshold
    return [np.sort(frames[above & (columns == index)]).astype(np.int64) for index in range(len(joints))]


def _gaussian_hits(queries: np.ndarray, targets: np.ndarray, sigma: float) -> float:
    nearest = np.abs(queries[:, None] - targets[None, :]).min(axis=1)
    return float(np.mean(np.exp(-(nearest**2) / (2 * sigma**2))))


def beat_consistency(onsets, motion_beats, *, fps: float = 30.0, sigma: float = BC_SIGMA,
                     direction: Literal["audio_to_motion", "motion_to_audio"] = "audio_to_motion",
                     empty: Literal["zero", "skip"] = "zero") -> float:
    """BC of one clip: speech onsets against per-joint motion beats.

    Parameters
    ----------
    onsets : array_like, shape (N,)
        Speech onset times (seconds from the start of the scored audio).
    motion_beats : sequence of array_like
        Beat frames of each scored joint (:func:`speech_motion_beats`),
        counted from the start of the scored motion.
    fps : float
        Frame rate of the motion beats.
    sigma : float
        Gaussian width (seconds).
    direction : {"audio_to_motion", "motion_to_audio"}
        ``"audio_to_motion"`` (reference, ``GAHR(pose_beats, onsets)``): mean
        over the onsets of ``exp(-d^2 / 2 sigma^2)``, ``d`` the time to the
        nearest motion beat.  ``"motion_to_audio"``: mean over the motion beats,
        ``d`` the time to the nearest onset.
    empty : {"zero", "skip"}
        A joint without motion beats scores 0 and counts in the mean
        (``"zero"``, reference) or is left out (``"skip"``).

    Returns
    -------
    float
        In [0, 1]; NaN with a RuntimeWarning when nothing can be scored (no
        onsets, or every joint empty with ``empty="skip"``) -- the reference
        divides by zero there.

    >>> beat_consistency([1.0], [[30], []])
    0.5
    """
    valid_choice(direction, DIRECTIONS, name="direction")
    valid_choice(empty, EMPTY_JOINTS, name="empty")
    fps = valid_fps(fps)
    sigma = valid_positive(sigma, name="sigma")
    onset_times = real_array(onsets, "onsets").reshape(-1)
    valid_finite(onset_times, "onsets")
    per_joint = [real_array(beats, f"motion_beats[{index}]").reshape(-1)
                 for index, beats in enumerate(clip_list(motion_beats, "motion_beats"))]
    scores = []
    for index, beats in enumerate(per_joint):
        valid_finite(beats, f"motion_beats[{index}]")
        if beats.size == 0:
            if empty == "zero":
                scores.append(0.0)
            continue
        if onset_times.size == 0:
            return _undefined("no speech onsets: the reference divides by zero")
        beat_times = beats / fps
        queries, targets = (onset_times, beat_times) if direction == "audio_to_motion" else (beat_times, onset_times)
        with np.errstate(over="ignore", invalid="ignore"):  # distances of huge times: exp(-inf) = 0
            scores.append(_gaussian_hits(queries, targets, sigma))
    return float(np.mean(scores)) if scores else _undefined("no scored joint has a motion beat")


def _undefined(why: str) -> float:
    warnings.warn(f"beat consistency undefined ({why}); NaN", RuntimeWarning, stacklevel=3)
    return float("nan")
