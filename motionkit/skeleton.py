"""Skeleton constants as named data: joint names, parents, chains and offsets.

Conventions
-----------
Positions are in metres, y-up.  The first 22 joints of SMPL, SMPL-H and SMPL-X
share names, order and parents, so ``joints[:, :22]`` of any of them is the
HumanML3D body (``smplx/joint_names.py``; ``HumanML3D/paramUtil.py``).
"""

from __future__ import annotations

import numpy as np

#: SMPL's 24 joints, in model order.
SMPL_JOINT_NAMES = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee",
    "spine2", "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot",
    "neck", "left_collar", "right_collar", "head", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hand", "right_hand",
)

#: Parent of each SMPL joint (``kintree_table[0]`` of the model, root = -1).
SMPL_PARENTS = np.array(
    [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21],
    dtype=np.int64,
)

#: Number of body joints of HumanML3D: the first 22 SMPL / SMPL-H / SMPL-X joints.
HML_NUM_JOINTS = 22
#: Names of those 22 joints (BVH export, CLI reports).
HML_JOINT_NAMES = SMPL_JOINT_NAMES[:HML_NUM_JOINTS]

#: HumanML3D's kinematic chains (``paramUtil.t2m_kinematic_chain``): right leg,
#: left leg, spine to head, right arm, left arm.  The arm chains start at
#: spine3 (joint 9).
T2M_KINEMATIC_CHAIN = (
    (0, 2, 5, 8, 11),
    (0, 1, 4, 7, 10),
    (0, 3, 6, 9, 12, 15),
    (9, 14, 17, 19, 21),
    (9, 13, 16, 18, 20),
)

#: Parents of the 22 HumanML3D joints, implied by :data:`T2M_KINEMATIC_CHAIN`:
#: the first 22 entries of :data:`SMPL_PARENTS` (a view of it, not another copy),
#: which are also SMPL-H's and SMPL-X's.
T2M_PARENTS = SMPL_PARENTS[:HML_NUM_JOINTS]
SMPL_PARENTS.setflags(write=False)

#: Rest direction of every bone in HumanML3D's canonical frame
#: (``paramUtil.t2m_raw_offsets``): +y up, +z forward, +x the body's left.
T2M_RAW_OFFSETS = np.array(
    [
        [0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0],
        [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1],
        [0, 1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0],
        [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
    ],
    dtype=np.float64,
)

#: Bone lengths (metres) of the HumanML3D target skeleton: the distance of each
#: joint to its parent on frame 0 of AMASS clip 000021 (``example_id`` of
#: ``motion_representation.ipynb``), rounded to float32 as the reference does.
#: Derived once from ``HumanML3D/joints/000021.npy``; see docs/representation.md.
HML_TARGET_BONE_LENGTHS = np.array(
    [
        0.0, 0.10307393223047256, 0.10988342016935349, 0.13156823813915253,
        0.3936232626438141, 0.3901881277561188, 0.14319021999835968,
        0.4324330985546112, 0.42564353346824646, 0.05736473575234413,
        0.14338184893131256, 0.14941902458667755, 0.21936005353927612,
        0.13748674094676971, 0.14338286221027374, 0.1030392199754715,
        0.13161404430866241, 0.12298443913459778, 0.25683990120887756,
        0.26309171319007874, 0.26601195335388184, 0.2698764503002167,
    ],
    dtype=np.float64,
)

#: Target-skeleton bone vectors (22, 3): length x rest direction
#: (``Skeleton.get_offsets_joints`` of the reference).
HML_TARGET_OFFSETS = HML_TARGET_BONE_LENGTHS[:, None] * T2M_RAW_OFFSETS

#: Joints that define the body's facing direction, in the reference's order:
#: right hip, left hip, right shoulder, left shoulder.
FACE_JOINTS = (2, 1, 17, 16)
#: Left foot (ankle, toe) and right foot joints used for contact labels.
LEFT_FOOT_JOINTS = (7, 10)
RIGHT_FOOT_JOINTS = (8, 11)
#: Right knee and right ankle: their bones (thigh, shin) give the leg length
#: used to scale the root trajectory when retargeting.
LEG_LENGTH_JOINTS = (5, 8)

#: Left/right joint pairs of the 22-joint body (for mirroring).
HML_LEFT_RIGHT_PAIRS = ((1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21))


def bone_lengths(joints, parents=T2M_PARENTS):
    """Length of every bone, ``(..., J)`` with 0 for the root.

    Parameters
    ----------
    joints : np.ndarray or torch.Tensor, shape (..., J, 3)
        Joint positions in metres.  A tensor stays on its device, keeps its
        dtype and its gradient (which is infinite for a zero-length bone).
    parents : array of int, shape (J,)
        Parent index of each joint, -1 for the root.

    Returns
    -------
    np.ndarray (float64) or torch.Tensor (the input's dtype), shape (..., J)
    """
    from ._array_api import namespace, take

    xp, is_numpy = namespace(joints)
    parents = np.asarray(parents)
    if is_numpy:
        joints = np.asarray(joints)
        if not np.issubdtype(joints.dtype, np.floating):
            joints = joints.astype(np.float64)
    bones = joints[..., 1:, :] - take(xp, joints, parents[1:], axis=-2)
    lengths = xp.sqrt(xp.sum(bones * bones, axis=-1))
    lengths = xp.concat([xp.zeros_like(lengths[..., :1]), lengths], axis=-1)
    # numpy: computed in the input's precision, returned as float64.
    return xp.astype(lengths, xp.float64) if is_numpy else lengths

#: Parent of each of the 55 SMPL-X joints (``kintree_table[0]`` of ``SMPLX_NEUTRAL_2020.npz``, root = -1):
#: the 22 body joints, jaw (22) and the eyes (23, 24) on the head, then 15 left-hand joints on the
#: left wrist (20) and 15 right-hand joints on the right wrist (21), three per finger
#: (vchoutas/smplx ``joint_names.py``; the BEAT2 / EMAGE ``poses`` layout).
SMPLX_PARENTS = np.array(
    list(SMPL_PARENTS[:22]) + [15, 15, 15]
    + [20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38]
    + [21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53],
    dtype=np.int64,
)
SMPLX_PARENTS.setflags(write=False)
#: Number of SMPL-X joints (``poses`` of BEAT2 / EMAGE have 3 x 55 = 165 columns).
SMPLX_NUM_JOINTS = 55
