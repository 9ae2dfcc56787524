"""Seeded synthetic 22-joint motions (y-up, metres, 20 FPS) for parity tests.

Each motion is built by forward kinematics on the HumanML3D target skeleton
with scipy rotations, independently of motionkit's own code.  The arrays made
from these generators are stored in ``tests/data/humanml3d/`` together with
the reference outputs (see the README there).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from motionkit.skeleton import HML_TARGET_OFFSETS, T2M_PARENTS

FPS = 20.0


def _pose_sequence(local_rotvecs: np.ndarray, root_positions: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """FK: per-joint local rotation vectors (T, 22, 3) -> positions (T, 22, 3)."""
    n_frames = len(root_positions)
    world = [None] * 22
    positions = np.zeros((n_frames, 22, 3))
    world[0] = Rotation.from_euler("y", np.asarray(yaw)[:, None]) * Rotation.from_rotvec(local_rotvecs[:, 0])
    positions[:, 0] = root_positions
    for joint in range(1, 22):
        parent = T2M_PARENTS[joint]
        world[joint] = world[parent] * Rotation.from_rotvec(local_rotvecs[:, joint])
        positions[:, joint] = positions[:, parent] + world[parent].apply(HML_TARGET_OFFSETS[joint])
    return positions


def _gait(n_frames: int, rng: np.random.Generator, *, stride_hz: float = 1.0, amplitude: float = 0.5):
    t = np.arange(n_frames) / FPS
    phase = 2 * np.pi * stride_hz * t + rng.uniform(0, 2 * np.pi)
    rot = np.zeros((n_frames, 22, 3))
    swing = amplitude * np.sin(phase)
    rot[:, 1, 0] = -swing          # left hip flexion (about x)
    rot[:, 2, 0] = swing           # right hip
    rot[:, 4, 0] = 0.6 * np.maximum(0, np.sin(phase + 1.2))   # left knee
    rot[:, 5, 0] = 0.6 * np.maximum(0, -np.sin(phase + 1.2))  # right knee
    rot[:, 16, 2] = 0.15           # arms slightly away from the body
    rot[:, 17, 2] = -0.15
    rot[:, 16, 0] = 0.4 * swing    # arm swing opposite to the legs
    rot[:, 17, 0] = -0.4 * swing
    rot[:, 18, 1] = -0.3
    rot[:, 19, 1] = 0.3
    rot[:, 3, 0] = 0.05 * np.sin(2 * phase)
    rot += rng.normal(scale=0.02, size=rot.shape)  # small, seeded jitter
    return rot, phase


def walking(n_frames: int = 120, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rot, phase = _gait(n_frames, rng)
    t = np.arange(n_frames) / FPS
    yaw0 = 0.7
    root = np.stack(
        [1.1 * t * np.sin(yaw0), 0.93 + 0.02 * np.cos(2 * phase), 1.1 * t * np.cos(yaw0)], axis=-1
    )
    return _pose_sequence(rot, root + [0.4, 0.0, -1.3], np.full(n_frames, yaw0))


def turning(n_frames: int = 100, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rot, phase = _gait(n_frames, rng, amplitude=0.3)
    yaw = np.linspace(0.3, 0.3 + np.pi, n_frames)  # a 180 degree turn
    root = np.stack([0.5 * np.sin(yaw), 0.92 + 0.01 * np.cos(2 * phase), 0.5 * np.cos(yaw)], axis=-1)
    return _pose_sequence(rot, root, yaw)


def standing(n_frames: int = 60, seed: int = 2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rot = np.zeros((n_frames, 22, 3))
    rot[:, 16, 2] = 0.2
    rot[:, 17, 2] = -0.2
    rot += rng.normal(scale=0.01, size=(1, 22, 3))  # a fixed, slightly asymmetric pose
    root = np.tile([[-0.2, 0.95, 2.0]], (n_frames, 1))
    return _pose_sequence(rot, root, np.full(n_frames, -2.0))


def jumping(n_frames: int = 60, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / FPS
    rot = np.zeros((n_frames, 22, 3))
    crouch = np.exp(-((t - 0.8) / 0.2) ** 2) + np.exp(-((t - 2.2) / 0.2) ** 2)
    rot[:, 1, 0] = rot[:, 2, 0] = -0.9 * crouch
    rot[:, 4, 0] = rot[:, 5, 0] = 1.6 * crouch
    rot[:, 7, 0] = rot[:, 8, 0] = -0.6 * crouch
    rot[:, 16, 2] = 0.2 + 2.0 * np.clip((t - 1.0) / 0.5, 0, 1) * np.clip((2.0 - t) / 0.5, 0, 1)
    rot[:, 17, 2] = -rot[:, 16, 2]
    rot += rng.normal(scale=0.01, size=rot.shape)
    flight = np.clip(1 - ((t - 1.5) / 0.45) ** 2, 0, None)
    root = np.stack([np.zeros(n_frames), 0.93 - 0.3 * crouch + 0.45 * flight, 0.1 * t], axis=-1)
    return _pose_sequence(rot, root, np.full(n_frames, 2.5))


def short_clip(n_frames: int, seed: int = 4) -> np.ndarray:
    return walking(n_frames=n_frames, seed=seed)


def all_motions() -> dict:
    """The named synthetic inputs stored in ``tests/data/humanml3d/``."""
    return {
        "walking": walking(),
        "turning": turning(),
        "standing": standing(),
        "jumping": jumping(),
        "short2": short_clip(2),
        "short4": short_clip(4, seed=5),
    }
