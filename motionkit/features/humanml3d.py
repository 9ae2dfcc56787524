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
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..exceptions import ParameterError
from ..rotations import qbetween, qinv, qmul
from ..skeleton import (
    FACE_JOINTS,
    HML_NUM_JOINTS,
    HML_TARGET_BONE_LENGTHS,
    LEFT_FOOT_JOINTS,
    LEG_LENGTH_JOINTS,
    RIGHT_FOOT_JOINTS,
    T2M_PARENTS,
    T2M_RAW_OFFSETS,
)
from ..util import valid_features, valid_joints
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


def _bone_paths(parents) -> np.ndarray:
    """(J, J-1) matrix: entry (j, k) is 1 when bone k (ending at joint k+1) lies on root -> j."""
    paths = np.zeros((len(parents), len(parents) - 1))
    for joint in range(1, len(parents)):
        paths[joint] = paths[parents[joint]]
        paths[joint, joint - 1] = 1.0
    return paths


_BONE_PATHS = _bone_paths(T2M_PARENTS)


def _check_variant(variant: str) -> None:
    if variant not in VARIANTS:
        raise ParameterError(f"variant must be one of {VARIANTS}, got {variant!r}")


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.sqrt(np.einsum("...i,...i->...", vectors, vectors))[..., None]


# The forward pipeline works on component-major arrays ``(3, J, T)``: x, y and
# z of every joint are contiguous rows over time, so that bone gathers copy
# whole rows and every rotation is a few whole-array multiply-adds.


def _validate_positions(joints, *, check_up_axis: bool) -> np.ndarray:
    """Validate ``(T, J, 3)`` input and return it component-major, ``(3, 22, T)`` float64."""
    positions = valid_joints(joints, min_joints=HML_NUM_JOINTS, min_frames=2)
    frame0 = positions[0].astype(np.float64)
    right_leg = np.linalg.norm(frame0[5] - frame0[2]) + np.linalg.norm(frame0[8] - frame0[5])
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
    components = np.ascontiguousarray(positions[:, :HML_NUM_JOINTS].transpose(2, 1, 0), dtype=np.float64)
    if check_up_axis:
        spine = components[:, 12] - components[:, 0]
        mean_spine = (spine / np.sqrt((spine * spine).sum(axis=0))).mean(axis=1)
        if abs(mean_spine[2]) > 0.8 and abs(mean_spine[1]) < 0.3:
            raise ParameterError(
                "joints look z-up (the pelvis-to-neck direction points along z in most frames); "
                "expected y-up: convert with joints[..., [0, 2, 1]] * [1, 1, -1] (or pass "
                "check_up_axis=False for a clip that really lies on the floor)"
            )
    return components


def _local_rotations_6d(directions: np.ndarray, root_rot: np.ndarray, ik_parent: np.ndarray) -> np.ndarray:
    """IK rotations of the 21 bones in 6D, ``(T, 21, 6)``.

    ``directions`` are unit bone directions ``(3, 21, T)``.  Each bone's swing
    takes its rest direction u onto its direction v:
    ``(1 + u.v, u x v) / sqrt(2 (1 + u.v))``.  Its local rotation is
    ``conj(parent) * swing``, where the parent is the swing of the bone before
    it, or the root rotation ``root_rot (T, 4)`` (``ik_parent < 0``).
    """
    rx, ry, rz = T2M_RAW_OFFSETS[1:, :, None].transpose(1, 0, 2)
    vx, vy, vz = directions
    sw = 1.0 + rx * vx + ry * vy + rz * vz
    sx, sy, sz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    scale = 1.0 / np.sqrt(2.0 * np.maximum(sw, 1e-12))
    sw, sx, sy, sz = sw * scale, sx * scale, sy * scale, sz * scale
    opposite = sw < 1e-6
    if np.any(opposite):
        # A bone pointing exactly against its rest direction: any half turn.
        rest = np.broadcast_to(T2M_RAW_OFFSETS[1:, None, :], opposite.shape + (3,))[opposite]
        sw[opposite], sx[opposite], sy[opposite], sz[opposite] = qbetween(
            rest, directions.transpose(1, 2, 0)[opposite]
        ).T

    index = np.maximum(ik_parent, 1) - 1
    from_root = ik_parent < 0
    parent = []
    for swing_component, root_component in zip((sw, sx, sy, sz), root_rot.T):
        component = swing_component[index]
        component[from_root] = root_component[: component.shape[1]]
        parent.append(component)
    pw, px, py, pz = parent
    w = pw * sw + px * sx + py * sy + pz * sz
    x = pw * sx - px * sw - py * sz + pz * sy
    y = pw * sy + px * sz - py * sw - pz * sx
    z = pw * sz - px * sy + py * sx - pz * sw
    # First two columns of the rotation matrix of the unit quaternion.
    six_d = np.empty((6,) + w.shape)
    six_d[0] = 1.0 - 2.0 * (y * y + z * z)
    six_d[1] = 2.0 * (x * y + z * w)
    six_d[2] = 2.0 * (x * z - y * w)
    six_d[3] = 2.0 * (x * y - z * w)
    six_d[4] = 1.0 - 2.0 * (x * x + z * z)
    six_d[5] = 2.0 * (y * z + x * w)
    return six_d.transpose(2, 1, 0)


