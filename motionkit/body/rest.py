"""The embedded default rest skeleton: SMPL MALE, zero shape (what AIST++ was fitted with).

The values are the public rest offsets ``J_i - J_parent(i)`` of the SMPL MALE
model at ``betas = 0`` (Stanford-TML/EDGE ``vis.py::smpl_offsets``, equal to the
offsets smpl2bvh prints from the SMPL MALE model) plus the male rest pelvis
``J_0``.  With them AIST++ converts exactly without any model file: the SMPL
joint positions depend only on the rest joints, the kinematic tree and the
rotations (no skinning, no pose blend shapes).
"""

from __future__ import annotations

import numpy as np

from ..skeleton import SMPL_PARENTS

# A private read-only copy, so that the defaults of the FK functions cannot be
# changed by a caller mutating the shared constant.
SMPL_PARENTS_24 = np.array(SMPL_PARENTS, dtype=np.int64)

#: Rest pelvis position of SMPL MALE at betas = 0, metres.
SMPL_MALE_REST_PELVIS = np.array([-0.00217368, -0.24078918, 0.02858379])

#: Rest bone vectors ``J_i - J_parent(i)`` of SMPL MALE at betas = 0, metres
#: (row 0 is zero: the root has no parent).
SMPL_MALE_REST_OFFSETS = np.array(
    [
        [0.0, 0.0, 0.0],
        [0.05858135, -0.08228004, -0.01766408],
        [-0.06030973, -0.09051332, -0.01354254],
        [0.00443945, 0.12440352, -0.03838522],
        [0.04345142, -0.38646945, 0.008037],
        [-0.04325663, -0.38368791, -0.00484304],
        [0.00448844, 0.1379564, 0.02682033],
        [-0.01479032, -0.42687458, -0.037428],
        [0.01905555, -0.4200455, -0.03456167],
        [-0.00226458, 0.05603239, 0.00285505],
        [0.04105436, -0.06028581, 0.12204243],
        [-0.03483987, -0.06210566, 0.13032329],
        [-0.0133902, 0.21163553, -0.03346758],
        [0.07170245, 0.11399969, -0.01889817],
        [-0.08295366, 0.11247234, -0.02370739],
        [0.01011321, 0.08893734, 0.05040987],
        [0.12292141, 0.04520509, -0.019046],
        [-0.11322832, 0.04685326, -0.00847207],
        [0.2553319, -0.01564902, -0.02294649],
        [-0.26012748, -0.01436928, -0.03126873],
        [0.26570925, 0.01269811, -0.00737473],
        [-0.26910836, 0.00679372, -0.00602676],
        [0.08669055, -0.01063603, -0.01559429],
        [-0.0887537, -0.00865157, -0.01010708],
    ]
)


def _joints_from_offsets(pelvis: np.ndarray, offsets: np.ndarray, parents: np.ndarray) -> np.ndarray:
    joints = np.zeros_like(offsets)
    joints[0] = pelvis
    for index in range(1, len(parents)):  # parents precede children in SMPL order
        joints[index] = joints[parents[index]] + offsets[index]
    return joints


#: Rest joint positions (24, 3) of SMPL MALE at betas = 0, metres, y-up.
SMPL_MALE_REST_JOINTS = _joints_from_offsets(SMPL_MALE_REST_PELVIS, SMPL_MALE_REST_OFFSETS, SMPL_PARENTS_24)
SMPL_MALE_REST_JOINTS.setflags(write=False)
SMPL_PARENTS_24.setflags(write=False)
