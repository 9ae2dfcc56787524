"""Named layout of the 263 HumanML3D channels (and of any skeleton's), so nobody slices by magic numbers.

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

:func:`layout` gives the same seven groups for any
:class:`~motionkit.skeleton_spec.SkeletonSpec` (KIT-ML 251, body + hands 623).
"""

from __future__ import annotations

import functools
from types import MappingProxyType

import numpy as np

from ..exceptions import ParameterError
from ..skeleton import HML_NUM_JOINTS
from ..skeleton_spec import HML22, SkeletonSpec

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


@functools.lru_cache(maxsize=16)
def layout(spec: SkeletonSpec = HML22) -> MappingProxyType:
    """The seven named channel groups of ``spec``'s features, in order (a read-only mapping of slices).

    For J joints: root 0:4, RIC ``4 : 4 + 3 (J - 1)``, 6D rotations
    ``6 (J - 1)``, local velocities ``3 J``, 4 foot contacts.  The 22-joint
    layout is :data:`HML263_LAYOUT` itself.

    >>> from motionkit.skeleton_spec import BODY_HANDS52, KIT21
    >>> layout(KIT21)["foot_contacts"], layout(BODY_HANDS52)["rotations_6d"]
    (slice(247, 251, None), slice(157, 463, None))
    """
    if spec.n_joints == HML_NUM_JOINTS:
        return HML263_LAYOUT
    sizes = {"root_rot_velocity": 1, "root_linear_velocity": 2, "root_height": 1,
             "ric_positions": 3 * (spec.n_joints - 1), "rotations_6d": 6 * (spec.n_joints - 1),
             "local_velocities": 3 * spec.n_joints, "foot_contacts": 4}
    groups, start = {}, 0
    for name, size in sizes.items():
        groups[name] = slice(start, start + size)
        start += size
    return MappingProxyType(groups)


def group_shapes(spec: SkeletonSpec = HML22) -> dict:
    """Trailing shape of each group of ``spec`` once unpacked by :func:`split_features`."""
    n = spec.n_joints
    return {"root_rot_velocity": (), "root_linear_velocity": (2,), "root_height": (),
            "ric_positions": (n - 1, 3), "rotations_6d": (n - 1, 6), "local_velocities": (n, 3),
            "foot_contacts": (4,)}


def split_features(features, spec: SkeletonSpec = HML22) -> dict:
    """Unpack ``(..., T, spec.dim)`` features into named arrays (:func:`split_hml263` for any skeleton)."""
    try:
        features = np.asarray(features)
    except (TypeError, ValueError) as error:  # ragged nested lists
        raise ParameterError(f"features must be an array of shape (..., T, {spec.dim}) ({error})") from None
    if features.ndim < 2 or features.shape[-1] != spec.dim:
        raise ParameterError(f"features must have shape (..., T, {spec.dim}), got {features.shape}")
    lead = features.shape[:-1]
    shapes = group_shapes(spec)
    return {name: features[..., group].reshape(lead + shapes[name]) for name, group in layout(spec).items()}


def body_channels(spec: SkeletonSpec, n_body: int = HML_NUM_JOINTS) -> np.ndarray:
    """Channel indices of ``spec``'s features that belong to its first ``n_body`` joints, in layout order.

    The features of the first ``n_body`` joints of a skeleton whose first
    joints are a body on their own (the 52-joint body + hands starts with
    HumanML3D's 22): root, RIC and rotations of joints ``1 .. n_body - 1``,
    velocities of joints ``0 .. n_body - 1``, the foot contacts.  Motion-X's
    ``transfer_to_body_only_humanml.py`` takes these channels of the 623; the
    result equals :func:`~motionkit.features.joints_to_hml263` of the body
    joints bit for bit (the body's features never read the hands).

    >>> from motionkit.skeleton_spec import BODY_HANDS52
    >>> channels = body_channels(BODY_HANDS52)
    >>> len(channels), int(channels[67]), int(channels[193]), int(channels[-1])
    (263, 157, 463, 622)
    """
    from ..util import valid_int

    groups = layout(spec)
    n_body = valid_int(n_body, name="n_body", minimum=2)
    if n_body > spec.n_joints:
        raise ParameterError(f"n_body must lie in [2, {spec.n_joints}], got {n_body}")
    parts = [np.arange(0, 4),
             np.arange(groups["ric_positions"].start, groups["ric_positions"].start + 3 * (n_body - 1)),
             np.arange(groups["rotations_6d"].start, groups["rotations_6d"].start + 6 * (n_body - 1)),
             np.arange(groups["local_velocities"].start, groups["local_velocities"].start + 3 * n_body),
             np.arange(groups["foot_contacts"].start, groups["foot_contacts"].stop)]
    return np.concatenate(parts)
