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

import functools
import warnings
from typing import Literal, NamedTuple

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..exceptions import ParameterError
from .._array_api import masked, namespace, take, valid_frame_mask, valid_tensor
from ..rotations import qbetween, qinv, qmul_parts
from ..skeleton import LEFT_FOOT_JOINTS, RIGHT_FOOT_JOINTS
from ..skeleton_spec import HML22, SkeletonSpec
from ..util import valid_features, valid_joints, valid_positive
from . import _hml263_kernel
from .layout import HML263_DIM, ROOT_HEIGHT, ROOT_LINEAR_VELOCITY, ROOT_ROT_VELOCITY, layout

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


#: Input dtypes the compiled loops read as they are (native float32 / float64).
_KERNEL_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
#: Shortest bone (m) that still has a direction; real bones are centimetres long.
_MIN_BONE_LENGTH_M = 1e-6


class _Tables(NamedTuple):
    """What the compiled loops need of one :class:`~motionkit.skeleton_spec.SkeletonSpec`, as kernel arrays."""

    spec: SkeletonSpec
    parents: np.ndarray
    raw_offsets: np.ndarray
    target_lengths: np.ndarray
    #: Bones (index = joint - 1) of the leg whose length sets the root scale, and the target's length of it.
    leg_bones: np.ndarray
    target_leg: float
    #: Parent of each bone for the IK rotations; -1 marks "relative to the root rotation".
    ik_reference: np.ndarray
    ik_fixed: np.ndarray
    swing_axes: np.ndarray
    swing_signs: np.ndarray
    feet: np.ndarray
    #: First channels of the blocks the compiled encoder writes.
    channel_starts: np.ndarray
    #: Shortest bone (in the spec's units) that still has a direction.
    min_bone: float


def _ik_parents(spec: SkeletonSpec):
    """IK parent joint of every bone, reference and fixed rule.

    The reference (``Skeleton.inverse_kinematics_np``) starts every kinematic
    chain from the root rotation, also the chains that start at another joint
    (HumanML3D's arms at spine3, the fingers at the wrists, #119); the fixed
    rule takes the rotation of the bone into the chain's first joint.
    """
    reference = np.empty(spec.n_joints - 1, dtype=np.int64)
    fixed = np.empty(spec.n_joints - 1, dtype=np.int64)
    for chain in spec.kinematic_chain:
        for position, (parent, child) in enumerate(zip(chain[:-1], chain[1:])):
            reference[child - 1] = -1 if position == 0 else parent
            fixed[child - 1] = -1 if parent == 0 else parent
    return reference, fixed


@functools.lru_cache(maxsize=16)
def _tables(spec: SkeletonSpec) -> _Tables:
    """The kernel tables of ``spec`` (cached per spec object: specs are immutable)."""
    if spec.target_lengths is None:
        raise ParameterError(
            f"skeleton {spec.name!r} has no target skeleton ({spec.target_source}); build one with "
            f"motionkit.skeleton_spec.with_target(spec, joints_of_that_file)"
        )
    lay = layout(spec)
    target = np.array(spec.target_lengths, dtype=np.float64)
    axes, signs = _swing_tables(np.array(spec.raw_offsets[1:], dtype=np.float64))
    return _Tables(
        spec=spec,
        parents=np.array(spec.parents, dtype=np.int64),
        raw_offsets=np.array(spec.raw_offsets, dtype=np.float64),
        target_lengths=target,
        leg_bones=np.array(spec.leg_joints) - 1,
        target_leg=float(target[list(spec.leg_joints)].sum()),
        ik_reference=_ik_parents(spec)[0],
        ik_fixed=_ik_parents(spec)[1],
        swing_axes=axes,
        swing_signs=signs,
        feet=np.array(tuple(spec.left_foot) + tuple(spec.right_foot)),
        channel_starts=np.array([lay["foot_contacts"].start, lay["rotations_6d"].start, lay["ric_positions"].start,
                                 lay["local_velocities"].start]),
        min_bone=_MIN_BONE_LENGTH_M / spec.metres_per_unit,
    )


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


