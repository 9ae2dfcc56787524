"""SMPL rotations from the IK rotations of the HumanML3D 263 representation (the fit's warm start).

The 263's ``rotations_6d`` are swing rotations: bone ``c`` turns HumanML3D's
axis-aligned rest direction ``u_c`` (``T2M_RAW_OFFSETS``) onto its observed
direction, relative to its parent bone's swing (or to the heading rotation
for bones leaving the pelvis).  Chaining them gives each bone's world swing
``S_c``; the SMPL joint ``k`` whose bone is ``c`` then gets the world rotation
``S_c C_c``, where the constant ``C_c`` turns SMPL's rest bone direction onto
``u_c``.  The pelvis takes the heading (a pure yaw), leaves their parent's
rotation.  No twist about a bone is recovered (swing only): that is what the
least-squares fit and its smoothness term are for.

Only the public functions of :mod:`motionkit.features` are used, with
``variant="fixed"``: its heading uses the hips in the right order and its IK
chains follow the SMPL tree.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..features import canonical_positions, joints_to_hml263, recover_root, split_hml263
from ..rotations import cont6d_to_matrix, qbetween, quat_to_matrix
from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS, T2M_RAW_OFFSETS

__all__ = ["hml263_warm_start", "BONE_OF_JOINT"]

#: The bone (named by its child joint) that orients each of the 22 joints;
#: -1: the pelvis (heading), 0: a leaf (keeps its parent's rotation).
BONE_OF_JOINT = np.array([-1, 4, 5, 6, 7, 8, 9, 10, 11, 12, 0, 0, 15, 16, 17, 0, 18, 19, 20, 21, 0, 0])


def _world_swings(features: np.ndarray) -> np.ndarray:
    """World swing matrices ``(T, 22, 3, 3)`` of the bones (index = child joint; 0 = heading)."""
    local = cont6d_to_matrix(split_hml263(features)["rotations_6d"].astype(np.float64))
    half_angle, _ = recover_root(features, variant="fixed")
    swings = np.empty((len(features), HML_NUM_JOINTS, 3, 3))
    yaw = np.outer(2.0 * half_angle.reshape(-1), (0.0, 1.0, 0.0))  # about +y
    swings[:, 0] = Rotation.from_rotvec(yaw).as_matrix()  # world -> heading frame
    for bone in range(1, HML_NUM_JOINTS):  # parents first; bones from the pelvis hang on the heading
        swings[:, bone] = swings[:, T2M_PARENTS[bone] if T2M_PARENTS[bone] > 0 else 0] @ local[:, bone - 1]
    return swings


def hml263_warm_start(joints: np.ndarray, rest_joints: np.ndarray):
    """Swing-only SMPL pose and translation of a joint motion, from its 263 IK rotations.

    Parameters
    ----------
    joints : np.ndarray, shape (T, 22, 3)
        Joint positions, metres, y-up, SMPL order, T >= 2.
    rest_joints : np.ndarray, shape (>= 22, 3)
        Rest joints of the body to pose.

    Returns
    -------
    poses : np.ndarray, shape (T, 22, 3)
        Local axis-angle rotations (radians).
    translation : np.ndarray, shape (T, 3)
        SMPL ``transl`` placing the pelvis on the input's.
    """
    features = joints_to_hml263(joints, variant="fixed", check_up_axis=False)
    swings = _world_swings(features.astype(np.float64))
    swings = np.concatenate([swings, swings[-1:]])  # the 263 drops the last frame
    world = np.empty_like(swings)
    world[:, 0] = np.swapaxes(swings[:, 0], -1, -2)  # body orientation = inverse heading rotation
    rest = np.asarray(rest_joints, dtype=np.float64)[:HML_NUM_JOINTS]
    for joint in range(1, HML_NUM_JOINTS):
        bone = BONE_OF_JOINT[joint]
        if bone == 0:
            world[:, joint] = world[:, T2M_PARENTS[joint]]
            continue
        correction = quat_to_matrix(qbetween(rest[bone] - rest[joint], T2M_RAW_OFFSETS[bone]))
        world[:, joint] = swings[:, bone] @ correction
    # The 263 lives in its canonical frame: turned by a yaw (and shifted) from the input's.
    source = joints[0, 1:] - joints[0, T2M_PARENTS[1:]]
    canonical = canonical_positions(joints, variant="fixed", check_up_axis=False)[0]
    turn, _ = Rotation.align_vectors(source, canonical[1:] - canonical[T2M_PARENTS[1:]])
    world = turn.as_matrix() @ world
    local = np.swapaxes(world[:, T2M_PARENTS[1:]], -1, -2) @ world[:, 1:]
    matrices = np.concatenate([world[:, :1], local], axis=1)
    poses = Rotation.from_matrix(matrices.reshape(-1, 3, 3)).as_rotvec().reshape(matrices.shape[:-1])
    return poses, joints[:, 0] - rest[0]
