"""Synthetic data in one place. AIST++-layout corpora: seeded, plausible SMPL dances plus click-track music.

Used by ``motionkit demo``, the tests and ``benchmarks/bench_convert.py``.  A
corpus folder looks like the real annotations::

    ROOT/motions/{name}.pkl          smpl_poses (N, 72), smpl_trans (N, 3), smpl_scaling (1,), 60 FPS
    ROOT/splits/crossmodal_{train,val,test}.txt
    ROOT/ignore_list.txt             (one line carries a trailing space, as in EDGE's copy)
    ROOT/music/{music_id}.wav        click track at the music id's BPM

The dances are sums of beat-locked sinusoids on the main joints (knee bends,
hip swings, arm waves, torso sway, head nods) with a per-dancer random style,
a slowly turning and drifting root and a bounce on every beat -- not real
choreography, but bodies that stand on their feet, face around, and move with
the music, which is what the converter and the dance metrics need to see.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from .aist_names import music_tempo as music_bpm
from .exceptions import ParameterError
from .io import save_text

__all__ = ["synthesize_dance", "click_track", "burst_track", "write_wav", "make_aist_corpus", "DEMO_MUSIC_IDS",
           "walking", "turning", "standing", "jumping", "short_clip", "all_motions", "MOTION_FPS",
           "hard_smpl_motion", "HARD_MOTION_KINDS",
           "synthetic_smplx_model", "smplx_pose_walk", "beat2_motion", "gesture_positions", "semantic_labels",
           "textgrid_text", "make_beat2_corpus"]

#: Music ids of the demo corpus (one per tempo family, incl. House's 5-BPM steps).
DEMO_MUSIC_IDS = ("mBR0", "mPO2", "mHO3", "mJB5")


def synthesize_dance(num_frames: int, *, bpm: float, seed: int, fps: float = 60.0) -> dict:
    """One seeded SMPL dance in the AIST++ pickle layout.

    Parameters
    ----------
    num_frames : int
        Frames at ``fps``.
    bpm : float
        Tempo the motion is locked to.
    seed : int
        Seed of the dancer's style (amplitudes, phases, heading, scale).
    fps : float
        Frame rate (AIST++: 60).

    Returns
    -------
    dict
        ``smpl_poses`` (N, 72) float32 axis-angle, ``smpl_trans`` (N, 3)
        float32 in the scaled world frame, ``smpl_scaling`` (1,) float32,
        ``smpl_loss`` float.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / fps
    beat = 2 * np.pi * bpm / 60.0 * t + rng.uniform(0, 2 * np.pi)
    poses = np.zeros((num_frames, 24, 3))

    def wave(amplitude, harmonic=1.0, phase=0.0):
        return amplitude * np.sin(harmonic * beat + phase)

    energy = rng.uniform(0.6, 1.2)
    # Root: heading turns slowly, a little pitch with the groove.
    yaw = rng.uniform(-np.pi, np.pi) + 0.8 * np.sin(2 * np.pi * t / rng.uniform(6, 12)) + wave(0.15, 0.25)
    poses[:, 0, 1] = yaw
    poses[:, 0, 0] = wave(0.08 * energy, 1.0, 0.3)
    # Legs: alternating hip swings and knee bends, bent more on the beat.
    side = rng.uniform(0.2, 0.5) * energy
    poses[:, 1, 0] = -0.15 - wave(side, 0.5)
    poses[:, 2, 0] = -0.15 + wave(side, 0.5)
    poses[:, 1, 2] = wave(0.1, 0.5, 1.0) + 0.08
    poses[:, 2, 2] = wave(0.1, 0.5, 1.0) - 0.08
    bend = rng.uniform(0.3, 0.6) * energy
    poses[:, 4, 0] = 0.25 + bend * (1 - np.cos(beat)) / 2 + np.maximum(wave(0.3, 0.5), 0)
    poses[:, 5, 0] = 0.25 + bend * (1 - np.cos(beat)) / 2 + np.maximum(-wave(0.3, 0.5), 0)
    poses[:, 7, 0] = -0.1 * (1 - np.cos(beat)) / 2
    poses[:, 8, 0] = -0.1 * (1 - np.cos(beat)) / 2
    # Torso sway and twist.
    for joint, scale in ((3, 1.0), (6, 0.6), (9, 0.4)):
        poses[:, joint, 0] = 0.1 * scale + wave(0.08 * scale * energy, 1.0, 0.5)
        poses[:, joint, 1] = wave(0.2 * scale * energy, 0.5, 0.2)
        poses[:, joint, 2] = wave(0.1 * scale * energy, 0.5, 1.3)
    # Head nods on the beat.
    poses[:, 12, 0] = wave(0.1, 1.0, 0.4)
    poses[:, 15, 0] = wave(0.15 * energy, 1.0, 0.6)
    # Arms: down from the T-pose, waving with the music; elbows bend.
    arm = rng.uniform(0.4, 0.9) * energy
    arm_phase = rng.uniform(0, np.pi)
    poses[:, 16, 2] = -1.1 + wave(arm, 0.5, arm_phase)
    poses[:, 17, 2] = 1.1 + wave(arm, 0.5, arm_phase + rng.choice([0.0, np.pi]))
    poses[:, 16, 1] = wave(0.4 * energy, 1.0, 0.1)
    poses[:, 17, 1] = wave(0.4 * energy, 1.0, 2.0)
    poses[:, 18, 1] = -0.5 - (0.6 * energy) * (1 + np.sin(beat)) / 2
    poses[:, 19, 1] = 0.5 + (0.6 * energy) * (1 + np.sin(beat + 1.0)) / 2
    poses[:, 13, 2] = wave(0.1, 1.0)
    poses[:, 14, 2] = -wave(0.1, 1.0)
    # A little smooth per-joint noise so no two dancers are alike.
    noise = rng.normal(0, 0.04, (num_frames // 15 + 2, 24, 3))
    knots = np.linspace(0, num_frames - 1, len(noise))
    smooth = np.stack(
        [np.interp(np.arange(num_frames), knots, noise[:, j, k]) for j in range(24) for k in range(3)], axis=1
    ).reshape(num_frames, 24, 3)
    poses[:, 1:] += smooth[:, 1:]

    # Root path: drift around the stage, bounce on the beat (pelvis ~0.9 m high).
    heading = rng.uniform(0, 2 * np.pi)
    drift = 0.5 * np.stack([np.sin(2 * np.pi * t / 9.0 + heading), np.sin(2 * np.pi * t / 13.0)], axis=1)
    bounce = 0.04 * energy * np.cos(beat)
    root_m = np.stack([drift[:, 0], 1.15 + bounce, drift[:, 1]], axis=1)
    scaling = rng.uniform(80.0, 100.0)
    return {
        "smpl_poses": poses.reshape(num_frames, 72).astype(np.float32),
        "smpl_trans": (root_m * scaling).astype(np.float32),
        "smpl_scaling": np.array([scaling], dtype=np.float32),
        "smpl_loss": float(rng.uniform(0.001, 0.01)),
    }


def click_track(seconds: float, *, bpm: float, sample_rate: int = 16000, seed: int = 0) -> np.ndarray:
    """A click track (accented downbeats, a low kick on every beat, faint noise).

    Returns
    -------
    np.ndarray, shape (round(seconds * sample_rate),), float32 in [-1, 1]
    """
    rng = np.random.default_rng(seed)
    n = int(round(seconds * sample_rate))
    signal = 0.003 * rng.standard_normal(n)
    period = 60.0 / bpm
    click_len = int(0.04 * sample_rate)
    tau = np.arange(click_len) / sample_rate
    for index, start in enumerate(np.arange(0.0, seconds, period)):
        begin = int(round(start * sample_rate))
        end = min(n, begin + click_len)
        if begin >= n:
            break
        pitch = 1500.0 if index % 4 == 0 else 1000.0
        click = np.sin(2 * np.pi * pitch * tau) * np.exp(-tau / 0.008)
        kick = 0.8 * np.sin(2 * np.pi * 60.0 * tau) * np.exp(-tau / 0.03)
        signal[begin:end] += (0.5 * click + kick)[: end - begin]
    return np.clip(signal, -1, 1).astype(np.float32)


def write_wav(path, signal: np.ndarray, sample_rate: int) -> None:
    """Write a mono 16-bit PCM wav atomically."""
    import io as _io

    from scipy.io import wavfile

    from .io import atomic_write

    buffer = _io.BytesIO()
    wavfile.write(buffer, sample_rate, (np.clip(signal, -1, 1) * 32767).astype(np.int16))
    atomic_write(Path(path), lambda handle: handle.write(buffer.getvalue()))


def make_aist_corpus(
    root,
    *,
    durations=(9.0, 11.0, 8.0, 12.0, 10.0, 9.5, 10.5, 8.5),
    music_ids=DEMO_MUSIC_IDS,
    seed: int = 0,
    fps: float = 60.0,
    sample_rate: int = 16000,
    music: bool = True,
    num_val: int = 1,
    num_test: int = 1,
    num_ignored: int = 1,
) -> dict:
    """Write a synthetic AIST++-layout corpus.

    Parameters
    ----------
    root : path
        Folder to create (``motions/``, ``splits/``, ``ignore_list.txt``,
        ``music/``).
    durations : sequence of float
        Seconds of each sequence (one sequence per entry).
    music_ids : sequence of str
        AIST music ids, assigned round-robin; the genre follows the music.
    seed : int
        Master seed (sequence ``i`` uses ``seed * 100003 + i``).
    fps : float
        Motion frame rate.
    sample_rate : int
        Sample rate of the click tracks.
    music : bool
        Write ``music/{music_id}.wav`` (long enough for its longest dance).
    num_val, num_test, num_ignored : int
        Sequences put in the val / test split and in the ignore list (the
        others are train).

    Returns
    -------
    dict
        ``names`` (sorted), ``splits`` {name: split}, ``ignored`` (list),
        ``music_ids`` {name: id}, ``frames`` {name: N}.
    """
    root = Path(root)
    (root / "motions").mkdir(parents=True, exist_ok=True)
    names, splits, music_of, frames = [], {}, {}, {}
    longest = {}
    for index, seconds in enumerate(durations):
        music_id = music_ids[index % len(music_ids)]
        genre = "g" + music_id[1:3]
        situation = "sFM" if index % 5 == 4 else "sBM"
        name = f"{genre}_{situation}_cAll_d{index % 30 + 1:02d}_{music_id}_ch{index + 1:02d}"
        num_frames = max(1, int(round(seconds * fps)))
        dance = synthesize_dance(num_frames, bpm=music_bpm(music_id), seed=seed * 100003 + index, fps=fps)
        with open(root / "motions" / f"{name}.pkl", "wb") as handle:
            pickle.dump(dance, handle, protocol=4)
        names.append(name)
        music_of[name] = music_id
        frames[name] = num_frames
        longest[music_id] = max(longest.get(music_id, 0.0), num_frames / fps)
    order = sorted(names)
    val = order[:num_val]
    test = order[num_val : num_val + num_test]
    ignored = order[num_val + num_test : num_val + num_test + num_ignored]
    for name in order:
        splits[name] = "val" if name in val else "test" if name in test else "train"
    (root / "splits").mkdir(exist_ok=True)
    for split in ("train", "val", "test"):
        save_text(root / "splits" / f"crossmodal_{split}.txt",
                  "".join(f"{n}\n" for n in order if splits[n] == split))
    # As in EDGE's copy: the ignored names are also listed in a split, and one
    # line carries a trailing space.
    save_text(root / "ignore_list.txt", "".join(f"{n} \n" if i == 0 else f"{n}\n" for i, n in enumerate(ignored)))
    if music:
        (root / "music").mkdir(exist_ok=True)
        for offset, (music_id, seconds) in enumerate(sorted(longest.items())):
            signal = click_track(seconds + 1.0, bpm=music_bpm(music_id), sample_rate=sample_rate,
                                 seed=seed * 7919 + offset)
            write_wav(root / "music" / f"{music_id}.wav", signal, sample_rate)
    return {"names": order, "splits": splits, "ignored": ignored, "music_ids": music_of, "frames": frames}


def burst_track(seed: int = 0, bpm: float = 100.0, seconds: float = 8.0, sr: int = 30720,
                offset_s: float = 0.25) -> np.ndarray:
    """Seeded synthetic music: decaying noise bursts on every beat over a quiet noise floor.

    The audio whose reference beats are stored in ``tests/data/dance/beats.npz``
    was generated by this code.

    Returns
    -------
    np.ndarray, shape (int(seconds * sr),), float32
    """
    rng = np.random.default_rng(seed)
    n = int(seconds * sr)
    audio = 0.01 * rng.standard_normal(n)
    period = 60.0 / bpm
    burst_len = int(0.08 * sr)
    envelope = np.exp(-np.arange(burst_len) / (0.015 * sr))
    tone = np.sin(2 * np.pi * 60.0 * np.arange(burst_len) / sr)
    for onset in np.arange(offset_s, seconds - 0.1, period):
        start = int(round(onset * sr))
        audio[start : start + burst_len] += envelope * (0.6 * tone + 0.4 * rng.standard_normal(burst_len))
    return audio.astype(np.float32)


# --------------------------------------------------------------------------- 22-joint motions
# Seeded motions (y-up, metres, 20 FPS) built by forward kinematics on the
# HumanML3D target skeleton with scipy rotations -- independently of
# motionkit's rotation and feature code, so tests can use them as inputs of
# parity checks (the arrays in tests/data/humanml3d/ were made from them).


#: Frame rate of the 22-joint motions below.
MOTION_FPS = 20.0


def _pose_sequence(local_rotvecs: np.ndarray, root_positions: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """FK: per-joint local rotation vectors (T, 22, 3) -> positions (T, 22, 3)."""
    from scipy.spatial.transform import Rotation

    from .skeleton import HML_TARGET_OFFSETS, T2M_PARENTS  # here: the corpus helpers above do not need it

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
    t = np.arange(n_frames) / MOTION_FPS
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
    t = np.arange(n_frames) / MOTION_FPS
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
    t = np.arange(n_frames) / MOTION_FPS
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


#: Kinds of :func:`hard_smpl_motion`.
HARD_MOTION_KINDS = ("spin", "jump", "floor", "straight")


def _smooth_noise(rng: np.random.Generator, num_frames: int, scale: float, width: float) -> np.ndarray:
    """Smooth per-joint rotation noise (num_frames, 24, 3): random knots, linearly interpolated."""
    knots = max(2, int(num_frames / width) + 2)
    values = rng.normal(0, scale, (knots, 24 * 3))
    frames = np.linspace(0, num_frames - 1, knots)
    noise = np.stack([np.interp(np.arange(num_frames), frames, values[:, k]) for k in range(24 * 3)], axis=1)
    return noise.reshape(num_frames, 24, 3)


def _hard_kind(kind: str, poses: np.ndarray, translation: np.ndarray, t: np.ndarray, rng) -> None:
    """Set the kind-specific rotations of a noisy motion in place (root, legs, arms)."""
    if kind == "spin":  # 2.5 turns per second about a wobbling axis, arms out
        poses[:, 0, 1] = 2 * np.pi * 2.5 * t
        poses[:, 0, [0, 2]] += 0.3 * np.sin(2 * np.pi * 0.7 * t)[:, None]
        poses[:, 16, 2], poses[:, 17, 2] = -0.3, 0.3
    elif kind == "jump":  # 0.5 m jumps with a tuck: hips and knees fold, arms swing overhead
        phase = np.clip(np.sin(2 * np.pi * 1.2 * t), 0, None)
        translation[:, 1] += 0.5 * phase
        poses[:, [1, 2], 0] = -1.9 * phase[:, None]
        poses[:, [4, 5], 0] = 2.5 * phase[:, None]
        poses[:, 16, 2], poses[:, 17, 2] = -1.2 + 2.6 * phase, 1.2 - 2.6 * phase
        poses[:, 0, 1] = np.pi * np.floor(1.2 * t)  # half a turn in the air
    elif kind == "floor":  # rolling on the floor, upside down, legs spread and deep knee bends
        poses[:, 0, 0] = np.pi / 2 + 1.4 * np.sin(2 * np.pi * 0.9 * t)
        poses[:, 0, 2] = 2 * np.pi * 0.8 * t
        translation[:, 1] = 0.25 + 0.05 * np.sin(2 * np.pi * 1.3 * t)
        poses[:, 1, 2], poses[:, 2, 2] = 1.2 * np.sin(2 * np.pi * 1.1 * t), -1.2 * np.sin(2 * np.pi * 1.1 * t)
        poses[:, [4, 5], 0] = 2.8 + 0.2 * np.sin(2 * np.pi * 1.7 * t)[:, None]
    else:  # near-straight limbs: knees and elbows within 0.02 rad of straight, large swings above them
        poses[:, [4, 5, 7, 8, 18, 19]] = rng.uniform(-0.02, 0.02, (len(t), 6, 3))
        poses[:, 16, 2], poses[:, 17, 2] = -1.5 * np.cos(2 * np.pi * 0.8 * t), 1.5 * np.cos(2 * np.pi * 0.8 * t)
        poses[:, [1, 2], 0] = 1.3 * np.sin(2 * np.pi * 0.6 * t)[:, None] * np.array([1, -1])
        poses[:, 0, 1] = 2 * np.pi * 0.5 * t


def hard_smpl_motion(kind: str, num_frames: int = 120, *, fps: float = 20.0, seed: int = 0):
    """Seeded SMPL motions that are hard to fit: fast spins, jumps, floor work, near-straight limbs.

    Parameters
    ----------
    kind : {"spin", "jump", "floor", "straight"}
        ``spin``: 2.5 turns per second (45 degrees a frame at 20 FPS) about a
        wobbling axis; ``jump``: 0.5 m jumps with hips and knees folded and a
        half turn in the air; ``floor``: the body lying and upside down,
        rolling, legs spread, knees bent to ~160 degrees; ``straight``: knees
        and elbows within 0.02 rad of straight under large hip and shoulder
        swings.  Smooth random rotations on every joint on top.
    num_frames : int
    fps : float
    seed : int

    Returns
    -------
    poses : np.ndarray, shape (num_frames, 24, 3)
        SMPL axis-angle poses (radians), float64.
    translation : np.ndarray, shape (num_frames, 3)
        SMPL ``transl``, metres.
    """
    if kind not in HARD_MOTION_KINDS:
        raise ParameterError(f"kind must be one of {HARD_MOTION_KINDS}, got {kind!r}")
    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / fps
    poses = _smooth_noise(rng, num_frames, 0.25, width=0.3 * fps)
    translation = np.cumsum(rng.normal(0, 0.01, (num_frames, 3)), axis=0) + [0.0, 0.9, 0.0]
    _hard_kind(kind, poses, translation, t, rng)
    return poses, translation


# --------------------------------------------------------------------------- co-speech (BEAT2 layout)
#
# A BEAT2 language folder in miniature (``docs/cospeech_metrics.md``): a random SMPL-X-layout body model
# (55 joints, 300 shape + 100 expression directions, as ``SMPLX_NEUTRAL_2020.npz``; never a real model),
# smooth random SMPL-X motions with expressions, BEAT-style semantic labels, and a split table.


def synthetic_smplx_model(seed: int = 5, num_vertices: int = 600) -> dict:
    """Arrays of a random SMPL-X-layout model file (``np.savez(path, **model)``), float32 like smplx's.

    55 joints with the SMPL-X tree, ``shapedirs`` with 300 shape + 100 expression
    columns (the 2020 layout ``smplx`` and the BEAT2 tools expect), dense random
    pose correctives, peaked skinning weights, and the extra keys ``smplx.SMPLX``
    reads.  ``num_vertices`` is far below SMPL-X's 10475: joints, positions and
    the face metrics do not depend on it.
    """
    from .skeleton import SMPLX_PARENTS

    rng = np.random.default_rng(seed)
    regressor = np.zeros((55, num_vertices))
    for joint in range(55):  # each joint: a convex mix of six vertices
        chosen = rng.choice(num_vertices, 6, replace=False)
        weights = rng.uniform(0.1, 1.0, 6)
        regressor[joint, chosen] = weights / weights.sum()
    model = {"v_template": rng.normal(0, 0.3, (num_vertices, 3)),
             "shapedirs": rng.normal(0, 0.002, (num_vertices, 3, 400)), "J_regressor": regressor}
    model["posedirs"] = rng.normal(0, 0.001, (num_vertices, 3, 9 * 54))
    skin = rng.uniform(0, 1, (num_vertices, 55)) ** 8
    model["weights"] = skin / skin.sum(axis=1, keepdims=True)
    model = {key: value.astype(np.float32) for key, value in model.items()}
    model["kintree_table"] = np.stack([np.where(SMPLX_PARENTS < 0, 4294967295, SMPLX_PARENTS),
                                       np.arange(55)]).astype(np.int64)
    model["f"] = rng.integers(0, num_vertices, (200, 3)).astype(np.int64)
    model.update(hands_componentsl=np.eye(45), hands_componentsr=np.eye(45), hands_meanl=np.zeros(45),
                 hands_meanr=np.zeros(45), lmk_faces_idx=np.arange(51), lmk_bary_coords=np.full((51, 3), 1 / 3))
    return model


def smplx_pose_walk(seed: int, frames: int) -> np.ndarray:
    """Smooth random SMPL-X axis-angle poses ``(frames, 165)``: a random offset plus a random walk."""
    rng = np.random.default_rng(seed)
    return rng.normal(0, 0.3, (1, 165)) + np.cumsum(rng.normal(0, 0.02, (frames, 165)), axis=0)


def beat2_motion(seed: int, frames: int, *, betas_seed: int = 99) -> dict:
    """The arrays of one BEAT2 ``smplxflame_30/{id}.npz`` (poses, trans, betas, expressions, 30 FPS), float32."""
    rng = np.random.default_rng(seed + 1000)
    return {"poses": smplx_pose_walk(seed, frames).astype(np.float32),
            "trans": np.cumsum(rng.normal(0, 0.01, (frames, 3)), axis=0).astype(np.float32),
            "betas": (0.5 * np.random.default_rng(betas_seed).standard_normal(300)).astype(np.float32),
            "expressions": np.cumsum(rng.normal(0, 0.1, (frames, 100)), axis=0).astype(np.float32),
            "mocap_frame_rate": np.array(30)}


def gesture_positions(seed: int, frames: int, joints: int = 55, fps: float = 30.0) -> np.ndarray:
    """Smooth joint positions ``(frames, joints, 3)`` (metres): a rest pose plus two 0.3-3 Hz sinusoids per axis."""
    rng = np.random.default_rng(seed)
    time = np.arange(frames)[:, None, None, None] / fps
    freq = rng.uniform(0.3, 3.0, (1, joints, 3, 2))
    phase = rng.uniform(0, 2 * np.pi, (1, joints, 3, 2))
    amplitude = rng.uniform(0.005, 0.05, (1, joints, 3, 2))
    rest = rng.normal(0, 0.3, (joints, 3))
    return rest + np.sum(amplitude * np.sin(2 * np.pi * freq * time + phase), axis=-1)


def semantic_labels(seed: int, seconds: float) -> str:
    """A BEAT ``sem`` file: tab-separated ``name, start, end, duration, score, keywords`` intervals."""
    rng = np.random.default_rng(seed)
    lines, start = [], 0.0
    while start < seconds:
        length = rng.uniform(0.3, 1.2)
        if rng.uniform() < 0.6:
            lines.append(f"beat\t{start:.3f}\t{start + length:.3f}\t{length:.3f}\t{rng.uniform(0.05, 0.9):.2f}\tword")
        start += length + rng.uniform(0.0, 0.5)
    return "\n".join(lines) + "\n"


def textgrid_text(words, seconds: float) -> str:
    """A Praat TextGrid with one ``words`` tier of equally long intervals (BEAT2's ``textgrid/`` layout)."""
    step = seconds / len(words)
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {seconds}",
             "tiers? <exists>", "size = 1", "item []:", "    item [1]:", '        class = "IntervalTier"',
             '        name = "words"', "        xmin = 0", f"        xmax = {seconds}",
             f"        intervals: size = {len(words)}"]
    for number, word in enumerate(words, 1):
        lines += [f"        intervals [{number}]:", f"            xmin = {(number - 1) * step}",
                  f"            xmax = {number * step}", f'            text = "{word}"']
    return "\n".join(lines) + "\n"


def make_beat2_corpus(root, clips, speech_wav, *, train_clip=("2_scott_0_9_9", 29, 100)) -> Path:
    """Write a BEAT2 language folder: ``smplxflame_30/``, ``wave16k/``, ``sem/``, ``textgrid/``,
    ``train_test_split.csv``.

    Parameters
    ----------
    root : path
    clips : sequence of (id, seed, frames)
        The test clips (motion :func:`beat2_motion` of ``seed``, labels of ``seed``).
    speech_wav : path
        A 16 kHz wav copied as every clip's speech.
    train_clip : (id, seed, frames)
        One training clip, which the protocol must leave out.
    """
    import shutil

    root = Path(root)
    for folder in ("smplxflame_30", "wave16k", "sem", "textgrid"):
        (root / folder).mkdir(parents=True, exist_ok=True)
    rows = ["id,type"]
    for name, seed, frames in [*clips, train_clip]:
        np.savez(root / "smplxflame_30" / f"{name}.npz", **beat2_motion(seed, frames))
        shutil.copyfile(speech_wav, root / "wave16k" / f"{name}.wav")
        save_text(root / "sem" / f"{name}.txt", semantic_labels(seed, frames / 30))
        save_text(root / "textgrid" / f"{name}.TextGrid", textgrid_text(["our", "hands", "move"], frames / 30))
        rows.append(f"{name},test")
    name = train_clip[0]
    rows[-1] = f"{name},train"
    save_text(root / "train_test_split.csv", "\n".join(rows) + "\n")
    return root