def _leg_length_error(spec: SkeletonSpec, leg: float, *, too_long: bool) -> ParameterError:
    """The implausible-leg message: HumanML3D's exact words for the 22-joint body, the spec's units otherwise."""
    if spec.units == "m" and tuple(spec.leg_joints) == (5, 8):
        if too_long:
            return ParameterError(
                f"implausible bone lengths: right leg (hip-knee-ankle) is {leg:.3g} long on frame 0, "
                f"expected about 0.8 m; joints must be in metres (centimetres? divide by 100)"
            )
        return ParameterError(
            f"implausible bone lengths: right leg (hip-knee-ankle) is {leg:.3g} m on frame 0, "
            f"expected about 0.8 m; joints must be in metres, joint order SMPL (pelvis, left hip, right hip, ...)"
        )
    knee, ankle = spec.leg_joints
    names = spec.joint_names
    about = "800 mm" if spec.units == "mm" else "0.8 m"
    return ParameterError(
        f"implausible bone lengths: leg ({names[spec.parents[knee]]}-{names[knee]}-{names[ankle]}) is {leg:.3g} "
        f"{spec.units} on frame 0, expected about {about}; joints of skeleton {spec.name!r} must be in {spec.units}, "
        f"joint order {', '.join(names[:3])}, ..."
    )


def _validate_positions(joints, *, check_up_axis: bool, spec: SkeletonSpec = HML22) -> np.ndarray:
    """Validate ``(T, J', 3)`` input (spec units, y-up, J' >= J) and return it as a float array."""
    positions = valid_joints(joints, min_joints=spec.n_joints, min_frames=2)
    frame0 = positions[0].astype(np.float64)
    knee, ankle = spec.leg_joints
    thigh, shin = frame0[knee] - frame0[spec.parents[knee]], frame0[ankle] - frame0[spec.parents[ankle]]
    right_leg = float(np.sqrt(thigh @ thigh) + np.sqrt(shin @ shin))
    low, high = (limit / spec.metres_per_unit for limit in _LEG_LENGTH_RANGE_M)
    if right_leg > high:
        raise _leg_length_error(spec, right_leg, too_long=True)
    if right_leg < low:
        raise _leg_length_error(spec, right_leg, too_long=False)
    if positions.dtype not in _KERNEL_DTYPES:
        # float16, non-native byte order: float64 holds every value exactly.
        positions = positions.astype(np.float64)
    if check_up_axis:
        root, neck = spec.up_joints
        spine = positions[:, neck].astype(np.float64) - positions[:, root]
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


def _encode_bones(positions, joints, facing, root_rot, cos_a, sin_a, ik_parent, threshold, features,
                  tables: _Tables) -> None:
    """Foot contacts, IK rotations (6D), RIC positions and local velocities into ``features (T - 1, C)``.

    ``positions (3, J, T)`` in the world frame; the bone directions are those
    of the input ``joints (T, J', 3)`` turned by ``facing`` (cos, sin);
    ``root_rot (T, 4)`` with its yaw ``cos_a, sin_a``.  A bone's local
    rotation is ``conj(parent) * swing``: the parent is the swing of the bone
    before it, or the root rotation (``ik_parent < 0``).  A foot joint is in
    contact when its squared step to the next frame is below ``threshold``.
    """
    kernels = _hml263_kernel.compiled()
    overrides = np.empty((0, 6))
    opposite = np.empty((16, 2), dtype=np.intp)
    arguments = (positions, joints, tables.parents, np.array(facing), root_rot, cos_a, sin_a, ik_parent,
                 tables.swing_axes, tables.swing_signs, tables.feet, threshold)
    found = kernels.encode(*arguments, overrides, features, tables.channel_starts, opposite)
    if found:
        # Bones exactly against their rest direction (rare): any half turn, then once more with those swings.
        if found > len(opposite):
            opposite = np.empty((found, 2), dtype=np.intp)
            kernels.encode(*arguments, overrides, features, tables.channel_starts, opposite)
        frames, bones = opposite[:found].T
        directions = np.empty((3, tables.spec.n_joints - 1, len(joints)))
        kernels.directions(joints, tables.parents, facing[0], facing[1], 0, len(joints), directions)
        half_turns = qbetween(tables.raw_offsets[1:][bones], directions[:, bones, frames].T)
        overrides = np.column_stack([frames, bones, half_turns])
        kernels.encode(*arguments, overrides, features, tables.channel_starts, opposite)


