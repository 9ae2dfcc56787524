"""Left/right mirroring of joint positions, 263-dim features and captions.

Reproduces HumanML3D's mirror augmentation (``raw_pose_processing.ipynb``,
``swap_left_right``; data_formats.md §4.1): negate x, then exchange the left
and right joints.  The mirrored copy of clip ``{name}`` is ``M{name}``.

The reference pairs the hand joints of 52-joint SMPL-H data in a scrambled
order (its left index finger 22-24 is exchanged with the right *little*
finger 43-45, its left thumb 34-36 with the right *ring* finger 46-48, ...);
``hands="humanml3d"`` (default) keeps that, ``hands="fixed"`` pairs each
finger with the same finger of the other hand.  Only files with all 52 joints
are affected: the 22 body joints (every HumanML3D output) are paired
correctly in both.
"""

from __future__ import annotations

import re
from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from ..skeleton import HML_LEFT_RIGHT_PAIRS

__all__ = ["mirror_joints", "mirror_hml263", "mirror_features", "mirror_caption", "mirror_caption_lines", "mirror_name",
           "REFERENCE_HAND_PAIRS", "SMPLH_HAND_PAIRS"]

#: Hand joint pairs exchanged by the reference (``left_hand_chain[i]`` <->
#: ``right_hand_chain[i]``), scrambled fingers included.
REFERENCE_HAND_PAIRS = tuple(zip(
    (22, 23, 24, 34, 35, 36, 25, 26, 27, 31, 32, 33, 28, 29, 30),
    (43, 44, 45, 46, 47, 48, 40, 41, 42, 37, 38, 39, 49, 50, 51),
))
#: Same finger, same segment: SMPL-H left hand 22..36 <-> right hand 37..51.
SMPLH_HAND_PAIRS = tuple((22 + k, 37 + k) for k in range(15))
#: SMPL's 24-joint hands (22 = left hand, 23 = right hand).
_SMPL_HAND_PAIRS = ((22, 23),)


def _permutation(num_joints: int, hands: str) -> np.ndarray:
    pairs = list(HML_LEFT_RIGHT_PAIRS)
    if num_joints > 24:
        pairs += REFERENCE_HAND_PAIRS if hands == "humanml3d" else SMPLH_HAND_PAIRS
    elif num_joints >= 24 and hands == "fixed":
        pairs += _SMPL_HAND_PAIRS  # the reference leaves 24-joint hands unswapped
    order = np.arange(num_joints)
    for left, right in pairs:
        if max(left, right) < num_joints:
            order[left], order[right] = right, left
    return order


def mirror_joints(joints, *, hands: Literal["humanml3d", "fixed"] = "humanml3d") -> np.ndarray:
    """Mirror a motion through the body's sagittal plane (x -> -x, left <-> right).

    Parameters
    ----------
    joints : array_like, shape (T, J, 3), J in {22, 24, 52} (any J >= 22)
        Joint positions, SMPL / SMPL-H order, x = the body's lateral axis
        (HumanML3D's y-up frame).
    hands : {"humanml3d", "fixed"}
        Hand joint pairing for J > 24 (see the module docstring).

    Returns
    -------
    np.ndarray, shape (T, J, 3), same dtype
        ``swap_left_right(joints)`` of the reference for ``hands="humanml3d"``.
    """
    if hands not in ("humanml3d", "fixed"):
        raise ParameterError(f"hands must be 'humanml3d' or 'fixed', got {hands!r}")
    joints = np.asarray(joints)
    if joints.ndim != 3 or joints.shape[2] != 3 or joints.shape[1] < 22:
        raise ParameterError(f"joints must have shape (T, J >= 22, 3), got {joints.shape}")
    mirrored = joints[:, _permutation(joints.shape[1], hands)]  # a copy (fancy indexing)
    mirrored[..., 0] *= -1
    return mirrored


def mirror_hml263(features) -> np.ndarray:
    """263-dim features of the mirrored motion, in closed form (no decoding).

    Every channel group maps by a sign flip and the left/right permutation:
    root yaw velocity ``-``, root velocity ``(-x, z)``, height kept, the RIC
    positions and local velocities ``x -> -x`` with joints exchanged, each 6D
    rotation (the first two columns of ``R``) becomes those of ``S R S``
    (``S = diag(-1, 1, 1)``): ``(x, -y, -z), (-x, y, z)``, and the left/right
    foot contacts exchanged.  Mirroring twice gives the input back exactly,
    and :func:`hml263_to_joints` of the result is :func:`mirror_joints` of the
    decoded joints.

    The reference computes ``M{name}`` from mirrored *raw* joints instead, so
    its retargeting puts the target skeleton's right bone lengths on the
    mirrored right side and scales the root by the other leg; this map keeps
    the clip's own bones (measured differences in docs/converters.md).  The
    converter mirrors joints, as the reference does; this function is for
    folders that only hold features.

    Parameters
    ----------
    features : array_like, shape (..., T, 263)

    Returns
    -------
    np.ndarray, same shape and dtype
    """
    from .layout import (FOOT_CONTACTS, LOCAL_VELOCITIES, RIC_POSITIONS, ROOT_LINEAR_VELOCITY,
                         ROOT_ROT_VELOCITY, ROTATIONS_6D)

    features = np.asarray(features)
    if features.ndim < 2 or features.shape[-1] != 263:
        raise ParameterError(f"features must have shape (T, 263), got {features.shape}")
    lead = features.shape[:-1]
    order = _permutation(22, "humanml3d")
    out = features.copy()
    out[..., ROOT_ROT_VELOCITY] *= -1
    out[..., ROOT_LINEAR_VELOCITY.start] *= -1
    ric = features[..., RIC_POSITIONS].reshape(*lead, 21, 3)[..., order[1:] - 1, :] * _NEGATE_X
    rot = features[..., ROTATIONS_6D].reshape(*lead, 21, 2, 3)[..., order[1:] - 1, :, :] * _MIRROR_6D
    velocity = features[..., LOCAL_VELOCITIES].reshape(*lead, 22, 3)[..., order, :] * _NEGATE_X
    out[..., RIC_POSITIONS] = ric.reshape(*lead, 63)
    out[..., ROTATIONS_6D] = rot.reshape(*lead, 126)
    out[..., LOCAL_VELOCITIES] = velocity.reshape(*lead, 66)
    contacts = features[..., FOOT_CONTACTS]  # (left ankle, left toe, right ankle, right toe)
    out[..., FOOT_CONTACTS] = contacts[..., [2, 3, 0, 1]]
    return out


