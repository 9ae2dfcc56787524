"""Reading what the export and fit commands take: joints, 263 features, SMPL parameters, model files."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..exceptions import MotionkitError
from ..io import load_npy

__all__ = ["load_joint_motion", "load_model_file", "JOINT_KEYS_HELP"]

#: What a body-model file must hold, for error messages.
JOINT_KEYS_HELP = "v_template, shapedirs, J_regressor, kintree_table"


def load_joint_motion(path, *, variant: str = "humanml3d") -> np.ndarray:
    """Joints ``(T, 22, 3)`` (metres) from a ``.npy`` of joints ``(T, J >= 22, 3)`` or of 263 features ``(T, 263)``."""
    from ..features import HML263_DIM, hml263_to_joints
    from ..features.bounds import valid_motion
    from ..io import InputFileError

    path = Path(path)
    if not os.path.lexists(path):  # a special file is refused by load_npy, which says what it is
        raise MotionkitError(f"motion file not found: {path}")
    try:
        array = load_npy(path)
    except InputFileError:
        raise
    except Exception as error:  # not a plain .npy: one clear message
        raise MotionkitError(f"cannot read {path} as .npy: {error}") from error
    if array.ndim == 2 and array.shape[1] == HML263_DIM and len(array) >= 1:
        joints = np.asarray(hml263_to_joints(array.astype(np.float64), variant=variant))
    elif array.ndim == 3 and array.shape[1] >= 22 and array.shape[2] == 3:
        joints = np.asarray(array[:, :22], dtype=np.float64)
    else:
        raise MotionkitError(
            f"{path}: expected joints (T, 22, 3) or HumanML3D features (T, 263), T >= 1, got {array.shape}")
    return valid_motion(joints, name=str(path), min_joints=22, min_frames=1)


def load_model_file(path, *, skinning: bool, num_pose_joints: int | None = None):
    """A user's body-model file, with errors that name the file and the keys it needs.

    Parameters
    ----------
    path : str or os.PathLike
    skinning : bool
        Load everything skinning needs (:class:`~motionkit.body.SkinningModel`)
        instead of the joint parts (:class:`~motionkit.body.BodyModel`).
    num_pose_joints : int, optional
        Joints of the poses it will be used with (24 SMPL, 52 SMPL-H, 55 SMPL-X).
    """
    from ..body import load_body_model, load_skinning_model
    from ..body.lbs import SKINNING_KEYS

    keys = ", ".join(SKINNING_KEYS) if skinning else JOINT_KEYS_HELP
    try:
        model = load_skinning_model(path) if skinning else load_body_model(path)
    except MotionkitError as error:
        raise MotionkitError(f"{error} (expected a SMPL / SMPL-H / SMPL-X .pkl or .npz with {keys})") from error
    joints = model.num_joints
    if joints < 22:
        raise MotionkitError(
            f"body model {path} has {joints} joints, expected an SMPL-family body (24, 52 or 55 joints) with {keys}"
        )
    if num_pose_joints is not None and num_pose_joints != joints:
        raise MotionkitError(
            f"body model {path} has {joints} joints but the poses have {num_pose_joints} "
            f"(24: SMPL, 52: SMPL-H, 55: SMPL-X); expected a matching .pkl or .npz with {keys}"
        )
    return model