def _heading(positions: np.ndarray, *, swap_hips: bool, smooth: bool, tables: _Tables) -> np.ndarray:
    """Unit forward direction (T, 3) in the xz plane from hips and shoulders of ``(3, J, T)``."""
    r_hip, l_hip, r_shoulder, l_shoulder = tables.spec.face_joints
    hips = positions[:, r_hip] - positions[:, l_hip]
    if swap_hips:
        # The reference unpacks the hip indices in the wrong order here.
        hips = -hips
    across = hips + positions[:, r_shoulder] - positions[:, l_shoulder]
    flat = across[0] * across[0] + across[2] * across[2]
    if not (flat > tables.min_bone**2).all():
        frame = int(np.flatnonzero(~(flat > tables.min_bone**2))[0])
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


def _raise_short_bone(joints: np.ndarray, tables: _Tables) -> None:
    spec = tables.spec
    bones = joints[:, 1:spec.n_joints].astype(np.float64) - joints[:, tables.parents[1:]]
    short = ~(np.sqrt((bones * bones).sum(axis=2)) >= tables.min_bone)
    frame = int(np.flatnonzero(short.any(axis=1))[0])
    joint = int(np.flatnonzero(short[frame])[0]) + 1
    parent = int(tables.parents[joint])
    raise ParameterError(
        f"joint {joint} ({spec.joint_names[joint]}) coincides with its parent {parent} "
        f"({spec.joint_names[parent]}) on frame {frame}: a bone shorter than "
        f"{tables.min_bone:g} {spec.units} has no direction; expected distinct joint positions"
    )


def _retarget(joints: np.ndarray, tables: _Tables) -> np.ndarray:
    """Keep every bone direction, take the target skeleton's bone lengths.

    ``joints (T, J', 3)`` -> positions ``(3, J, T)`` float64, component-major
    (x, y and z of every joint are contiguous rows over time).  Equivalent to
    the reference's ``uniform_skeleton`` (IK on the source, then FK with the
    target offsets), whose rotations cancel out exactly.
    """
    positions = np.empty((3, tables.spec.n_joints, len(joints)))
    shortest = _hml263_kernel.compiled().retarget(
        joints, tables.parents, tables.target_lengths, tables.leg_bones, tables.target_leg, positions
    )
    if not shortest >= tables.min_bone:
        _raise_short_bone(joints, tables)
    return positions


def _contacts(xp, x, y, z, threshold: float):
    """Foot contacts ``(..., T - 1, 4)`` (bool) of the foot joints' coordinates, each ``(..., T, 4)``."""
    dx, dy, dz = (c[..., 1:, :] - c[..., :-1, :] for c in (x, y, z))
    return dx * dx + dy * dy + dz * dz < threshold


def _feet_contacts(xp, positions, threshold: float, feet=LEFT_FOOT_JOINTS + RIGHT_FOOT_JOINTS):
    """Foot contacts ``(..., T - 1, 4)`` of positions ``(..., T, J, 3)`` in namespace ``xp``."""
    feet = take(xp, positions, feet, axis=-2)
    return _contacts(xp, feet[..., 0], feet[..., 1], feet[..., 2], threshold)


def foot_contacts(positions, *, threshold: float = 0.002, spec: SkeletonSpec = HML22):
    """Binary foot contacts ``(..., T - 1, 4)``: left ankle, left toe, right ankle, right toe.

    A joint is in contact on frame t when its squared displacement to frame
    t + 1, summed over x, y, z, is below ``threshold`` (m^2 per frame).  The
    threshold is per frame, so it means a speed of ``sqrt(threshold) * fps``:
    0.89 m/s at 20 FPS with the HumanML3D default 0.002.

    Parameters
    ----------
    positions : np.ndarray or torch.Tensor, shape (..., T, J, 3)
        Joint positions (SMPL order) in metres.
    spec : SkeletonSpec
        Whose foot joints (``spec.left_foot + spec.right_foot``); HumanML3D's
        by default.  Pass ``threshold=spec.contact_threshold`` for its own.

    Returns
    -------
    np.ndarray (float32) or torch.Tensor (the input's dtype and device), shape (..., T - 1, 4)
        0/1 labels; a step function, so no gradient flows through them.
    """
    xp, is_numpy = namespace(positions)
    feet = tuple(spec.left_foot) + tuple(spec.right_foot)
    if is_numpy:
        positions = valid_joints(positions, min_joints=max(feet) + 1, min_frames=2, batched=True)
        return xp.astype(_feet_contacts(xp, xp.astype(positions, xp.float64), threshold, feet), xp.float32)
    positions = valid_tensor(positions, name="positions", min_ndim=3, last_dim=3, min_frames=2, frame_axis=-3)
    return xp.astype(_feet_contacts(xp, positions, threshold, feet), positions.dtype)


