"""The BEAT2 / EMAGE co-speech protocol: constants, options (one per reference quirk) and per-clip steps.

The reference is PantoMatrix's evaluation loop (``train_emage_audio.py::
evaluation_fn`` with ``emage_evaltools/mertic.py``), at BEAT2's own 30 FPS:

- every test clip of ``train_test_split.csv`` with its prediction; both cut to
  the shorter length ``T``;
- joint positions by SMPL-X forward kinematics of the *prediction's* poses with
  the *ground truth's* betas, global orientation and translation set to zero
  (the body frame);
- BC on frames ``[60, T - 60)`` against the onsets of the 16 kHz speech between
  2 s and ``(T - 60) / 30`` s, weighted by the ``T - 120`` scored frames;
- L1div over the prediction's 55 joint positions (all ``T`` frames);
- face MSE / LVD on the face-only vertices (:func:`motionkit.body.face_vertices`)
  of prediction and ground truth (the ground truth's betas);
- FGD on the encoder features of the 6D rotations of all 55 joints.

Each quirk the reference has is reproduced by default; :class:`SpeechOptions`
has one field per quirk that removes it, and :data:`SPEECH_FIXES` names them for
``motionkit eval --task speech --fix NAME`` (``docs/cospeech_metrics.md``).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from ..audio.onsets import SPEECH_SR, speech_onsets
from ..exceptions import ParameterError
from ..metrics.beat_consistency import BC_ORDER, BC_SIGMA, BC_THRESHOLD, BC_UPPER_BODY, beat_consistency, speech_motion_beats

__all__ = ["SPEECH_FPS", "BC_TRIM_SECONDS", "SpeechOptions", "SPEECH_FIXES", "with_fixes", "bc_segment",
           "clip_bc", "ClipBeats"]

#: Frame rate of BEAT2 (``smplxflame_30``) and of every metric of the protocol.
SPEECH_FPS = 30.0
#: Seconds BC leaves out at both ends of a clip ("ignore the start and end 2s").
BC_TRIM_SECONDS = 2


@dataclass(frozen=True)
class SpeechOptions:
    """Settings of the co-speech protocol; the defaults are the reference's.

    Attributes
    ----------
    bc_sigma, bc_order, bc_threshold, bc_joints
        BC's Gaussian width (s), extremum half-window (frames), speed threshold
        and scored joints.
    bc_trim_seconds : int
        Seconds left out at both ends.
    bc_fix_threshold_offset : bool
        Check the speed threshold at the beat's own frame (the reference checks
        it ``60`` frames early).
    bc_empty : {"zero", "skip"}
        A joint without beats scores 0 and counts (reference) or is left out.
    bc_direction : {"audio_to_motion", "motion_to_audio"}
    bc_velocity : {"central", "forward"}
    bc_speed_scale : {"first-clip-max", "clip-max"}
        Without a mean-velocity file: the reference divides every clip's speeds
        by the largest speed of the *first* clip it scores (it keeps that value);
        ``"clip-max"`` uses each clip's own.
    l1div_center : {"clip", "set"}
    srgr_threshold, srgr_distance, srgr_scale
        See :func:`motionkit.metrics.srgr_rate`.
    lvd_per_difference : bool
        Divide LVD by the ``T - 1`` differences (the reference divides by ``T``).
    fgd_frame_multiple : int
        Clips are cut to a multiple of this many frames before encoding (32; 16 is
        the encoder's stride).
    fgd_eps : float
        Ridge on both covariances inside FGD's square root (1e-6; 0 removes it).
    with_root : bool
        Positions with the global orientation and translation (the reference
        drops both).
    """

    bc_sigma: float = BC_SIGMA
    bc_order: int = BC_ORDER
    bc_threshold: float = BC_THRESHOLD
    bc_joints: tuple = BC_UPPER_BODY
    bc_trim_seconds: int = BC_TRIM_SECONDS
    bc_fix_threshold_offset: bool = False
    bc_empty: str = "zero"
    bc_direction: str = "audio_to_motion"
    bc_velocity: str = "central"
    bc_speed_scale: str = "first-clip-max"
    l1div_center: str = "clip"
    srgr_threshold: float = 0.1
    srgr_distance: str = "l2"
    srgr_scale: str = "reference"
    lvd_per_difference: bool = False
    fgd_frame_multiple: int = 32
    fgd_eps: float = 1e-6
    with_root: bool = False


#: ``--fix NAME`` -> (the options it sets, what it removes).
SPEECH_FIXES = {
    "threshold-offset": ({"bc_fix_threshold_offset": True},
                         "BC checks the speed threshold 60 frames before each beat"),
    "empty-joints": ({"bc_empty": "skip"}, "a joint without motion beats scores 0 and counts in BC's mean"),
    "clip-max-speed": ({"bc_speed_scale": "clip-max"},
                       "without --mean-vel, every clip's speeds are divided by the first clip's largest speed"),
    "lvd-differences": ({"lvd_per_difference": True}, "LVD divides T - 1 differences by T"),
    "srgr-weights": ({"srgr_scale": "weights"}, "SRGR divides the semantic weights by a fixed 0.165"),
    "fgd-ridge": ({"fgd_eps": 0.0}, "FGD adds 1e-6 to both covariances inside the square root"),
    "fgd-cut": ({"fgd_frame_multiple": 16}, "FGD cuts each clip to a multiple of 32 frames (the encoder needs 16)"),
    "with-root": ({"with_root": True}, "positions drop the global orientation and translation"),
}


def with_fixes(options: SpeechOptions | None = None, fixes=()) -> SpeechOptions:
    """``options`` (default: the reference's) with the named :data:`SPEECH_FIXES` applied."""
    options = options or SpeechOptions()
    changes = {}
    for name in fixes:
        if name not in SPEECH_FIXES:
            raise ParameterError(f"unknown fix {name!r}; expected one of {sorted(SPEECH_FIXES)}")
        changes.update(SPEECH_FIXES[name][0])
    return dataclasses.replace(options, **changes)


def bc_segment(frames: int, options: SpeechOptions, *, fps: float = SPEECH_FPS, sr: int = SPEECH_SR) -> dict:
    """Scored motion frames and audio samples of a clip of ``frames`` frames.

    The reference: motion ``[60, T - 60)``; audio samples
    ``[2 * 16000, int((T - 60) / 30 * 16000))``.
    """
    trim = int(options.bc_trim_seconds * fps)
    return {"start": trim, "stop": frames - trim, "audio_start": int(options.bc_trim_seconds * sr),
            "audio_stop": int((frames - trim) / fps * sr), "scored": frames - 2 * trim}


@dataclass(frozen=True)
class ClipBeats:
    """What one clip's BC is made of (kept for the report's beat plots)."""

    onsets: np.ndarray  # seconds from the start of the scored audio
    motion_beats: list  # frames from the start of the scored motion, one array per scored joint
    start: int
    scored: int
    bc: float


def clip_bc(positions: np.ndarray, audio: np.ndarray, speed_scale, options: SpeechOptions) -> ClipBeats:
    """BC of one clip at 30 FPS: positions ``(T, 55, 3)`` (or more joints), 16 kHz ``audio``."""
    segment = bc_segment(len(positions), options)
    if segment["scored"] <= 2 * options.bc_order:
        raise ParameterError(f"BC needs more than {2 * segment['start'] + 2 * options.bc_order} frames "
                             f"({2 * options.bc_trim_seconds} s are left out), got {len(positions)}")
    onsets = speech_onsets(audio[segment["audio_start"]:segment["audio_stop"]], sr=SPEECH_SR)
    beats = speech_motion_beats(
        positions, fps=SPEECH_FPS, speed_scale=speed_scale, joints=options.bc_joints, start=segment["start"],
        stop=segment["stop"], order=options.bc_order, threshold=options.bc_threshold,
        velocity=options.bc_velocity, fix_threshold_offset=options.bc_fix_threshold_offset)
    with warnings.catch_warnings():  # an undefined BC (NaN) becomes a per-clip warning of the result
        warnings.simplefilter("ignore", RuntimeWarning)
        bc = beat_consistency(onsets, beats, fps=SPEECH_FPS, sigma=options.bc_sigma, direction=options.bc_direction,
                              empty=options.bc_empty)
    return ClipBeats(onsets, beats, segment["start"], segment["scored"], bc)
