"""An independent SMPL-style forward kinematics for tests (per-joint loop with scipy rotations).

Deliberately written differently from ``motionkit.body`` so that the converter
and FK tests do not check motionkit's code against itself.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def reference_fk(poses, rest, parents, transl=None):
    """``p_i = p_parent + G_parent (J_i - J_parent)``, ``G_i = G_parent R_i``.

    Parameters
    ----------
    poses : (T, J, 3) axis-angle; rest : (J, 3) rest joints; parents : (J,) with -1 for the root;
    transl : (T, 3) or None.
    """
    num_frames, num_joints = poses.shape[:2]
    positions = np.zeros((num_frames, num_joints, 3))
    world = [None] * num_joints
    for joint in range(num_joints):
        local = Rotation.from_rotvec(poses[:, joint]).as_matrix()
        parent = parents[joint]
        if parent < 0:
            world[joint] = local
            positions[:, joint] = rest[joint]
        else:
            world[joint] = world[parent] @ local
            positions[:, joint] = positions[:, parent] + np.einsum(
                "tij,j->ti", world[parent], rest[joint] - rest[parent]
            )
    return positions if transl is None else positions + transl[:, None]
