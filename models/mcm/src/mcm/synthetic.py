"""Seeded synthetic converted folders (HumanML3D layout) for tests and smoke runs.

Motions: forward kinematics of the HumanML3D target skeleton
(``motionkit.skeleton.HML_TARGET_OFFSETS``) with scipy rotations, a walking
gait whose phase also drives the synthetic audio rows, turned into 263-dim
features by ``motionkit.features.joints_to_hml263``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

FPS = 20.0
AUDIO_DIM = 8


def _positions(rotvecs, root, yaw, offsets, parents):
    n_frames = len(root)
    world = [None] * 22
    positions = np.zeros((n_frames, 22, 3))
    world[0] = Rotation.from_euler("y", yaw[:, None]) * Rotation.from_rotvec(rotvecs[:, 0])
    positions[:, 0] = root
    for joint in range(1, 22):
        parent = parents[joint]
        world[joint] = world[parent] * Rotation.from_rotvec(rotvecs[:, joint])
        positions[:, joint] = positions[:, parent] + world[parent].apply(offsets[joint])
    return positions


def gait_clip(n_frames: int, rng: np.random.Generator, *, stride_hz: float, amplitude: float):
    """Joints (n_frames + 1, 22, 3) of a walk, and its gait phase per frame."""
    from motionkit.skeleton import HML_TARGET_OFFSETS, T2M_PARENTS

    t = np.arange(n_frames + 1) / FPS
    phase = 2 * np.pi * stride_hz * t + rng.uniform(0, 2 * np.pi)
    swing = amplitude * np.sin(phase)
    rot = np.zeros((n_frames + 1, 22, 3))
    rot[:, 1, 0], rot[:, 2, 0] = -swing, swing
    rot[:, 4, 0] = 0.6 * np.maximum(0, np.sin(phase + 1.2))
    rot[:, 5, 0] = 0.6 * np.maximum(0, -np.sin(phase + 1.2))
    rot[:, 16, 2], rot[:, 17, 2] = 0.15, -0.15
    rot[:, 16, 0], rot[:, 17, 0] = 0.4 * swing, -0.4 * swing
    root = np.zeros((n_frames + 1, 3))
    root[:, 1] = 0.93 + 0.01 * np.cos(2 * phase)
    root[:, 2] = 0.6 * stride_hz * t
    yaw = np.full(n_frames + 1, rng.uniform(-0.3, 0.3))
    return _positions(rot, root, yaw, HML_TARGET_OFFSETS, T2M_PARENTS), phase


def audio_rows(phase: np.ndarray, rng: np.random.Generator, *, audio_dim: int = AUDIO_DIM) -> np.ndarray:
    """Audio-like rows that carry the gait phase (the control signal), shape (T, audio_dim >= 4)."""
    rows = np.zeros((len(phase), audio_dim))
    rows[:, 0], rows[:, 1] = np.sin(phase), np.cos(phase)
    rows[:, 2], rows[:, 3] = np.sin(2 * phase), np.cos(2 * phase)
    rows[:, 4:] = rng.normal(scale=0.1, size=(len(phase), audio_dim - 4))
    return rows.astype(np.float32)


def make_folder(root: Path, *, n_clips: int = 8, n_frames: int = 60, seed: int = 0, audio_dim: int = AUDIO_DIM) -> Path:
    """Write a small converted folder with captions and aligned audio rows.

    Even clips walk slowly with small steps, odd clips fast with big steps; the
    caption says which.  ``n_frames`` feature frames per clip (from
    ``n_frames + 1`` joint frames), 20 FPS.
    """
    from motionkit.features import joints_to_hml263, mean_std

    rng = np.random.default_rng(seed)
    root = Path(root)
    for sub in ("new_joint_vecs", "new_joints", "texts", "audio_features"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    features_list, ids = [], []
    for index in range(n_clips):
        slow = index % 2 == 0
        joints, phase = gait_clip(
            n_frames, rng, stride_hz=0.8 if slow else 1.4, amplitude=0.35 if slow else 0.6
        )
        features = joints_to_hml263(joints.astype(np.float32))
        clip_id = f"clip{index:03d}"
        ids.append(clip_id)
        features_list.append(features)
        np.save(root / "new_joint_vecs" / f"{clip_id}.npy", features.astype(np.float32))
        np.save(root / "new_joints" / f"{clip_id}.npy", joints[: len(features)].astype(np.float32))
        np.save(root / "audio_features" / f"{clip_id}.npy", audio_rows(phase[: len(features)], rng, audio_dim=audio_dim))
        text = "a person walks slowly" if slow else "a person walks fast with big steps"
        (root / "texts" / f"{clip_id}.txt").write_text(f"{text}#{' '.join(w + '/X' for w in text.split())}#0.0#0.0\n")
    mean, std = mean_std(features_list)
    np.save(root / "Mean.npy", mean.astype(np.float32))
    np.save(root / "Std.npy", std.astype(np.float32))
    for split in ("train", "all"):
        (root / f"{split}.txt").write_text("\n".join(ids) + "\n")
    return root
