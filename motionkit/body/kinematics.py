"""Forward kinematics of SMPL-family bodies from rest joints, parents and rotations (numpy).

SMPL / SMPL-H / SMPL-X joint positions do not depend on skinning or pose blend
shapes: joint ``i`` of the posed body is the translation of its world
transform, built along the kinematic tree from the local transforms
``[R_i | J_i - J_parent(i)]`` (root: ``[R_0 | J_0]``), then ``+ transl``.
This is exactly ``smplx``'s ``batch_rigid_transform`` without the mesh.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..rotations import axis_angle_to_quat, quat_to_matrix
from ..util import valid_finite
from .rest import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24

__all__ = ["forward_kinematics", "smpl_joints", "smplx_body_joints", "smplh_joints", "SMPLH_PARENTS_52"]

#: SMPL-H kinematic tree (``kintree_table[0]`` of the official files): the 22
#: SMPL body joints, then 15 left-hand joints on the left wrist (20) and 15
#: right-hand joints on the right wrist (21), three per finger.
SMPLH_PARENTS_52 = np.array(
    list(SMPL_PARENTS_24[:22])
    + [20, 22, 23, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35]
    + [21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50],
    dtype=np.int64,
)


def _valid_parents(parents, num_joints: int) -> np.ndarray:
    parents = np.asarray(parents, dtype=np.int64).reshape(-1)
    if len(parents) < num_joints:
        raise ParameterError(f"parents must list at least {num_joints} joints, got {len(parents)}")
    parents = parents[:num_joints]
    if parents[0] != -1 or np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, num_joints)):
        raise ParameterError(
            "parents must have parents[0] == -1 and every other parent listed before its child, "
            f"got {parents.tolist()}"
        )
    return parents


def forward_kinematics(rotations, *, rest_joints, parents, translation=None) -> np.ndarray:
    """World joint positions of a posed kinematic tree.

    Parameters
    ----------
    rotations : array_like, shape (T, J, 3) or (T, J, 3, 3)
        Local joint rotations per frame: axis-angle vectors (radians) or
        rotation matrices.  Joint 0 is the global orientation.
    rest_joints : array_like, shape (J, 3)
        Rest-pose joint positions (metres), e.g. ``SMPL_MALE_REST_JOINTS``.
        More rows than ``J`` are allowed; the first ``J`` are used.
    parents : array_like of int, shape (J,)
        Parent index of each joint, ``-1`` for the root; parents come before
        their children (true for SMPL, SMPL-H and SMPL-X).
    translation : array_like, shape (T, 3), optional
        Global translation added to every joint (SMPL's ``transl``), metres.

    Returns
    -------
    np.ndarray, shape (T, J, 3), float64
        Joint positions, ``p_0 = J_0 + transl``,
        ``p_i = p_parent + G_parent (J_i - J_parent)``, ``G_i = G_parent R_i``.
    """
    rotations = np.asarray(rotations, dtype=np.float64)
    if rotations.ndim == 3 and rotations.shape[-1] == 3:
        # Via quaternions: same matrices as Rodrigues to 1e-15, and about twice
        # as fast on large batches (no batched skew-matrix products).
        matrices = quat_to_matrix(axis_angle_to_quat(rotations))
    elif rotations.ndim == 4 and rotations.shape[-2:] == (3, 3):
        matrices = rotations
    else:
        raise ParameterError(
            f"rotations must have shape (T, J, 3) (axis-angle) or (T, J, 3, 3), got {rotations.shape}"
        )
    num_frames, num_joints = matrices.shape[:2]
    valid_finite(rotations, "rotations")
    rest = np.asarray(rest_joints, dtype=np.float64)
    if rest.ndim != 2 or rest.shape[1] != 3 or rest.shape[0] < num_joints:
        raise ParameterError(f"rest_joints must have shape ({num_joints}, 3) or more rows, got {rest.shape}")
    rest = rest[:num_joints]
    parents = _valid_parents(parents, num_joints)

    offsets = rest - rest[np.maximum(parents, 0)]
    has_child = np.zeros(num_joints, dtype=bool)
    has_child[parents[1:]] = True

    # Joint-major buffers keep every per-joint slice contiguous, which makes the
    # batched 3x3 products about twice as fast as frame-major slices.
    local = np.ascontiguousarray(np.moveaxis(matrices, 1, 0))
    world = np.empty_like(local)
    joint_major = np.empty((num_joints, num_frames, 3))
    joint_major[0] = rest[0]
    world[0] = local[0]
    for joint in range(1, num_joints):
        parent = parents[joint]
        # Rotating the rest bone by the parent's world rotation places the child.
        np.add(joint_major[parent], world[parent] @ offsets[joint], out=joint_major[joint])
        if has_child[joint]:  # leaves need no world rotation
            np.matmul(world[parent], local[joint], out=world[joint])
    positions = np.ascontiguousarray(np.moveaxis(joint_major, 0, 1))
    if translation is not None:
        translation = np.asarray(translation, dtype=np.float64)
        if translation.shape != (num_frames, 3):
            raise ParameterError(f"translation must have shape ({num_frames}, 3), got {translation.shape}")
        valid_finite(translation, "translation")
        positions += translation[:, None, :]
    return positions


def _poses_as_axis_angle(poses, num_joints: int, name: str) -> np.ndarray:
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim == 2 and poses.shape[1] >= 3 * num_joints and poses.shape[1] % 3 == 0:
        poses = poses.reshape(len(poses), -1, 3)
    if poses.ndim != 3 or poses.shape[2] != 3 or poses.shape[1] < num_joints:
        raise ParameterError(
            f"{name} must have shape (T, {3 * num_joints}) or (T, {num_joints}, 3) axis-angle, got {poses.shape}"
        )
    return poses[:, :num_joints]


def smpl_joints(poses, *, translation=None, rest_joints=SMPL_MALE_REST_JOINTS, parents=SMPL_PARENTS_24) -> np.ndarray:
    """The 24 SMPL joints of a pose sequence.

    Parameters
    ----------
    poses : array_like, shape (T, 72) or (T, 24, 3)
        SMPL axis-angle poses (radians), joint 0 = global orientation.
    translation : array_like, shape (T, 3), optional
        SMPL ``transl`` in metres (for AIST++: ``smpl_trans / smpl_scaling``).
    rest_joints : array_like, shape (24, 3)
        Rest joints; the default is the embedded SMPL MALE, betas = 0.
    parents : array_like of int, shape (24,)

    Returns
    -------
    np.ndarray, shape (T, 24, 3), float64
        Joint positions in metres (same as ``smplx.SMPL(...).joints[:, :24]``).
    """
    return forward_kinematics(
        _poses_as_axis_angle(poses, 24, "poses"), rest_joints=rest_joints, parents=parents, translation=translation
    )


def smplx_body_joints(poses, *, rest_joints, parents=SMPL_PARENTS_24[:22], translation=None) -> np.ndarray:
    """The first 22 (body) joints of an SMPL-X (or SMPL-H) pose sequence.

    Parameters
    ----------
    poses : array_like, shape (T, 165) or (T, 55, 3) (any width >= 66 works)
        SMPL-X axis-angle poses: ``[0:3]`` global orientation, ``[3:66]`` the
        21 body joints; jaw, eyes and hands do not move body joints.
    rest_joints : array_like, shape (>= 22, 3)
        SMPL-X rest joints (shape dependent: see :func:`load_body_model`).
    parents : array_like of int, shape (22,)
        Body tree; the first 22 SMPL-X parents equal SMPL's.
    translation : array_like, shape (T, 3), optional
        ``transl`` in metres.

    Returns
    -------
    np.ndarray, shape (T, 22, 3), float64
    """
    return forward_kinematics(
        _poses_as_axis_angle(poses, 22, "poses"), rest_joints=rest_joints, parents=parents, translation=translation
    )


def smplh_joints(poses, *, rest_joints, parents=SMPLH_PARENTS_52, translation=None, num_joints: int = 52) -> np.ndarray:
    """The joints of an SMPL-H pose sequence (AMASS's body model).

    Parameters
    ----------
    poses : array_like, shape (T, 156) or (T, 52, 3)
        SMPL-H axis-angle poses (radians): ``[0:3]`` root orientation,
        ``[3:66]`` the 21 body joints, ``[66:156]`` the 30 hand joints
        (left hand first), the layout of AMASS ``poses``.  ``3 * num_joints``
        columns are enough.
    rest_joints : array_like, shape (52, 3)
        Rest joints for the subject's shape, e.g.
        ``load_body_model(".../male/model.npz").rest_joints(betas[:10])``.
    parents : array_like of int, shape (52,)
        Kinematic tree; default :data:`SMPLH_PARENTS_52`.
    translation : array_like, shape (T, 3), optional
        AMASS ``trans`` in metres.
    num_joints : int
        Compute only the first ``num_joints`` joints (22 = the body, which the
        hands cannot move; 52 = all).

    Returns
    -------
    np.ndarray, shape (T, num_joints, 3), float64
        The same positions as ``human_body_prior``'s ``BodyModel(...).Jtr``
        and ``smplx.SMPLH(...).joints[:, :52]`` (joints do not depend on
        skinning, pose blend shapes or DMPLs).
    """
    if not 1 <= num_joints <= 52:
        raise ParameterError(f"num_joints must be in 1..52, got {num_joints}")
    return forward_kinematics(
        _poses_as_axis_angle(poses, num_joints, "poses"),
        rest_joints=rest_joints,
        parents=np.asarray(parents)[:num_joints],
        translation=translation,
    )