def _heading(positions: np.ndarray, *, swap_hips: bool, smooth: bool) -> np.ndarray:
    """Unit forward direction (T, 3) in the xz plane from hips and shoulders of ``(3, 22, T)``."""
    r_hip, l_hip, r_shoulder, l_shoulder = FACE_JOINTS
    hips = positions[:, r_hip] - positions[:, l_hip]
    if swap_hips:
        # The reference unpacks the hip indices in the wrong order here.
        hips = -hips
    across = hips + positions[:, r_shoulder] - positions[:, l_shoulder]
    across = across / np.sqrt((across * across).sum(axis=0))
    # cross(+y, across) = (across_z, 0, -across_x): the heading lies in the xz plane.
    forward = np.zeros((across.shape[1], 3))
    forward[:, 0] = across[2]
    forward[:, 2] = -across[0]
    if smooth:
        forward = gaussian_filter1d(forward, _HEADING_SIGMA_FRAMES, axis=0, mode="nearest")
    return _unit(forward)


def _retarget(positions: np.ndarray):
    """Keep every bone direction, take the target skeleton's bone lengths.

    ``positions (3, 22, T)`` -> new positions ``(3, 22, T)`` and unit bone
    directions ``(3, 21, T)``.  Equivalent to the reference's
    ``uniform_skeleton`` (IK on the source, then FK with the target offsets),
    whose rotations cancel out exactly.
    """
    bones = positions[:, 1:] - positions[:, T2M_PARENTS[1:]]
    lengths = np.sqrt((bones * bones).sum(axis=0))
    directions = bones / lengths
    src_leg = sum(lengths[j - 1, 0] for j in LEG_LENGTH_JOINTS)
    tgt_leg = sum(HML_TARGET_BONE_LENGTHS[j] for j in LEG_LENGTH_JOINTS)
    # Each joint = scaled root + the sum of the bones on its path from the root.
    out = _BONE_PATHS @ (directions * HML_TARGET_BONE_LENGTHS[1:, None])
    out += positions[:, :1] * (tgt_leg / src_leg)
    return out, directions


def foot_contacts(positions: np.ndarray, *, threshold: float = 0.002) -> np.ndarray:
    """Binary foot contacts ``(T - 1, 4)``: left ankle, left toe, right ankle, right toe.

    A joint is in contact on frame t when its squared displacement to frame
    t + 1, summed over x, y, z, is below ``threshold`` (m^2 per frame).  The
    threshold is per frame, so it means a speed of ``sqrt(threshold) * fps``:
    0.89 m/s at 20 FPS with the HumanML3D default 0.002.

    Parameters
    ----------
    positions : np.ndarray, shape (T, J, 3)
        Joint positions (SMPL order) in metres.
    """
    positions = valid_joints(positions, min_joints=max(RIGHT_FOOT_JOINTS) + 1, min_frames=2)
    return _foot_contacts(np.asarray(positions, dtype=np.float64).transpose(2, 1, 0), threshold)


def _foot_contacts(positions: np.ndarray, threshold: float) -> np.ndarray:
    """:func:`foot_contacts` of component-major positions ``(3, J, T)``."""
    step = np.diff(positions[:, list(LEFT_FOOT_JOINTS + RIGHT_FOOT_JOINTS)], axis=2)
    return ((step * step).sum(axis=0) < threshold).T.astype(np.float32)


def _yaw_rotate_components(components: np.ndarray, cos_a, sin_a) -> np.ndarray:
    """Rotate component-major vectors ``(3, ...)`` about +y (cos / sin broadcast over ``...``)."""
    x, y, z = components
    return np.stack([cos_a * x + sin_a * z, y, cos_a * z - sin_a * x])


