"""``convert ... --hands``: the 52-joint body + hands features beside the 263.

HumanML3D's 263 drops the fingers.  With ``--hands`` a converter also writes
``new_joint_vecs_hands/{id}.npy`` ``(T, 623)``, the body + hands
representation of Motion-X / HumanTOMATO (``BODY_HANDS52``), and
``new_joints_hands/{id}.npy`` ``(T, 52, 3)``, its decoded joints, from the
same clip at the same 20 FPS.  Its body channels
(:func:`motionkit.features.body_channels`) equal the clip's
``new_joint_vecs`` bit for bit: the body part of the representation never
reads the hands, and both come from the same resampled body joints.

The datasets that have fingers: HumanML3D (SMPL-H FK of AMASS) and BEAT2
(SMPL-X FK, which needs ``--body-model``: the embedded SMPL skeleton has no
fingers).  A mirrored clip's hand features are those of the mirrored joints
with each finger paired to the same finger (the reference's scrambled
pairing of ``joints/`` would put a little finger on an index finger).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body.kinematics import forward_kinematics
from ..folder_layout import (ALL_LIST, HANDS_FEATURES_DIR, HANDS_JOINTS_DIR, HANDS_MEAN_FILE, HANDS_STD_FILE,
                             HML_FPS)
from ..skeleton_spec import BODY_HANDS52, smplx_body_hand_joints
from .dataset import Clip, InputError, Motion

__all__ = ["hand_arrays", "hands_statistics", "HANDS_LAYOUT", "HANDS_OPTIONS", "BeatBodyHandsLoader"]

#: Manifest descriptions of the two folders.
HANDS_LAYOUT = {
    HANDS_FEATURES_DIR: "(T, 623) float32 body + hands features (motionkit.features.joints_to_features, "
                        "BODY_HANDS52: Motion-X HumanTOMATO's 52-joint representation), 20 FPS",
    HANDS_JOINTS_DIR: "(T, 52, 3) float32 joints decoded from new_joint_vecs_hands, metres, y-up",
}
#: What the manifest (and the resume fingerprint) records for ``--hands``.
HANDS_OPTIONS = {"hands": "52-joint body + hands features (BODY_HANDS52, 623 channels, feet threshold 0.002)"}


def hand_joints_20(joints, fps_in: float, *, resample_method: str = "auto") -> np.ndarray:
    """A clip's ``(T, >= 52, 3)`` body + hand joints at ``fps_in`` -> ``(T', 52, 3)`` at 20 FPS.

    Resampled exactly as the runner resamples the body
    (``resample(..., method=resample_method)``).
    """
    from ..features import resample

    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1] < 52 or joints.shape[2] != 3:
        raise InputError(f"--hands needs (T, 52, 3) body + hand joints, the loader gave {joints.shape}")
    return resample(joints[:, :52], fps_in, HML_FPS, method=resample_method)


def hand_arrays_20(joints_20) -> dict:
    """The two ``--hands`` arrays of ``(T, 52, 3)`` body + hand joints at 20 FPS:
    :func:`~motionkit.features.joints_to_features` with ``BODY_HANDS52`` and its decoded joints."""
    from ..exceptions import ParameterError
    from ..features import features_to_joints, joints_to_features

    try:
        features = joints_to_features(joints_20, BODY_HANDS52)
    except ParameterError as error:
        raise InputError(f"body + hands features: {error}") from None
    return {HANDS_FEATURES_DIR: features,
            HANDS_JOINTS_DIR: np.asarray(features_to_joints(features, BODY_HANDS52), dtype=np.float32)}


def hand_arrays(joints, fps_in: float, *, resample_method: str = "auto") -> dict:
    """The two ``--hands`` arrays of one clip's ``(T, >= 52, 3)`` body + hand joints at ``fps_in``
    (:func:`hand_joints_20`, then :func:`hand_arrays_20`)."""
    return hand_arrays_20(hand_joints_20(joints, fps_in, resample_method=resample_method))


@dataclass(eq=False)
class BeatBodyHandsLoader:
    """BEAT2's loader plus the hand arrays: SMPL-X FK of all 55 joints, fingers 25-54 kept (picklable).

    The body (``Motion.joints``) is the inner loader's, unchanged; the 52
    body + hand joints come from the same poses and rest skeleton.
    """

    inner: object
    resample: str

    def __call__(self, clip: Clip, raw: bytes) -> Motion:
        from .beat2 import _checked, _npz_arrays

        motion = self.inner(clip, raw)
        poses, trans, betas, _ = _checked(*_npz_arrays(raw))
        if poses.shape[1] < 165:
            raise InputError(f"--hands needs SMPL-X poses (T, 165) with the fingers, got {poses.shape}")
        rest = self.inner.rest_for(betas)
        parents = np.asarray(self.inner.body_model.parents[:55])
        joints55 = forward_kinematics(poses[:, :165].reshape(len(poses), 55, 3), rest_joints=rest, parents=parents,
                                      translation=trans)
        joints_20 = hand_joints_20(smplx_body_hand_joints(joints55), motion.fps, resample_method=self.resample)
        # Each training slice's hand features come from its own frames, as its 263 does.
        return Motion(joints=motion.joints, fps=motion.fps, captions=motion.captions,
                      extra_arrays={**motion.extra_arrays, **hand_arrays_20(joints_20)},
                      span_captions=motion.span_captions,
                      slice_arrays=lambda start, end: hand_arrays_20(joints_20[start:end]))


def hands_statistics(out, statistics_split: str = "train") -> int:
    """Write ``Mean_hands.npy`` / ``Std_hands.npy`` of a converted folder's body + hands features.

    The same clips as the runner's ``Mean.npy``: the train split (every listed
    clip when it is empty), or every clip for ``statistics_split="all"``
    (HumanML3D); :func:`~motionkit.features.mean_std` with the body + hands
    groups.  Returns the number of clips used (0: nothing written).
    """
    from pathlib import Path

    from ..features import mean_std
    from ..io import load_npy, read_text_file, save_npy

    out = Path(out)
    available = {p.stem for p in (out / HANDS_FEATURES_DIR).glob("*.npy")}

    def listed(name):
        path = out / name
        # The split lists this run wrote; read like any input (a regular file, size-limited, UTF-8).
        return [line.strip() for line in read_text_file(path).splitlines() if line.strip()] if path.is_file() else []

    ids = [] if statistics_split == "all" else [i for i in listed("train.txt") if i in available]
    ids = ids or [i for i in listed(ALL_LIST) if i in available] or sorted(available)
    if not ids:
        return 0
    mean, std = mean_std([load_npy(out / HANDS_FEATURES_DIR / f"{i}.npy") for i in ids], spec=BODY_HANDS52)
    save_npy(out / HANDS_MEAN_FILE, mean)
    save_npy(out / HANDS_STD_FILE, std)
    return len(ids)
