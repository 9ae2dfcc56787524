"""The HumanML3D 263-dim representation, both ways.

Reproduces ``process_file`` and ``recover_from_ric`` of EricGuo5513/HumanML3D
(``motion_representation.ipynb``, ``common/skeleton.py``, commit 9176e8f) in
vectorised numpy.  ``variant="humanml3d"`` (the default) keeps the reference's
quirks so that features match the released data and its Mean/Std;
``variant="fixed"`` removes them (see :data:`VARIANTS` and
``docs/representation.md`` for every difference).

Pipeline of :func:`joints_to_hml263` (positions ``(T, 22, 3)``, metres, y-up):

1. retarget to the HumanML3D target skeleton: every bone keeps its direction
   and takes the target's length, the root trajectory is scaled by the ratio
   of leg lengths (thigh + shin of the right leg, frame 0);
2. put on the floor (minimum y over all frames and joints becomes 0);
3. move the frame-0 root to x = z = 0;
4. rotate about +y so that frame 0 faces +Z;
5. foot contacts: squared per-frame displacement of ankle / toe below
   ``feet_threshold``;
6. per-frame heading from hips and shoulders, Gaussian-smoothed (sigma 20
   frames); root rotation = heading -> +Z; IK swing rotations of every bone;
7. root-relative, heading-aligned joint positions ("RIC");
8. assemble ``T - 1`` frames of 263 channels (velocities need frame t + 1).

Steps 1, 4 (the turn), 5 and 6-8 per bone run as compiled loops
(:mod:`._hml263_kernel`, numba); the rest is numpy and scipy.  The outputs are
bit-identical to the whole-array numpy formulation they replaced.
"""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..exceptions import ParameterError
from .._array_api import masked, namespace, take, valid_frame_mask, valid_tensor
from ..rotations import qbetween, qinv, qmul_parts
from ..skeleton import (
    FACE_JOINTS,
    HML_NUM_JOINTS,
    HML_TARGET_BONE_LENGTHS,
    LEFT_FOOT_JOINTS,
    LEG_LENGTH_JOINTS,
    RIGHT_FOOT_JOINTS,
    SMPL_JOINT_NAMES,
    T2M_PARENTS,
    T2M_RAW_OFFSETS,
)
from ..util import valid_features, valid_joints, valid_positive
from . import _hml263_kernel
from .layout import (
    FOOT_CONTACTS,
    HML263_DIM,
    LOCAL_VELOCITIES,
    RIC_POSITIONS,
    ROOT_HEIGHT,
    ROOT_LINEAR_VELOCITY,
    ROOT_ROT_VELOCITY,
    ROTATIONS_6D,
)

#: The two variants of the representation.
#:
#: ``"humanml3d"``: bit-compatible with the released HumanML3D features.
#: ``"fixed"``: (1) the IK heading uses right-minus-left hips (the reference
#: swaps them, HumanML3D #107/#112/#131); (2) frame 0 is turned to face +Z with
#: that same smoothed heading, so the root rotation of frame 0 is the identity
#: without a jump between frames 0 and 1 (the reference forces it); (3) the
#: root linear velocity is expressed in the heading frame of frame t, like the
#: joint velocities (the reference uses frame t + 1, #113); (4) the heading
#: change quaternion is taken with w >= 0 before ``arcsin``, so a turn never
#: flips sign (#156); (5) the arm chains' first bones are rotations relative to
#: spine3 instead of the root (#119).  Both variants keep T - 1 frames: the
#: velocity channels of the last frame would need frame T.
VARIANTS = ("humanml3d", "fixed")
Variant = Literal["humanml3d", "fixed"]