def _canonicalize(joints: np.ndarray, *, fixed: bool, tables: _Tables):
    """Steps 1-4: retarget, floor, frame-0 root at x = z = 0, frame 0 facing +Z.

    ``joints (T, J', 3)`` -> positions ``(3, J, T)`` and the (cos, sin) of the
    turn that makes frame 0 face +Z (the bone directions of ``joints`` turned
    by it are the canonical ones).
    """
    positions = _retarget(joints, tables)
    positions[1] -= positions[1].min()
    positions[0] -= positions[0, 0, 0]
    positions[2] -= positions[2, 0, 0]
    if fixed:
        face_direction = _heading(positions, swap_hips=False, smooth=True, tables=tables)[0]
    else:
        # The reference turns frame 0 with the *unsmoothed, correctly ordered*
        # heading, and the IK with the smoothed, swapped one.
        face_direction = _heading(positions[:, :, :1], swap_hips=False, smooth=False, tables=tables)[0]
    cos_a, sin_a = _yaw_cos_sin(_yaw_between(face_direction[None])[0])
    _hml263_kernel.compiled().turn(positions, cos_a, sin_a)
    return positions, (cos_a, sin_a)


def canonical_positions(joints, *, variant: str = "humanml3d", check_up_axis: bool = True,
                        spec: SkeletonSpec = HML22) -> np.ndarray:
    """The positions :func:`joints_to_hml263` (:func:`joints_to_features`) encodes, before featurisation.

    Steps 1-4 of the pipeline: retargeted to the target skeleton, on the
    floor, frame-0 root at x = z = 0, frame 0 facing +Z.  ``hml263_to_joints``
    of the features returns these positions for frames ``0 .. T - 2``.

    Parameters
    ----------
    joints : array_like, shape (T, J', 3), J' >= J of ``spec`` (22)
        As for :func:`joints_to_hml263`.
    variant : {"humanml3d", "fixed"}
    spec : SkeletonSpec
        The skeleton (HumanML3D's 22 joints by default).

    Returns
    -------
    np.ndarray, shape (T, J, 3), float64
    """
    _check_variant(variant)
    tables = _tables(spec)
    positions = _validate_positions(joints, check_up_axis=check_up_axis, spec=spec)
    return _canonicalize(positions, fixed=variant == "fixed", tables=tables)[0].transpose(2, 1, 0)


