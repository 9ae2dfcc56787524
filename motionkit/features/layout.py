"""Named layout of the 263 HumanML3D channels, so nobody slices by magic numbers.

For ``J`` joints the representation has ``8 + 9 (J - 1) + 3 J`` channels
(263 for J = 22), in this order (``motion_representation.ipynb``):

=======================  =========  ==================================================
name                     channels   content
=======================  =========  ==================================================
``root_rot_velocity``    0:1        half-angle (rad/frame) of the heading change, about +y
``root_linear_velocity`` 1:3        root x, z velocity (m/frame) in the heading frame
``root_height``          3:4        root y (m)
``ric_positions``        4:67       21 joints x 3, root-relative, heading-aligned (m)
``rotations_6d``         67:193     21 joints x 6, IK swing rotations (first two columns)
``local_velocities``     193:259    22 joints x 3 (m/frame) in the heading frame
``foot_contacts``        259:263    left ankle, left toe, right ankle, right toe (0/1)
=======================  =========  ==================================================
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from ..exceptions import ParameterError
from ..skeleton import HML_NUM_JOINTS

HML263_DIM = 8 + 9 * (HML_NUM_JOINTS - 1) + 3 * HML_NUM_JOINTS

ROOT_ROT_VELOCITY = slice(0, 1)
ROOT_LINEAR_VELOCITY = slice(1, 3)
ROOT_HEIGHT = slice(3, 4)
RIC_POSITIONS = slice(4, 67)
ROTATIONS_6D = slice(67, 193)
LOCAL_VELOCITIES = slice(193, 259)
FOOT_CONTACTS = slice(259, 263)

#: Mapping of channel-group name to its slice of the 263 channels, in order.
HML263_LAYOUT = MappingProxyType(
    {
        "root_rot_velocity": ROOT_ROT_VELOCITY,
        "root_linear_velocity": ROOT_LINEAR_VELOCITY,
        "root_height": ROOT_HEIGHT,
        "ric_positions": RIC_POSITIONS,
        "rotations_6d": ROTATIONS_6D,
        "local_velocities": LOCAL_VELOCITIES,
        "foot_contacts": FOOT_CONTACTS,
    }
)

#: Trailing shape of each group once unpacked by :func:`split_hml263`.
_GROUP_SHAPES = {
    "root_rot_velocity": (),
    "root_linear_velocity": (2,),
    "root_height": (),
    "ric_positions": (HML_NUM_JOINTS - 1, 3),
    "rotations_6d": (HML_NUM_JOINTS - 1, 6),
    "local_velocities": (HML_NUM_JOINTS, 3),
    "foot_contacts": (4,),
}


def split_hml263(features: np.ndarray) -> dict:
    """Unpack ``(..., T, 263)`` features into named arrays.

    Returns
    -------
    dict
        ``root_rot_velocity (..., T)``, ``root_linear_velocity (..., T, 2)``,
        ``root_height (..., T)``, ``ric_positions (..., T, 21, 3)``,
        ``rotations_6d (..., T, 21, 6)``, ``local_velocities (..., T, 22, 3)``,
        ``foot_contacts (..., T, 4)``; views into ``features`` where possible.
    """
    try:
        features = np.asarray(features)
    except (TypeError, ValueError) as error:  # ragged nested lists
        raise ParameterError(f"features must be an array of shape (..., T, {HML263_DIM}) ({error})") from None
    if features.ndim < 2 or features.shape[-1] != HML263_DIM:
        raise ParameterError(f"features must have shape (..., T, {HML263_DIM}), got {features.shape}")
    lead = features.shape[:-1]
    return {
        name: features[..., group].reshape(lead + _GROUP_SHAPES[name])
        for name, group in HML263_LAYOUT.items()
    }