def _canonicalize(positions: np.ndarray, *, fixed: bool):
    """Steps 1-4: retarget, floor, frame-0 root at x = z = 0, frame 0 facing +Z.

    ``positions (3, 22, T)`` -> positions ``(3, 22, T)`` and unit bone
    directions ``(3, 21, T)``.
    """
    positions, directions = _retarget(positions)
    positions[1] -= positions[1].min()
    positions[0] -= positions[0, 0, 0]
    positions[2] -= positions[2, 0, 0]
    if fixed:
        face_direction = _heading(positions, swap_hips=False, smooth=True)[0]
    else:
        # The reference turns frame 0 with the *unsmoothed, correctly ordered*
        # heading, and the IK with the smoothed, swapped one.
        face_direction = _heading(positions[:, :, :1], swap_hips=False, smooth=False)[0]
    cos_a, sin_a = _yaw_cos_sin(qbetween(face_direction, _FORWARD))
    return _yaw_rotate_components(positions, cos_a, sin_a), _yaw_rotate_components(directions, cos_a, sin_a)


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
    variant: str = "humanml3d",
    check_up_axis: bool = True,
) -> np.ndarray:
    """Joint positions to HumanML3D 263-dim features.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3), J >= 22
        Joint positions in metres, y-up, SMPL joint order, already at the
        target frame rate (20 FPS for HumanML3D).  Only the first 22 joints
        are used.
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
        implausible bone lengths (e.g. centimetres) or z-up input.

    Examples
    --------
    >>> feats = joints_to_hml263(joints_20fps)          # doctest: +SKIP
    >>> feats.shape
    (T - 1, 263)
    """
    _check_variant(variant)
    fixed = variant == "fixed"
    # ``positions`` (3, 22, T) stays in the world frame (after canonicalisation).
    positions, directions = _canonicalize(_validate_positions(joints, check_up_axis=check_up_axis), fixed=fixed)
    n_out = positions.shape[2] - 1
    features = np.empty((n_out, HML263_DIM), dtype=np.float32)

    features[:, FOOT_CONTACTS] = _foot_contacts(positions, feet_threshold)

    heading = _heading(positions, swap_hips=not fixed, smooth=True)
    root_rot = qbetween(heading, np.broadcast_to(_FORWARD, heading.shape))
    root_rot[0] = (1.0, 0.0, 0.0, 0.0)
    heading_change = qmul(root_rot[1:], qinv(root_rot[:-1]))
    if fixed:
        heading_change = np.where(heading_change[:, :1] < 0, -heading_change, heading_change)
    features[:, ROOT_ROT_VELOCITY] = np.arcsin(np.clip(heading_change[:, 2:3], -1.0, 1.0))

    # IK swing rotations of frames 0 .. T-2 (the last frame is not kept).
    rot6d = _local_rotations_6d(
        directions[:, :, :-1], root_rot, _IK_PARENT_FIXED if fixed else _IK_PARENT_REFERENCE
    )
    features[:, ROTATIONS_6D] = rot6d.reshape(n_out, -1)

    # Root rotations are pure yaws (the heading has no y component), so they
    # are applied as 2D rotations in the xz plane.
    cos_a, sin_a = _yaw_cos_sin(root_rot)
    root = positions[:, 0]
    frame = slice(None, -1) if fixed else slice(1, None)
    root_velocity = _yaw_rotate_components(np.diff(root, axis=1), cos_a[frame], sin_a[frame])
    features[:, ROOT_LINEAR_VELOCITY] = root_velocity[[0, 2]].T

    ric = positions[:, :, :-1].copy()
    ric[0] -= root[0, :-1]
    ric[2] -= root[2, :-1]
    ric = _yaw_rotate_components(ric, cos_a[:-1], sin_a[:-1])
    features[:, ROOT_HEIGHT] = ric[1, 0, :, None]
    features[:, RIC_POSITIONS] = ric[:, 1:].transpose(2, 1, 0).reshape(n_out, -1)
    local_velocity = _yaw_rotate_components(np.diff(positions, axis=2), cos_a[:-1], sin_a[:-1])
    features[:, LOCAL_VELOCITIES] = local_velocity.transpose(2, 1, 0).reshape(n_out, -1)
    return features


def _yaw_cos_sin(quaternions: np.ndarray):
    """cos and sin of the angle of yaw quaternions ``(w, 0, y, 0)``."""
    w, y = quaternions[..., 0], quaternions[..., 2]
    return 1.0 - 2.0 * y * y, 2.0 * w * y


def _yaw_rotate(vectors: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray) -> np.ndarray:
    """Rotate ``(..., 3)`` vectors about +y by the angle with the given cos / sin."""
    out = np.empty_like(vectors)
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    out[..., 0] = cos_a * x + sin_a * z
    out[..., 1] = y
    out[..., 2] = -sin_a * x + cos_a * z
    return out


