"""The AIST++ dance protocols: their constants and the per-clip computations they share.

Bailando (``utils/metrics_new.py``, ``utils/beat_align_score.py``), FACT (mint
``tools/calculate_*``) and EDGE (``eval/eval_pfc.py``); see
``docs/dance_metrics.md`` and :mod:`motionkit.evaluation.dance`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..features.beats import kinematic_beats
from ..features.geometric import geometric_features
from ..features.kinetic import kinetic_features
from ..metrics.bas import beat_align_score
from ..metrics.pfc import pfc
from ..util import valid_choice

__all__ = [
    "PROTOCOLS", "Protocol", "METRIC_FPS", "BAS_SIGMA_FRAMES", "protocol_beats", "FEATURE_FRAMES", "FACT_SEED_FRAMES", "EDGE_FPS", "EDGE_CLIP_SECONDS",
    "zero_start", "dance_features", "clip_bas", "clip_pfc",
]

PROTOCOLS = ("bailando", "fact", "edge")
Protocol = Literal["bailando", "fact", "edge"]
#: Frame rate of every AIST++ metric (the AIST++ annotation rate).
METRIC_FPS = 60.0
#: Frames of a generated dance that enter FID / Div (20 s at 60 FPS).
FEATURE_FRAMES = 1200
#: FACT's seed motion: the first 2 s of its outputs are not scored.
FACT_SEED_FRAMES = 120
#: EDGE scores 5-s clips at 30 FPS.
EDGE_FPS = 30.0
EDGE_CLIP_SECONDS = 5.0


def zero_start(joints: np.ndarray) -> np.ndarray:
    """Subtract the first frame's root position (joint 0) from every joint of every frame.

    Bailando's normalisation before kinetic / geometric features (it changes only
    the position-dependent energy channel of the reference kinetic features).
    """
    joints = np.asarray(joints)
    return joints - joints[:1, :1]


def _protocol_frames(joints_60fps: np.ndarray, protocol: str) -> np.ndarray:
    """The frames of a generated dance that enter FID / Div under ``protocol``."""
    if protocol == "fact" and joints_60fps.shape[0] > FACT_SEED_FRAMES + 2:
        return joints_60fps[FACT_SEED_FRAMES : FACT_SEED_FRAMES + FEATURE_FRAMES]
    return joints_60fps[:FEATURE_FRAMES]


def dance_features(joints_60fps, *, protocol: Protocol = "bailando", generated: bool = True, num_joints: int | None = None):
    """Kinetic and geometric features of one 60-FPS clip, prepared as ``protocol`` prepares it.

    Parameters
    ----------
    joints_60fps : array_like, shape (T, J, 3)
        Joints at 60 FPS.
    protocol : {"bailando", "fact", "edge"}
        ``"bailando"`` / ``"edge"``: zero-start; ``"fact"``: raw coordinates.
    generated : bool
        A generated dance is cut to the scored frames (first 1200, or 120..1319
        for FACT); a reference clip is used at full length.
    num_joints : int, optional
        Keep only the first ``num_joints`` joints (22 to compare with
        HumanML3D-style predictions).

    Returns
    -------
    kinetic : np.ndarray, shape (3 J,)
    geometric : np.ndarray, shape (32,)
    """
    valid_choice(protocol, PROTOCOLS, name="protocol")
    joints = np.asarray(joints_60fps)
    if num_joints is not None:
        joints = joints[:, :num_joints]
    if generated:
        joints = _protocol_frames(joints, protocol)
    if protocol != "fact":
        joints = zero_start(joints)
    return (
        kinetic_features(joints, fps=METRIC_FPS, variant="reference"),
        geometric_features(joints, variant="reference"),
    )


#: Gaussian width of the beat alignment score in 60-FPS frames (every protocol).
BAS_SIGMA_FRAMES = 3


def protocol_beats(joints_60fps: np.ndarray, beats: np.ndarray, protocol: Protocol) -> tuple:
    """The beats ``protocol`` scores: ``(music_beats, motion_beats, bas_variant)`` in 60-FPS frames.

    FACT scores frames 120 onwards with the music beats cut to the motion
    length; Bailando (and EDGE) keep the music beats within the speed curve
    (``T - 1`` frames).
    """
    beats = np.asarray(beats, dtype=np.float64)
    if protocol == "fact":
        motion = kinematic_beats(joints_60fps, variant="fact")
        music = beats[(beats >= FACT_SEED_FRAMES) & (beats < joints_60fps.shape[0])]
        return music, motion[motion >= FACT_SEED_FRAMES], "fact"
    motion = kinematic_beats(joints_60fps, variant="bailando")
    return beats[beats < joints_60fps.shape[0] - 1], motion, "bailando"


def clip_bas(joints_60fps: np.ndarray, beats: np.ndarray, protocol: Protocol) -> float:
    """Beat alignment score of one 60-FPS clip with its music beats (60-FPS frames), as ``protocol`` scores it."""
    music, motion, variant = protocol_beats(joints_60fps, beats, protocol)
    return beat_align_score(music, motion, sigma=BAS_SIGMA_FRAMES, variant=variant)


def clip_pfc(joints_60fps: np.ndarray, protocol: Protocol) -> float:
    """Physical foot contact of one 60-FPS clip (at 30 FPS, y-up; 5-s windows for ``"edge"``)."""
    joints_30fps = joints_60fps[::2]
    if protocol != "edge":
        return pfc(joints_30fps, fps=EDGE_FPS, up_axis="y")
    window = int(EDGE_FPS * EDGE_CLIP_SECONDS)
    if joints_30fps.shape[0] < 2 * window:
        return pfc(joints_30fps[:window], fps=EDGE_FPS, up_axis="y")
    scores = [
        pfc(joints_30fps[start : start + window], fps=EDGE_FPS, up_axis="y")
        for start in range(0, joints_30fps.shape[0] - window + 1, window)
    ]
    return float(np.mean(scores))


