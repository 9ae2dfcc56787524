"""Linear blend skinning of SMPL-family body models in numpy (bit-compatible with ``smplx.lbs``).

For shape ``betas``, axis-angle pose ``theta`` (T, J, 3) and translation:

1. ``v_shaped = v_template + shapedirs . betas``; rest joints
   ``J = J_regressor @ v_shaped``;
2. pose blend shapes ``v_posed = v_shaped + posedirs . vec(R_1..R_{J-1} - I)``
   (row-major 3x3 blocks, as ``smplx.lbs.lbs``);
3. world transforms ``G_j`` and joint positions ``p_j`` of the kinematic tree
   (:func:`motionkit.body.forward_kinematics`); the skinning transform of
   joint ``j`` maps ``x -> G_j (x - J_j) + p_j``;
4. ``v = sum_j w_vj (G_j (v_posed - J_j) + p_j) + transl``.

The body-model file is the user's (never shipped): :func:`load_skinning_model`
reads it with the same restricted readers as :func:`load_body_model`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import MotionkitError, ParameterError
from ..rotations import axis_angle_to_quat, quat_to_matrix
from .kinematics import forward_kinematics
from .model_files import BodyModel, _read_npz, load_body_model
from .safe_pickle import safe_load_pickle, to_array

__all__ = ["SkinningModel", "load_skinning_model", "world_rotations", "lbs_vertices", "SKINNING_KEYS"]

#: Keys a body-model file needs for skinning (the official SMPL/SMPL-H/SMPL-X names).
SKINNING_KEYS = ("v_template", "shapedirs", "posedirs", "J_regressor", "weights", "kintree_table", "f")
# Frames skinned at once: keeps the (frames, V, 9) blended rotations near 40 MB for SMPL-X.
_BLOCK_FRAMES = 64


@dataclass(frozen=True)
class SkinningModel:
    """Everything linear blend skinning needs, float64.

    Attributes
    ----------
    joints_model : BodyModel
        Parents, rest joints and joint shape directions (see :func:`load_body_model`).
    v_template : np.ndarray, shape (V, 3)
    shapedirs : np.ndarray, shape (V, 3, K)
        Shape directions only (SMPL-X expression directions left out).
    posedirs : np.ndarray, shape (V, 3, 9 (J - 1))
    weights : np.ndarray, shape (V, J)
        Skinning weights.
    j_regressor : np.ndarray, shape (J, V)
    faces : np.ndarray, shape (F, 3), int64
    """

    joints_model: BodyModel
    v_template: np.ndarray
    shapedirs: np.ndarray
    posedirs: np.ndarray
    weights: np.ndarray
    j_regressor: np.ndarray
    faces: np.ndarray

    @property
    def num_vertices(self) -> int:
        return self.v_template.shape[0]

    @property
    def num_joints(self) -> int:
        return self.joints_model.num_joints


def _raw_arrays(path: Path) -> dict:
    if path.suffix == ".npz":
        return _read_npz(path, SKINNING_KEYS)
    raw = safe_load_pickle(path)
    return raw if isinstance(raw, dict) else {}


def load_skinning_model(path) -> SkinningModel:
    """Read a user's SMPL / SMPL-H / SMPL-X ``.pkl`` or ``.npz`` for skinning.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    SkinningModel

    Raises
    ------
    motionkit.MotionkitError
        Missing or unreadable file, or a file without the keys of
        :data:`SKINNING_KEYS` or with inconsistent shapes (the message names
        the file and the expected keys).
    """
    path = Path(path)
    joints_model = load_body_model(path)  # validates the file and the joint keys
    raw = _raw_arrays(path)
    missing = [key for key in SKINNING_KEYS if key not in raw]
    if missing:
        raise MotionkitError(
            f"body model {path} lacks {', '.join(missing)}; skinning needs the keys {', '.join(SKINNING_KEYS)}"
        )
    arrays = {key: to_array(raw[key]) for key in SKINNING_KEYS}
    num_vertices, num_joints = joints_model.num_vertices, joints_model.num_joints
    expected = {
        "posedirs": (num_vertices, 3, 9 * (num_joints - 1)),
        "weights": (num_vertices, num_joints),
    }
    for key, shape in expected.items():
        if arrays[key].shape != shape:
            raise MotionkitError(f"body model {path}: {key} has shape {arrays[key].shape}, expected {shape}")
    faces = np.asarray(arrays["f"]).astype(np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.min() < 0 or faces.max() >= num_vertices:
        raise MotionkitError(f"body model {path}: f must be (F, 3) vertex indices below {num_vertices}")
    num_shape = joints_model.num_shape_coeffs
    return SkinningModel(
        joints_model=joints_model,
        v_template=arrays["v_template"].astype(np.float64),
        shapedirs=arrays["shapedirs"].astype(np.float64).reshape(num_vertices, 3, -1)[:, :, :num_shape],
        posedirs=arrays["posedirs"].astype(np.float64),
        weights=arrays["weights"].astype(np.float64),
        j_regressor=to_array(raw["J_regressor"]).astype(np.float64),
        faces=faces,
    )


def world_rotations(local: np.ndarray, parents) -> np.ndarray:
    """World rotation matrices ``G_j = G_parent(j) R_j`` of a kinematic tree.

    Parameters
    ----------
    local : np.ndarray, shape (T, J, 3, 3)
        Local rotation matrices (joint 0: global orientation).
    parents : array_like of int, shape (J,)
        Parents before children, root ``-1``.

    Returns
    -------
    np.ndarray, shape (T, J, 3, 3)
    """
    world = np.empty_like(local)
    world[:, 0] = local[:, 0]
    for joint in range(1, local.shape[1]):  # over joints (<= 55), never over frames
        np.matmul(world[:, parents[joint]], local[:, joint], out=world[:, joint])
    return world


def _pose_matrices(poses, num_joints: int) -> np.ndarray:
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim == 2 and poses.shape[1] == 3 * num_joints:
        poses = poses.reshape(len(poses), num_joints, 3)
    if poses.ndim != 3 or poses.shape[1:] != (num_joints, 3):
        raise ParameterError(
            f"poses must have shape (T, {3 * num_joints}) or (T, {num_joints}, 3) axis-angle, got {poses.shape}"
        )
    if not np.all(np.isfinite(poses)):
        raise ParameterError("poses contains NaN or inf values")
    return quat_to_matrix(axis_angle_to_quat(poses))


def lbs_vertices(model: SkinningModel, poses, *, betas=None, translation=None):
    """Posed mesh vertices and joints of a pose sequence (``smplx`` ``lbs`` in numpy, float64).

    Parameters
    ----------
    model : SkinningModel
    poses : array_like, shape (T, 3 J) or (T, J, 3)
        Axis-angle (radians) of all ``J`` model joints (SMPL 24, SMPL-H 52,
        SMPL-X 55), joint 0 = global orientation.
    betas : array_like, shape (B,), optional
        Shape coefficients (``B <= K``; missing ones are zero).
    translation : array_like, shape (T, 3), optional
        ``transl`` in metres.

    Returns
    -------
    vertices : np.ndarray, shape (T, V, 3), float64
    joints : np.ndarray, shape (T, J, 3), float64
        Forward-kinematics joints (``smplx`` ``joints[:, :J]``).
    """
    matrices = _pose_matrices(poses, model.num_joints)
    num_frames = len(matrices)
    betas = np.zeros(0) if betas is None else np.asarray(betas, dtype=np.float64).reshape(-1)
    model.joints_model.rest_joints(betas)  # validates the count and finiteness of betas
    v_shaped = model.v_template + model.shapedirs[:, :, : len(betas)] @ betas
    rest = model.j_regressor @ v_shaped  # smplx regresses the joints from the shaped mesh
    parents = model.joints_model.parents
    joints = forward_kinematics(matrices, rest_joints=rest, parents=parents, translation=translation)
    world = world_rotations(matrices, parents)
    vertices = np.empty((num_frames, model.num_vertices, 3))
    posedirs = model.posedirs.reshape(-1, model.posedirs.shape[2])
    for start in range(0, num_frames, _BLOCK_FRAMES):  # memory blocks of many frames each
        block = slice(start, start + _BLOCK_FRAMES)
        pose_feature = (matrices[block, 1:] - np.eye(3)).reshape(len(world[block]), -1)
        v_posed = v_shaped + (pose_feature @ posedirs.T).reshape(-1, model.num_vertices, 3)
        # Blend the rotations and the translations p_j - G_j J_j over joints.
        blended = model.weights @ world[block].reshape(-1, model.num_joints, 9)
        offsets = joints[block] - np.einsum("tjab,jb->tja", world[block], rest)
        if translation is not None:
            offsets = offsets - np.asarray(translation, dtype=np.float64)[block, None, :]
        blended_offsets = model.weights @ offsets
        rotated = np.einsum("tvab,tvb->tva", blended.reshape(-1, model.num_vertices, 3, 3), v_posed)
        vertices[block] = rotated + blended_offsets
    if translation is not None:
        vertices += np.asarray(translation, dtype=np.float64)[:, None, :]
    return vertices, joints
