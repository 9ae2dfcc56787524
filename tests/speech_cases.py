"""The seeded inputs of the co-speech parity tests (test helper).

The reference runs that produced ``tests/data/speech/reference.json`` were fed
exactly these inputs (they imported this module and :mod:`motionkit.synthetic`);
see ``tests/data/speech/README.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionkit.synthetic import gesture_positions

DATA_DIR = Path(__file__).resolve().parent / "data" / "speech"
#: espeak-ng speech, 16 kHz mono int16, 6.2 s (README.md says how it was made).
SPEECH_WAV = DATA_DIR / "speech_16k.wav"
REFERENCE_JSON = DATA_DIR / "reference.json"

#: Metric-level cases: (name, seed, frames at 30 FPS); the audio is SPEECH_WAV for each.
METRIC_CLIPS = (("clip_a", 11, 186), ("clip_b", 12, 170), ("clip_c", 13, 150))
#: BEAT2-layout cases: (clip id, seed of the ground truth, frames); predictions use seed + 50 and 7 more frames.
PIPELINE_CLIPS = (("2_scott_0_1_1", 21, 186), ("2_scott_0_2_2", 22, 175), ("2_scott_0_3_3", 23, 160))
PREDICTION_SEED_OFFSET, PREDICTION_EXTRA_FRAMES = 50, 7


def mean_speeds(seed: int = 7, joints: int = 55) -> np.ndarray:
    """A stand-in for ``mean_vel_smplxflame_30.npy`` (per-joint mean speeds, float32)."""
    return np.random.default_rng(seed).uniform(0.05, 0.4, joints).astype(np.float32)


def positions_of(seed: int, frames: int) -> np.ndarray:
    return gesture_positions(seed, frames)


def gt_of(positions: np.ndarray, seed: int) -> np.ndarray:
    """A ground truth near the prediction: some joints within 0.1 m of it, some not."""
    return positions + np.random.default_rng(seed).normal(0, 0.06, positions.shape)


def semantic_of(seed: int, frames: int) -> np.ndarray:
    """Per-frame semantic weights: 40 % zeros, the rest in [0.1, 1]."""
    rng = np.random.default_rng(seed)
    return np.where(rng.uniform(size=frames) < 0.4, 0.0, rng.uniform(0.1, 1.0, frames))


def face_of(seed: int, frames: int, coordinates: int = 150) -> np.ndarray:
    """Random-walk vertex coordinates (T, C)."""
    return np.cumsum(np.random.default_rng(seed).normal(0, 0.001, (frames, coordinates)), axis=0)