def _recover_root(data: np.ndarray, variant: str):
    """Half-angles (..., T) and root positions (..., T, 3) from float64 channels 0:4."""
    half_angle = np.zeros(data.shape[:-1])
    np.cumsum(data[..., :-1, 0], axis=-1, out=half_angle[..., 1:])
    # Inverse heading rotation, applied as a plain yaw by -2 * half_angle.
    cos_a, sin_a = np.cos(2.0 * half_angle), -np.sin(2.0 * half_angle)
    step = np.zeros(data.shape[:-1] + (3,))
    step[..., 1:, 0] = data[..., :-1, 1]
    step[..., 1:, 2] = data[..., :-1, 2]
    if variant == "fixed":
        # Velocity of t -> t+1 is stored in the heading frame of t.
        step[..., 1:, :] = _yaw_rotate(step[..., 1:, :], cos_a[..., :-1], sin_a[..., :-1])
    else:
        # The reference stores it in the heading frame of t + 1.
        step = _yaw_rotate(step, cos_a, sin_a)
    root_position = np.cumsum(step, axis=-2)
    root_position[..., 1] = data[..., 3]
    return half_angle, cos_a, sin_a, root_position


def recover_root(features, *, variant: str = "humanml3d"):
    """Root heading and position from 263-dim features (``recover_root_rot_pos``).

    Parameters
    ----------
    features : array_like, shape (..., T, 263)
    variant : {"humanml3d", "fixed"}
        The variant the features were made with.

    Returns
    -------
    heading : np.ndarray, shape (..., T)
        Half-angle (radians) of each frame's root rotation about +y; the
        rotation that turns the world into the heading frame is a turn by
        ``2 * heading``.
    root_position : np.ndarray, shape (..., T, 3)
        Root position in metres.
    """
    _check_variant(variant)
    data = valid_features(features, dim=HML263_DIM)[..., :4].astype(np.float64)
    half_angle, _, _, root_position = _recover_root(data, variant)
    return half_angle, root_position


def hml263_to_joints(features, *, variant: str = "humanml3d") -> np.ndarray:
    """263-dim features back to joint positions (``recover_from_ric``).

    Parameters
    ----------
    features : array_like, shape (..., T, 263)
        HumanML3D features (not normalised), batched over any leading axes.
    variant : {"humanml3d", "fixed"}
        The variant the features were made with.

    Returns
    -------
    np.ndarray, shape (..., T, 22, 3)
        Joint positions in metres, y-up; float32 for float32 input.
    """
    _check_variant(variant)
    array = valid_features(features, dim=HML263_DIM)
    out_dtype = np.float32 if array.dtype == np.float32 else np.float64
    joints = np.empty(array.shape[:-1] + (HML_NUM_JOINTS, 3), dtype=out_dtype)
    if array.ndim == 2:
        _recover_joints(array, variant, joints)
        return joints
    # Batches go through in blocks of about _BLOCK_FRAMES frames, so that the
    # float64 temporaries stay in cache (2-3x faster than one huge block).
    n_frames = array.shape[-2]
    flat_in = array.reshape(-1, n_frames, HML263_DIM)
    flat_out = joints.reshape(-1, n_frames, HML_NUM_JOINTS, 3)
    step = max(1, _BLOCK_FRAMES // n_frames)
    for start in range(0, len(flat_in), step):
        _recover_joints(flat_in[start : start + step], variant, flat_out[start : start + step])
    return joints


#: Frames recovered at a time by :func:`hml263_to_joints` on batches.
_BLOCK_FRAMES = 4096


def _recover_joints(features: np.ndarray, variant: str, out: np.ndarray) -> None:
    """recover_from_ric of validated ``(..., T, 263)`` features into ``out (..., T, 22, 3)``."""
    # Only the root channels and the RIC positions are needed.
    data = features[..., : RIC_POSITIONS.stop].astype(np.float64)
    _, cos_a, sin_a, root_position = _recover_root(data, variant)
    lead = data.shape[:-1]
    ric = _yaw_rotate(
        data[..., RIC_POSITIONS].reshape(lead + (HML_NUM_JOINTS - 1, 3)), cos_a[..., None], sin_a[..., None]
    )
    out[..., 0, :] = root_position
    out[..., 1:, 0] = ric[..., 0] + root_position[..., None, 0]
    out[..., 1:, 1] = ric[..., 1]
    out[..., 1:, 2] = ric[..., 2] + root_position[..., None, 2]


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
        if array.ndim != 2 or array.shape[1] != HML263_DIM:
            raise ParameterError(f"sequence {index} must have shape (T, {HML263_DIM}), got {array.shape}")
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