_FORWARD = np.array([0.0, 0.0, 1.0])
_HEADING_SIGMA_FRAMES = 20.0
#: Plausible leg length (thigh + shin, metres) of a human; outside this range the
#: input is almost certainly in other units.
_LEG_LENGTH_RANGE_M = (0.2, 3.0)
# Parent index of each bone for the IK rotations; -1 marks "relative to the root
# rotation".  HumanML3D starts every kinematic chain, the arm chains at spine3
# (joint 9) included, from the root rotation.
_IK_PARENT_REFERENCE = np.array(
    [-1 if (p == 0 or c in (13, 14)) else p for c, p in enumerate(T2M_PARENTS[1:], start=1)]
)
_IK_PARENT_FIXED = np.array([-1 if p == 0 else p for p in T2M_PARENTS[1:]])
_FEET = np.array(LEFT_FOOT_JOINTS + RIGHT_FOOT_JOINTS)
#: First channels of the blocks the compiled encoder writes.
_CHANNEL_STARTS = np.array([FOOT_CONTACTS.start, ROTATIONS_6D.start, RIC_POSITIONS.start, LOCAL_VELOCITIES.start])
#: Bones (index = joint - 1) of the leg whose length sets the root scale, and the target's length of it.
_LEG_BONES = np.array(LEG_LENGTH_JOINTS) - 1
_TARGET_LEG = float(HML_TARGET_BONE_LENGTHS[list(LEG_LENGTH_JOINTS)].sum())


def _swing_tables(rest: np.ndarray):
    """Gather tables of the unscaled swing ``(u.v, u x v)`` for axis-aligned rest directions ``rest (21, 3)``.

    For ``u = s e_a`` every one of the four numbers is ``sign * v[axis]``
    (sign 0 for the component of ``u x v`` along ``a``).  Returns axes and
    signs, each ``(4, 21)``.
    """
    axis = np.argmax(np.abs(rest), axis=1)
    sign = rest[np.arange(len(rest)), axis]
    if not np.array_equal(np.abs(rest).sum(axis=1), np.ones(len(rest))):
        raise AssertionError("rest directions must be unit axes")
    axes = np.zeros((4, len(rest)), dtype=np.intp)
    signs = np.zeros((4, len(rest)))
    axes[0], signs[0] = axis, sign
    for a in range(3):
        # e_a x v has components -v[a2] along a1 and v[a1] along a2, (a, a1, a2) cyclic.
        a1, a2 = (a + 1) % 3, (a + 2) % 3
        bones = axis == a
        axes[1 + a1, bones], signs[1 + a1, bones] = a2, -sign[bones]
        axes[1 + a2, bones], signs[1 + a2, bones] = a1, sign[bones]
    return axes, signs


_SWING_AXES, _SWING_SIGNS = _swing_tables(T2M_RAW_OFFSETS[1:])
#: Input dtypes the compiled loops read as they are (native float32 / float64).
_KERNEL_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
#: Shortest bone (m) that still has a direction; real bones are centimetres long.
_MIN_BONE_LENGTH_M = 1e-6


def _check_variant(variant: str) -> None:
    if variant not in VARIANTS:
        raise ParameterError(f"variant must be one of {VARIANTS}, got {variant!r}")


def _yaw_rotate(cos_a, sin_a, x, z):
    """x and z components of vectors turned about +y by the angle of (cos, sin).

    The yaw rotation of the numpy / torch code of this module (the compiled
    loops of :mod:`._hml263_kernel` spell out the same two expressions):
    callers pass the components of any memory layout, numpy or torch.
    """
    return cos_a * x + sin_a * z, cos_a * z - sin_a * x


# The forward pipeline keeps positions component-major, ``(3, 22, T)``: x, y
# and z of every joint are contiguous rows over time, for the whole-row numpy
# steps (floor, heading) and the frame loops of the compiled kernels.