def mirror_features(features, spec=None) -> np.ndarray:
    """Features of any skeleton's mirrored motion, in closed form (:func:`mirror_hml263` for any spec).

    The same sign flips as :func:`mirror_hml263`, with ``spec.left_right_pairs``
    exchanged: for the 52-joint body + hands each finger goes to the same
    finger of the other hand (``SMPLH_HAND_PAIRS``; the reference's scrambled
    joint pairing is a property of its joint files, not of these features),
    for KIT-ML its arms and legs.  Valid for skeletons whose raw offsets are
    mirror images left to right (all shipped ones).

    Parameters
    ----------
    features : array_like, shape (..., T, spec.dim)
    spec : SkeletonSpec, optional
        Default: the shipped spec with that many channels (263, 251, 623).

    Returns
    -------
    np.ndarray, same shape and dtype
    """
    from ..skeleton_spec import spec_for_dim
    from .layout import layout

    features = np.asarray(features)
    if features.ndim < 2:
        raise ParameterError(f"features must have shape (..., T, C), got {features.shape}")
    spec = spec_for_dim(features.shape[-1]) if spec is None else spec
    if features.shape[-1] != spec.dim:
        raise ParameterError(f"features must have shape (..., T, {spec.dim}) for {spec.name}, got {features.shape}")
    groups, lead, n = layout(spec), features.shape[:-1], spec.n_joints
    order = np.arange(n)
    for left, right in spec.left_right_pairs:
        order[left], order[right] = right, left
    out = features.copy()
    out[..., groups["root_rot_velocity"]] *= -1
    out[..., groups["root_linear_velocity"].start] *= -1
    ric = features[..., groups["ric_positions"]].reshape(*lead, n - 1, 3)[..., order[1:] - 1, :] * _NEGATE_X
    rot = features[..., groups["rotations_6d"]].reshape(*lead, n - 1, 2, 3)[..., order[1:] - 1, :, :] * _MIRROR_6D
    velocity = features[..., groups["local_velocities"]].reshape(*lead, n, 3)[..., order, :] * _NEGATE_X
    out[..., groups["ric_positions"]] = ric.reshape(*lead, 3 * (n - 1))
    out[..., groups["rotations_6d"]] = rot.reshape(*lead, 6 * (n - 1))
    out[..., groups["local_velocities"]] = velocity.reshape(*lead, 3 * n)
    out[..., groups["foot_contacts"]] = features[..., groups["foot_contacts"]][..., [2, 3, 0, 1]]
    return out


def mirror_spec_joints(joints, spec) -> np.ndarray:
    """Mirror ``(T, J, 3)`` joints of ``spec`` (x -> -x, ``spec.left_right_pairs`` exchanged)."""
    joints = np.asarray(joints)
    if joints.ndim != 3 or joints.shape[1] != spec.n_joints or joints.shape[2] != 3:
        raise ParameterError(f"joints must have shape (T, {spec.n_joints}, 3) for {spec.name}, got {joints.shape}")
    order = np.arange(spec.n_joints)
    for left, right in spec.left_right_pairs:
        order[left], order[right] = right, left
    mirrored = joints[:, order]
    mirrored[..., 0] *= -1
    return mirrored


_NEGATE_X = np.array([-1.0, 1.0, 1.0])
#: Columns 0 and 1 of ``S R S`` from those of ``R``, ``S = diag(-1, 1, 1)``.
_MIRROR_6D = np.array([[1.0, -1.0, -1.0], [-1.0, 1.0, 1.0]])


_SWAPS = {"left": "right", "right": "left", "clockwise": "counterclockwise",
          "counterclockwise": "clockwise", "anticlockwise": "clockwise"}
_WORD = re.compile(r"\b(left|right|counterclockwise|anticlockwise|clockwise)\b", re.IGNORECASE)


def _swap_word(match: re.Match) -> str:
    word = match.group(0)
    swapped = _SWAPS[word.lower()]
    if word.isupper():
        return swapped.upper()
    return swapped.capitalize() if word[0].isupper() else swapped


def mirror_caption(text: str) -> str:
    """Exchange the words left/right (and clockwise/counterclockwise) in a caption.

    Whole words only, case kept: ``"turns Left"`` -> ``"turns Right"``;
    ``"leftover"`` is untouched.  Works on HumanML3D caption lines
    (``caption#word/POS ...#start#end``) as well: the tokens are words too.
    """
    return _WORD.sub(_swap_word, text)


def mirror_caption_lines(lines) -> list:
    """:func:`mirror_caption` of each line."""
    return [mirror_caption(line) for line in lines]


def mirror_name(name: str) -> str:
    """Output name of a mirrored copy: ``"000021"`` -> ``"M000021"`` (HumanML3D's rule)."""
    return "M" + name