def joints_to_hml263(
    joints,
    *,
    feet_threshold: float = 0.002,
    variant: Variant = "humanml3d",
    check_up_axis: bool = True,
) -> np.ndarray:
    """Joint positions to HumanML3D 263-dim features.

    The 22-joint case of :func:`joints_to_features` (``spec=HML22``).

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
    return _encode(joints, HML22, feet_threshold, variant, check_up_axis, "joints_to_hml263")


def joints_to_features(
    joints,
    spec: SkeletonSpec = HML22,
    *,
    feet_threshold: float | None = None,
    variant: Variant = "humanml3d",
    check_up_axis: bool = True,
) -> np.ndarray:
    """Joint positions to the HumanML3D-style features of any skeleton.

    Parameters
    ----------
    joints : array_like, shape (T, J', 3), J' >= J of ``spec``
        Joint positions in the spec's units (metres; KIT-ML: millimetres),
        y-up, in the spec's joint order (the first J joints are used), at the
        spec's frame rate (HumanML3D 20 FPS, KIT-ML 12.5 FPS).
    spec : SkeletonSpec
        :data:`~motionkit.skeleton_spec.HML22` (263 channels),
        :data:`~motionkit.skeleton_spec.BODY_HANDS52` (623) or KIT-ML's
        ``with_target(KIT21, joints_03950_gt)`` (251).
    feet_threshold : float, optional
        Contact threshold (squared units per frame); ``spec.contact_threshold``
        by default (0.002 m^2; KIT-ML 0.05 mm^2).
    variant, check_up_axis
        As for :func:`joints_to_hml263`.

    Returns
    -------
    np.ndarray, shape (T - 1, spec.dim), float32
        Channels as in :func:`motionkit.features.layout.layout` of ``spec``.

    Examples
    --------
    >>> from motionkit.skeleton_spec import BODY_HANDS52
    >>> from motionkit.synthetic import walking
    >>> joints = walking(40)                              # (40, 22, 3): a body without hands
    >>> joints_to_features(joints).shape                  # the 22-joint default: HumanML3D's 263
    (39, 263)
    """
    threshold = spec.contact_threshold if feet_threshold is None else feet_threshold
    return _encode(joints, spec, threshold, variant, check_up_axis, "joints_to_features")


def _encode(joints, spec: SkeletonSpec, feet_threshold, variant, check_up_axis, caller: str) -> np.ndarray:
    """The encoder of :func:`joints_to_hml263` and :func:`joints_to_features` for one spec."""
    _check_variant(variant)
    threshold = valid_positive(feet_threshold, name="feet_threshold")
    tables = _tables(spec)
    fixed = variant == "fixed"
    # ``positions`` (3, J, T) stays in the world frame (after canonicalisation).
    joints = _validate_positions(joints, check_up_axis=check_up_axis, spec=spec)
    positions, facing = _canonicalize(joints, fixed=fixed, tables=tables)
    n_out = positions.shape[2] - 1
    features = np.empty((n_out, spec.dim), dtype=np.float32)
    heading = _heading(positions, swap_hips=not fixed, smooth=True, tables=tables)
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
                  tables.ik_fixed if fixed else tables.ik_reference, threshold, features, tables)
    if not np.isfinite(features.sum()):
        frame = int(np.flatnonzero(~np.isfinite(features).all(axis=1))[0])
        raise ParameterError(f"{caller} produced non-finite features from frame {frame}: degenerate input")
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
    """x, y, z ``(..., T, J - 1)`` of joints 1.. from RIC channels ``(..., T, 3 (J - 1))``, the yaw and the root."""
    ric = xp.reshape(ric, tuple(ric.shape[:-1]) + (ric.shape[-1] // 3, 3))
    root_x, _, root_z = root
    turned_x, turned_z = _yaw_rotate(cos_a[..., None], sin_a[..., None], ric[..., 0], ric[..., 2])
    return turned_x + root_x[..., None], ric[..., 1], turned_z + root_z[..., None]


def _place_joints(xp, ric, cos_a, sin_a, root):
    """Joints ``(..., T, J, 3)`` from RIC channels ``(..., T, 3 (J - 1))``, the heading yaw and the root x, y, z."""
    body = xp.stack(_body_coordinates(xp, ric, cos_a, sin_a, root), axis=-1)
    return xp.concat([xp.stack(root, axis=-1)[..., None, :], body], axis=-2)


def _valid_input(features, dim: int = HML263_DIM):
    """(xp, is_numpy, validated features) of ``dim``-channel input, numpy or tensor."""
    xp, is_numpy = namespace(features)
    if is_numpy:
        return xp, True, valid_features(features, dim=dim)
    return xp, False, valid_tensor(features, name="features", min_ndim=2, last_dim=dim)


def recover_root(features, *, variant: Variant = "humanml3d", lengths=None, mask=None, spec: SkeletonSpec = HML22):
    """Root heading and position from 263-dim features (``recover_root_rot_pos``).

    Parameters
    ----------
    features : array_like or torch.Tensor, shape (..., T, 263)
        A tensor stays on its device, keeps its dtype and its gradient.
        ``(..., T, spec.dim)`` for another ``spec`` (the root channels 0:4
        are the same for every skeleton).
    variant : {"humanml3d", "fixed"}
        The variant the features were made with.
    lengths, mask : optional
        For a padded batch ``(B, T, 263)``: valid frames per sequence ``(B,)``
        or a boolean ``(B, T)`` mask; padded frames of the outputs are 0.
    spec : SkeletonSpec
        The skeleton of the features (HumanML3D's 22 joints by default).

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
    xp, is_numpy, array = _valid_input(features, spec.dim)
    data = array[..., : ROOT_HEIGHT.stop]
    data = xp.astype(data, xp.float64) if is_numpy else data
    half_angle, _, _, root = _recover_root(xp, data, variant)
    valid = valid_frame_mask(xp, data, lengths=lengths, mask=mask, n_frames=data.shape[-2])
    return masked(xp, half_angle, valid, trailing=0), masked(xp, xp.stack(root, axis=-1), valid, trailing=1)


def hml263_to_joints(features, *, variant: Variant = "humanml3d", lengths=None, mask=None):
    """263-dim features back to joint positions (``recover_from_ric``).

    The 22-joint case of :func:`features_to_joints`.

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
    return features_to_joints(features, HML22, variant=variant, lengths=lengths, mask=mask)


def features_to_joints(features, spec: SkeletonSpec = HML22, *, variant: Variant = "humanml3d", lengths=None,
                       mask=None):
    """Features of any skeleton back to joint positions (``recover_from_ric``).

    Parameters
    ----------
    features : array_like or torch.Tensor, shape (..., T, spec.dim)
        Features of :func:`joints_to_features` (not normalised).  A tensor
        stays on its device and keeps its dtype and its gradient.
    spec : SkeletonSpec
        The skeleton they were made with (its number of joints fixes the
        layout; the target skeleton is not needed).
    variant, lengths, mask
        As for :func:`hml263_to_joints`.

    Returns
    -------
    np.ndarray or torch.Tensor, shape (..., T, J, 3)
        Joint positions in the spec's units, y-up; dtypes as for
        :func:`hml263_to_joints`.
    """
    _check_variant(variant)
    xp, is_numpy, array = _valid_input(features, spec.dim)
    ric_slice = layout(spec)["ric_positions"]
    n_joints = spec.n_joints
    valid = valid_frame_mask(xp, array, lengths=lengths, mask=mask, n_frames=array.shape[-2])
    if not is_numpy:
        # Slice the used channels once: the backward of every slice of the
        # (B, T, C) input would otherwise fill a full-size zero gradient.
        data = array[..., : ric_slice.stop]
        _, cos_a, sin_a, root = _recover_root(xp, data[..., : ROOT_HEIGHT.stop], variant)
        joints = _place_joints(xp, data[..., ric_slice], cos_a, sin_a, root)
        return masked(xp, joints, valid, trailing=2)
    out_dtype = np.float32 if array.dtype == np.float32 else np.float64
    flat_in = array.reshape(-1, array.shape[-2], spec.dim)
    if flat_in.dtype not in _KERNEL_DTYPES:
        flat_in = flat_in.astype(np.float64)
    joints = np.empty(flat_in.shape[:2] + (n_joints, 3), dtype=out_dtype)
    root_channels = flat_in[..., : ROOT_HEIGHT.stop].astype(np.float64)
    _, cos_a, sin_a, (root_x, _, root_z) = _recover_root(xp, root_channels, variant)
    _hml263_kernel.compiled().place_joints(flat_in, cos_a, sin_a, root_x, root_z, ric_slice.start, joints)
    joints = joints.reshape(array.shape[:-1] + (n_joints, 3))
    return masked(xp, joints, valid, trailing=2)


def mean_std(feature_arrays, *, skip_nan: bool = True, spec: SkeletonSpec = HML22):
    """Dataset statistics in the HumanML3D convention (``cal_mean_variance``).

    ``mean`` is the per-channel mean over all frames of all sequences; ``std``
    is the per-channel standard deviation (ddof 0) *replaced by its average
    within each channel group* of :data:`~motionkit.features.layout.HML263_LAYOUT`
    (which is why the released Std of the binary contacts is one number);
    for another skeleton, the groups of ``layout(spec)`` (KIT-ML's own Mean /
    Std are made by the same script).

    Parameters
    ----------
    feature_arrays : iterable of array_like, each (T_i, 263) (``(T_i, spec.dim)``)
    skip_nan : bool
        Leave out sequences containing NaN (with a warning), as the reference
        does; with ``False`` they raise.
    spec : SkeletonSpec
        The skeleton of the features (HumanML3D's 22 joints by default).

    Returns
    -------
    mean, std : np.ndarray, shape (263,) (``(spec.dim,)``)
        In the dtype of the inputs (float32 for HumanML3D files).
    """
    kept = []
    for index, array in enumerate(feature_arrays):
        array = np.asarray(array)
        if array.ndim != 2 or array.shape[1] != spec.dim or array.shape[0] == 0:
            raise ParameterError(f"sequence {index} must have shape (T, {spec.dim}) with T >= 1, got {array.shape}")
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
    for group in layout(spec).values():
        std[group] = std[group].mean()
    return mean, std