def _validate_positions(joints, *, check_up_axis: bool) -> np.ndarray:
    """Validate ``(T, J, 3)`` input (metres, y-up, J >= 22) and return it as a float array."""
    positions = valid_joints(joints, min_joints=HML_NUM_JOINTS, min_frames=2)
    frame0 = positions[0].astype(np.float64)
    thigh, shin = frame0[5] - frame0[2], frame0[8] - frame0[5]
    right_leg = float(np.sqrt(thigh @ thigh) + np.sqrt(shin @ shin))
    low, high = _LEG_LENGTH_RANGE_M
    if right_leg > high:
        raise ParameterError(
            f"implausible bone lengths: right leg (hip-knee-ankle) is {right_leg:.3g} long on frame 0, "
            f"expected about 0.8 m; joints must be in metres (centimetres? divide by 100)"
        )
    if right_leg < low:
        raise ParameterError(
            f"implausible bone lengths: right leg (hip-knee-ankle) is {right_leg:.3g} m on frame 0, "
            f"expected about 0.8 m; joints must be in metres, joint order SMPL (pelvis, left hip, right hip, ...)"
        )
    if positions.dtype not in _KERNEL_DTYPES:
        # float16, non-native byte order: float64 holds every value exactly.
        positions = positions.astype(np.float64)
    if check_up_axis:
        spine = positions[:, 12].astype(np.float64) - positions[:, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            # A zero-length spine is reported by the bone check of _retarget.
            mean_spine = (spine / np.sqrt((spine * spine).sum(axis=1, keepdims=True))).mean(axis=0)
        if abs(mean_spine[2]) > 0.8 and abs(mean_spine[1]) < 0.3:
            raise ParameterError(
                "joints look z-up (the pelvis-to-neck direction points along z in most frames); "
                "expected y-up: convert with joints[..., [0, 2, 1]] * [1, 1, -1] (or pass "
                "check_up_axis=False for a clip that really lies on the floor)"
            )
    return positions


def _encode_bones(positions, joints, facing, root_rot, cos_a, sin_a, ik_parent, threshold, features) -> None:
    """Foot contacts, IK rotations (6D), RIC positions and local velocities into ``features (T - 1, 263)``.

    ``positions (3, 22, T)`` in the world frame; the bone directions are those
    of the input ``joints (T, J, 3)`` turned by ``facing`` (cos, sin);
    ``root_rot (T, 4)`` with its yaw ``cos_a, sin_a``.  A bone's local
    rotation is ``conj(parent) * swing``: the parent is the swing of the bone
    before it, or the root rotation (``ik_parent < 0``).  A foot joint is in
    contact when its squared step to the next frame is below ``threshold``.
    """
    kernels = _hml263_kernel.compiled()
    overrides = np.empty((0, 6))
    opposite = np.empty((16, 2), dtype=np.intp)
    arguments = (positions, joints, T2M_PARENTS, np.array(facing), root_rot, cos_a, sin_a, ik_parent, _SWING_AXES,
                 _SWING_SIGNS, _FEET, threshold)
    found = kernels.encode(*arguments, overrides, features, _CHANNEL_STARTS, opposite)
    if found:
        # Bones exactly against their rest direction (rare): any half turn, then once more with those swings.
        if found > len(opposite):
            opposite = np.empty((found, 2), dtype=np.intp)
            kernels.encode(*arguments, overrides, features, _CHANNEL_STARTS, opposite)
        frames, bones = opposite[:found].T
        directions = np.empty((3, HML_NUM_JOINTS - 1, len(joints)))
        kernels.directions(joints, T2M_PARENTS, facing[0], facing[1], 0, len(joints), directions)
        half_turns = qbetween(T2M_RAW_OFFSETS[1:][bones], directions[:, bones, frames].T)
        overrides = np.column_stack([frames, bones, half_turns])
        kernels.encode(*arguments, overrides, features, _CHANNEL_STARTS, opposite)


def _heading(positions: np.ndarray, *, swap_hips: bool, smooth: bool) -> np.ndarray:
    """Unit forward direction (T, 3) in the xz plane from hips and shoulders of ``(3, 22, T)``."""
    r_hip, l_hip, r_shoulder, l_shoulder = FACE_JOINTS
    hips = positions[:, r_hip] - positions[:, l_hip]
    if swap_hips:
        # The reference unpacks the hip indices in the wrong order here.
        hips = -hips
    across = hips + positions[:, r_shoulder] - positions[:, l_shoulder]
    flat = across[0] * across[0] + across[2] * across[2]
    if not (flat > _MIN_BONE_LENGTH_M**2).all():
        frame = int(np.flatnonzero(~(flat > _MIN_BONE_LENGTH_M**2))[0])
        raise ParameterError(
            f"hips and shoulders (joints {l_hip}, {r_hip}, {l_shoulder}, {r_shoulder}) give no facing "
            f"direction on frame {frame}: their left-right vector is vertical or zero; expected a body "
            f"with distinct left and right hips and shoulders"
        )
    norm = np.sqrt(across[0] * across[0] + across[1] * across[1] + across[2] * across[2])
    # cross(+y, across) = (across_z, 0, -across_x): the heading lies in the xz
    # plane, so only its x and z rows are smoothed and normalised (y stays 0).
    flat_forward = np.stack([across[2] / norm, -(across[0] / norm)])
    if smooth:
        flat_forward = gaussian_filter1d(flat_forward, _HEADING_SIGMA_FRAMES, axis=1, mode="nearest")
    forward_x, forward_z = flat_forward
    norm = np.sqrt(forward_x * forward_x + forward_z * forward_z)
    forward = np.zeros((len(forward_x), 3))
    forward[:, 0] = forward_x / norm
    forward[:, 2] = forward_z / norm
    return forward


def _raise_short_bone(joints: np.ndarray) -> None:
    bones = joints[:, 1:HML_NUM_JOINTS].astype(np.float64) - joints[:, T2M_PARENTS[1:]]
    short = ~(np.sqrt((bones * bones).sum(axis=2)) >= _MIN_BONE_LENGTH_M)
    frame = int(np.flatnonzero(short.any(axis=1))[0])
    joint = int(np.flatnonzero(short[frame])[0]) + 1
    parent = int(T2M_PARENTS[joint])
    raise ParameterError(
        f"joint {joint} ({SMPL_JOINT_NAMES[joint]}) coincides with its parent {parent} "
        f"({SMPL_JOINT_NAMES[parent]}) on frame {frame}: a bone shorter than "
        f"{_MIN_BONE_LENGTH_M:g} m has no direction; expected distinct joint positions"
    )


def _retarget(joints: np.ndarray) -> np.ndarray:
    """Keep every bone direction, take the target skeleton's bone lengths.

    ``joints (T, J, 3)`` -> positions ``(3, 22, T)`` float64, component-major
    (x, y and z of every joint are contiguous rows over time).  Equivalent to
    the reference's ``uniform_skeleton`` (IK on the source, then FK with the
    target offsets), whose rotations cancel out exactly.
    """
    positions = np.empty((3, HML_NUM_JOINTS, len(joints)))
    shortest = _hml263_kernel.compiled().retarget(
        joints, T2M_PARENTS, HML_TARGET_BONE_LENGTHS, _LEG_BONES, _TARGET_LEG, positions
    )
    if not shortest >= _MIN_BONE_LENGTH_M:
        _raise_short_bone(joints)
    return positions


def _contacts(xp, x, y, z, threshold: float):
    """Foot contacts ``(..., T - 1, 4)`` (bool) of the foot joints' coordinates, each ``(..., T, 4)``."""
    dx, dy, dz = (c[..., 1:, :] - c[..., :-1, :] for c in (x, y, z))
    return dx * dx + dy * dy + dz * dz < threshold


def _feet_contacts(xp, positions, threshold: float):
    """Foot contacts ``(..., T - 1, 4)`` of positions ``(..., T, J, 3)`` in namespace ``xp``."""
    feet = take(xp, positions, LEFT_FOOT_JOINTS + RIGHT_FOOT_JOINTS, axis=-2)
    return _contacts(xp, feet[..., 0], feet[..., 1], feet[..., 2], threshold)


def foot_contacts(positions, *, threshold: float = 0.002):
    """Binary foot contacts ``(..., T - 1, 4)``: left ankle, left toe, right ankle, right toe.

    A joint is in contact on frame t when its squared displacement to frame
    t + 1, summed over x, y, z, is below ``threshold`` (m^2 per frame).  The
    threshold is per frame, so it means a speed of ``sqrt(threshold) * fps``:
    0.89 m/s at 20 FPS with the HumanML3D default 0.002.

    Parameters
    ----------
    positions : np.ndarray or torch.Tensor, shape (..., T, J, 3)
        Joint positions (SMPL order) in metres.

    Returns
    -------
    np.ndarray (float32) or torch.Tensor (the input's dtype and device), shape (..., T - 1, 4)
        0/1 labels; a step function, so no gradient flows through them.
    """
    xp, is_numpy = namespace(positions)
    if is_numpy:
        positions = valid_joints(positions, min_joints=max(RIGHT_FOOT_JOINTS) + 1, min_frames=2, batched=True)
        return xp.astype(_feet_contacts(xp, xp.astype(positions, xp.float64), threshold), xp.float32)
    positions = valid_tensor(positions, name="positions", min_ndim=3, last_dim=3, min_frames=2, frame_axis=-3)
    return xp.astype(_feet_contacts(xp, positions, threshold), positions.dtype)


def _canonicalize(joints: np.ndarray, *, fixed: bool):
    """Steps 1-4: retarget, floor, frame-0 root at x = z = 0, frame 0 facing +Z.

    ``joints (T, J, 3)`` -> positions ``(3, 22, T)`` and the (cos, sin) of the
    turn that makes frame 0 face +Z (the bone directions of ``joints`` turned
    by it are the canonical ones).
    """
    positions = _retarget(joints)
    positions[1] -= positions[1].min()
    positions[0] -= positions[0, 0, 0]
    positions[2] -= positions[2, 0, 0]
    if fixed:
        face_direction = _heading(positions, swap_hips=False, smooth=True)[0]
    else:
        # The reference turns frame 0 with the *unsmoothed, correctly ordered*
        # heading, and the IK with the smoothed, swapped one.
        face_direction = _heading(positions[:, :, :1], swap_hips=False, smooth=False)[0]
    cos_a, sin_a = _yaw_cos_sin(_yaw_between(face_direction[None])[0])
    _hml263_kernel.compiled().turn(positions, cos_a, sin_a)
    return positions, (cos_a, sin_a)


def canonical_positions(joints, *, variant: str = "humanml3d", check_up_axis: bool = True) -> np.ndarray:
    """The positions :func:`joints_to_hml263` encodes, before featurisation.

    Steps 1-4 of the pipeline: retargeted to the target skeleton, on the
    floor, frame-0 root at x = z = 0, frame 0 facing +Z.  ``hml263_to_joints``
    of the features returns these positions for frames ``0 .. T - 2``.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3), J >= 22
        As for :func:`joints_to_hml263`.
    variant : {"humanml3d", "fixed"}

    Returns
    -------
    np.ndarray, shape (T, 22, 3), float64
    """
    _check_variant(variant)
    positions = _validate_positions(joints, check_up_axis=check_up_axis)
    return _canonicalize(positions, fixed=variant == "fixed")[0].transpose(2, 1, 0)


def joints_to_hml263(
    joints,
    *,
    feet_threshold: float = 0.002,
    variant: Variant = "humanml3d",
    check_up_axis: bool = True,
) -> np.ndarray:
    """Joint positions to HumanML3D 263-dim features.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3), J >= 22
        Joint positions in metres, y-up, SMPL joint order, already at the
        target frame rate (20 FPS for HumanML3D).  Only the first 22 joints
        are used.  numpy only (the Gaussian heading smoothing is scipy's).
    feet_threshold : float
        Squared displacement per frame (m^2) under which a foot joint is in
        contact (HumanML3D: 0.002 at 20 FPS).
    variant : {"humanml3d", "fixed"}
        ``"humanml3d"`` reproduces the reference including its quirks;
        ``"fixed"`` removes them (see :data:`VARIANTS`).  Decode with the same
        variant in :func:`hml263_to_joints`.
    check_up_axis : bool
        Refuse input whose spine points along z in most frames (z-up data).

    Returns
    -------
    np.ndarray, shape (T - 1, 263), float32
        Channels as in :mod:`motionkit.features.layout`.

    Raises
    ------
    motionkit.ParameterError
        Wrong rank, fewer than 22 joints, fewer than 2 frames, NaN/inf,
        implausible bone lengths (e.g. centimetres), z-up input, or degenerate
        input: a zero-length bone or hips and shoulders with no facing
        direction (the message names the joint and the first frame).

    Examples
    --------
    >>> from motionkit.synthetic import walking
    >>> joints_20fps = walking(120)               # (120, 22, 3) metres, y-up, 20 FPS
    >>> features = joints_to_hml263(joints_20fps)
    >>> features.shape, features.dtype
    ((119, 263), dtype('float32'))
    >>> hml263_to_joints(features).shape          # back to positions, one frame fewer
    (119, 22, 3)
    """
    _check_variant(variant)
    threshold = valid_positive(feet_threshold, name="feet_threshold")
    fixed = variant == "fixed"
    # ``positions`` (3, 22, T) stays in the world frame (after canonicalisation).
    joints = _validate_positions(joints, check_up_axis=check_up_axis)
    positions, facing = _canonicalize(joints, fixed=fixed)
    n_out = positions.shape[2] - 1
    features = np.empty((n_out, HML263_DIM), dtype=np.float32)
    heading = _heading(positions, swap_hips=not fixed, smooth=True)
    root_rot = _yaw_between(heading)
    root_rot[0] = (1.0, 0.0, 0.0, 0.0)
    heading_change = np.stack(qmul_parts(root_rot[1:].T, qinv(root_rot[:-1]).T), axis=1)
    if fixed:
        heading_change = np.where(heading_change[:, :1] < 0, -heading_change, heading_change)
    features[:, ROOT_ROT_VELOCITY] = np.arcsin(np.clip(heading_change[:, 2:3], -1.0, 1.0))

    # Root rotations are pure yaws (the heading has no y component), so they
    # are applied as 2D rotations in the xz plane.
    cos_a, sin_a = _yaw_cos_sin(root_rot)
    frame = slice(None, -1) if fixed else slice(1, None)
    root_x, root_z = positions[0, 0], positions[2, 0]
    velocity_x, velocity_z = _yaw_rotate(cos_a[frame], sin_a[frame], np.diff(root_x), np.diff(root_z))
    features[:, ROOT_LINEAR_VELOCITY.start] = velocity_x
    features[:, ROOT_LINEAR_VELOCITY.start + 1] = velocity_z
    features[:, ROOT_HEIGHT.start] = positions[1, 0, :-1]

    _encode_bones(positions, joints, facing, root_rot, cos_a, sin_a,
                  _IK_PARENT_FIXED if fixed else _IK_PARENT_REFERENCE, threshold, features)
    if not np.isfinite(features.sum()):
        frame = int(np.flatnonzero(~np.isfinite(features).all(axis=1))[0])
        raise ParameterError(f"joints_to_hml263 produced non-finite features from frame {frame}: degenerate input")
    return features


def _yaw_between(heading: np.ndarray) -> np.ndarray:
    """``qbetween(heading, +Z)`` for unit headings ``(T, 3)`` with y = 0, with the same roundings.

    With ``v0 = (x, 0, z)`` and ``v1 = +Z`` every term of qbetween's cross and
    dot products that holds a zero drops out exactly: ``w = sqrt(x^2 + z^2) + z``,
    the y component is ``-x``, x and z are 0, and the norm is ``sqrt(w^2 + y^2)``.
    A heading exactly along -Z (no shortest arc) goes through :func:`qbetween`.
    """
    x, z = heading[:, 0], heading[:, 2]
    squared = x * x + z * z
    w = np.sqrt(squared) + z
    y = -x
    norm = np.sqrt(w * w + y * y)
    if not (norm >= 1e-12 * np.maximum(1.0, squared)).all():
        return qbetween(heading, np.broadcast_to(_FORWARD, heading.shape))
    quat = np.zeros((len(heading), 4))
    quat[:, 0] = w / norm
    quat[:, 2] = y / norm
    return quat


def _yaw_cos_sin(quaternions):
    """cos and sin of the angle of yaw quaternions ``(w, 0, y, 0)``."""
    w, y = quaternions[..., 0], quaternions[..., 2]
    return 1.0 - 2.0 * y * y, 2.0 * w * y


def _recover_root(xp, data, variant: str):
    """Root motion of channels 0:4 ``(..., T, >=4)``, in the namespace ``xp``.

    Returns the half-angles ``(..., T)``, cos and sin of the world-from-heading
    yaw (a turn by ``-2 * half_angle``) and the root x, y, z, each ``(..., T)``.
    """
    zero = xp.zeros_like(data[..., :1, 0])
    half_angle = xp.concat([zero, xp.cumulative_sum(data[..., :-1, 0], axis=-1)], axis=-1)
    cos_a, sin_a = xp.cos(2.0 * half_angle), -xp.sin(2.0 * half_angle)
    # The reference stores the velocity of t -> t+1 in the heading frame of t + 1,
    # the fixed variant in that of t.
    frame = slice(None, -1) if variant == "fixed" else slice(1, None)
    step_x, step_z = _yaw_rotate(cos_a[..., frame], sin_a[..., frame], data[..., :-1, 1], data[..., :-1, 2])
    root_x = xp.concat([zero, xp.cumulative_sum(step_x, axis=-1)], axis=-1)
    root_z = xp.concat([zero, xp.cumulative_sum(step_z, axis=-1)], axis=-1)
    return half_angle, cos_a, sin_a, (root_x, data[..., 3], root_z)


def _body_coordinates(xp, ric, cos_a, sin_a, root):
    """x, y, z ``(..., T, 21)`` of joints 1..21 from RIC channels ``(..., T, 63)``, the heading yaw and the root."""
    ric = xp.reshape(ric, tuple(ric.shape[:-1]) + (HML_NUM_JOINTS - 1, 3))
    root_x, _, root_z = root
    turned_x, turned_z = _yaw_rotate(cos_a[..., None], sin_a[..., None], ric[..., 0], ric[..., 2])
    return turned_x + root_x[..., None], ric[..., 1], turned_z + root_z[..., None]


def _place_joints(xp, ric, cos_a, sin_a, root):
    """Joints ``(..., T, 22, 3)`` from RIC channels ``(..., T, 63)``, the heading yaw and the root x, y, z."""
    body = xp.stack(_body_coordinates(xp, ric, cos_a, sin_a, root), axis=-1)
    return xp.concat([xp.stack(root, axis=-1)[..., None, :], body], axis=-2)


def _valid_input(features):
    """(xp, is_numpy, validated features) of 263-dim input, numpy or tensor."""
    xp, is_numpy = namespace(features)
    if is_numpy:
        return xp, True, valid_features(features, dim=HML263_DIM)
    return xp, False, valid_tensor(features, name="features", min_ndim=2, last_dim=HML263_DIM)


def recover_root(features, *, variant: Variant = "humanml3d", lengths=None, mask=None):
    """Root heading and position from 263-dim features (``recover_root_rot_pos``).

    Parameters
    ----------
    features : array_like or torch.Tensor, shape (..., T, 263)
        A tensor stays on its device, keeps its dtype and its gradient.
    variant : {"humanml3d", "fixed"}
        The variant the features were made with.
    lengths, mask : optional
        For a padded batch ``(B, T, 263)``: valid frames per sequence ``(B,)``
        or a boolean ``(B, T)`` mask; padded frames of the outputs are 0.

    Returns
    -------
    heading : shape (..., T)
        Half-angle (radians) of each frame's root rotation about +y; the
        rotation that turns the world into the heading frame is a turn by
        ``2 * heading``.
    root_position : shape (..., T, 3)
        Root position in metres.  float64 for numpy input.
    """
    _check_variant(variant)
    xp, is_numpy, array = _valid_input(features)
    data = array[..., : ROOT_HEIGHT.stop]
    data = xp.astype(data, xp.float64) if is_numpy else data
    half_angle, _, _, root = _recover_root(xp, data, variant)
    valid = valid_frame_mask(xp, data, lengths=lengths, mask=mask, n_frames=data.shape[-2])
    return masked(xp, half_angle, valid, trailing=0), masked(xp, xp.stack(root, axis=-1), valid, trailing=1)


def hml263_to_joints(features, *, variant: Variant = "humanml3d", lengths=None, mask=None):
    """263-dim features back to joint positions (``recover_from_ric``).

    Parameters
    ----------
    features : array_like or torch.Tensor, shape (..., T, 263)
        HumanML3D features (not normalised), batched over any leading axes.
        A tensor stays on its device and keeps its dtype and its gradient.
    variant : {"humanml3d", "fixed"}
        The variant the features were made with.
    lengths, mask : optional
        For a padded batch ``(B, T, 263)``: valid frames per sequence ``(B,)``
        or a boolean ``(B, T)`` mask.  Padded frames of the output are 0 and
        get no gradient; valid frames never depend on padding (the recovery
        is causal in time).

    Returns
    -------
    np.ndarray or torch.Tensor, shape (..., T, 22, 3)
        Joint positions in metres, y-up; numpy: float32 for float32 input
        (computed in float64), else float64; a tensor: the input's dtype.
    """
    _check_variant(variant)
    xp, is_numpy, array = _valid_input(features)
    valid = valid_frame_mask(xp, array, lengths=lengths, mask=mask, n_frames=array.shape[-2])
    if not is_numpy:
        # Slice the used channels once: the backward of every slice of the
        # (B, T, 263) input would otherwise fill a full-size zero gradient.
        data = array[..., : RIC_POSITIONS.stop]
        _, cos_a, sin_a, root = _recover_root(xp, data[..., : ROOT_HEIGHT.stop], variant)
        joints = _place_joints(xp, data[..., RIC_POSITIONS], cos_a, sin_a, root)
        return masked(xp, joints, valid, trailing=2)
    out_dtype = np.float32 if array.dtype == np.float32 else np.float64
    flat_in = array.reshape(-1, array.shape[-2], HML263_DIM)
    if flat_in.dtype not in _KERNEL_DTYPES:
        flat_in = flat_in.astype(np.float64)
    joints = np.empty(flat_in.shape[:2] + (HML_NUM_JOINTS, 3), dtype=out_dtype)
    root_channels = flat_in[..., : ROOT_HEIGHT.stop].astype(np.float64)
    _, cos_a, sin_a, (root_x, _, root_z) = _recover_root(xp, root_channels, variant)
    _hml263_kernel.compiled().place_joints(flat_in, cos_a, sin_a, root_x, root_z, RIC_POSITIONS.start, joints)
    joints = joints.reshape(array.shape[:-1] + (HML_NUM_JOINTS, 3))
    return masked(xp, joints, valid, trailing=2)


def mean_std(feature_arrays, *, skip_nan: bool = True):
    """Dataset statistics in the HumanML3D convention (``cal_mean_variance``).

    ``mean`` is the per-channel mean over all frames of all sequences; ``std``
    is the per-channel standard deviation (ddof 0) *replaced by its average
    within each channel group* of :data:`~motionkit.features.layout.HML263_LAYOUT`
    (which is why the released Std of the binary contacts is one number).

    Parameters
    ----------
    feature_arrays : iterable of array_like, each (T_i, 263)
    skip_nan : bool
        Leave out sequences containing NaN (with a warning), as the reference
        does; with ``False`` they raise.

    Returns
    -------
    mean, std : np.ndarray, shape (263,)
        In the dtype of the inputs (float32 for HumanML3D files).
    """
    from .layout import HML263_LAYOUT

    kept = []
    for index, array in enumerate(feature_arrays):
        array = np.asarray(array)
        if array.ndim != 2 or array.shape[1] != HML263_DIM or array.shape[0] == 0:
            raise ParameterError(f"sequence {index} must have shape (T, {HML263_DIM}) with T >= 1, got {array.shape}")
        if array.dtype.kind not in "biuf":  # strings, objects, dates, complex: not features
            raise ParameterError(f"sequence {index} must hold real numbers, got dtype {array.dtype}")
        if np.isnan(array).any():
            if not skip_nan:
                raise ParameterError(f"sequence {index} contains NaN")
            warnings.warn(f"mean_std: sequence {index} contains NaN and is left out", stacklevel=2)
            continue
        kept.append(array)
    if not kept:
        raise ParameterError("mean_std needs at least one sequence without NaN")
    data = np.concatenate(kept, axis=0)
    mean = data.mean(axis=0)
    std = data.std(axis=0)
    for group in HML263_LAYOUT.values():
        std[group] = std[group].mean()
    return mean, std
