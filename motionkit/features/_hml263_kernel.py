"""Compiled frame loops of :func:`~motionkit.features.joints_to_hml263` and ``hml263_to_joints``.

Retargeting, the IK rotations, the root-relative positions and the velocities
are about 100 arithmetic operations per bone and frame.  As whole-array numpy
passes each of them is a trip through memory and a temporary array; loops over
frames and bones keep the intermediates in registers and write every output
number once.  numba compiles these functions on first use (cached on disk next
to this file, or in the user's cache when that is not writable);
``NUMBA_DISABLE_JIT=1`` runs them as plain Python, which is how the mutation
tests see them (scripts/mutation.py).

Every expression keeps the operation order of the numpy formulation it
replaced (``rotations.qmul_conj_parts``, ``rotations.cont6d_parts``, the yaw
rotation ``cos * x + sin * z``), and numba compiles without fast-math, so each
rounding is the same IEEE operation and the features are bit-identical to it.
"""

from __future__ import annotations

import functools
from typing import Callable, NamedTuple

import numpy as np

#: Frames per block of :func:`encode` (its swing scratch, 21 x 4 x 64 float64, is 43 KB).
_BLOCK_FRAMES = 64


def _load_block(joints, start, stop, block):
    """``block[axis, joint, i] = joints[start + i, joint, axis]`` in float64: contiguous rows over frames."""
    for frame in range(start, stop):
        for joint in range(block.shape[1]):
            for axis in range(3):
                block[axis, joint, frame - start] = np.float64(joints[frame, joint, axis])


def retarget(joints, parents, target_lengths, leg_bones, target_leg, out):
    """Positions ``out (3, J, T)`` of the target skeleton for ``joints (T, J, 3)``.

    Every bone (joint minus its parent, in float64) keeps its direction and
    takes its target length; every joint is at the sum of those bones on its
    path from the root (added root first), plus the root scaled by
    ``target_leg`` over the frame-0 length of the bones ``leg_bones``.  Returns
    the shortest bone length (a zero-length bone has no direction and gives
    non-finite positions; the caller checks).
    """
    n_joints, n_frames = out.shape[1], out.shape[2]
    block = np.empty((3, n_joints, _BLOCK_FRAMES))
    # path[:, 0] stays +0.0: the sums start there, as a product with a 0/1 path matrix would.
    path = np.zeros((3, n_joints, _BLOCK_FRAMES))
    lengths = np.empty(_BLOCK_FRAMES)
    root_scale, shortest = 0.0, np.inf
    for start in range(0, n_frames, _BLOCK_FRAMES):
        n = min(_BLOCK_FRAMES, n_frames - start)
        _load_block(joints, start, start + n, block)
        if start == 0:
            # The frame-0 leg length: a sum of two, exact in either order.
            legs = [np.sqrt(_squared_bone(block, bone + 1, parents[bone + 1], 0)) for bone in leg_bones]
            root_scale = target_leg / (legs[0] + legs[1])
        for axis in range(3):
            for i in range(n):
                out[axis, 0, start + i] = path[axis, 0, i] + block[axis, 0, i] * root_scale
        for joint in range(1, n_joints):
            parent, target = parents[joint], target_lengths[joint]
            for i in range(n):
                lengths[i] = np.sqrt(_squared_bone(block, joint, parent, i))
            for axis in range(3):
                for i in range(n):
                    direction = (block[axis, joint, i] - block[axis, parent, i]) / lengths[i]
                    path[axis, joint, i] = path[axis, parent, i] + direction * target
                    out[axis, joint, start + i] = path[axis, joint, i] + block[axis, 0, i] * root_scale
            for i in range(n):
                if not lengths[i] >= shortest:
                    shortest = lengths[i]
    return shortest


def _squared_bone(block, joint, parent, i):
    """Squared length of the bone parent -> joint of frame ``i`` of a block ``(3, J, n)``."""
    x = block[0, joint, i] - block[0, parent, i]
    y = block[1, joint, i] - block[1, parent, i]
    z = block[2, joint, i] - block[2, parent, i]
    return x * x + y * y + z * z


def directions(joints, parents, cos, sin, start, stop, out):
    """Unit bone directions ``out (3, J - 1, stop - start)`` of frames ``start:stop``, turned about +y.

    Bone k is joint k + 1 minus its parent (float64) over its length; the turn
    by (cos, sin) is ``cos x + sin z, cos z - sin x``, the facing rotation of
    frame 0 that :func:`turn` applies to the positions.
    """
    n = stop - start
    block = np.empty((3, out.shape[1] + 1, n))
    _load_block(joints, start, stop, block)
    for joint in range(1, out.shape[1] + 1):
        parent = parents[joint]
        for i in range(n):
            length = np.sqrt(_squared_bone(block, joint, parent, i))
            x = (block[0, joint, i] - block[0, parent, i]) / length
            y = (block[1, joint, i] - block[1, parent, i]) / length
            z = (block[2, joint, i] - block[2, parent, i]) / length
            out[0, joint - 1, i] = cos * x + sin * z
            out[1, joint - 1, i] = y
            out[2, joint - 1, i] = cos * z - sin * x


def turn(rows, cos, sin):
    """Turn ``rows (3, n, T)`` about +y in place: x, z <- cos x + sin z, cos z - sin x."""
    for item in range(rows.shape[1]):
        for frame in range(rows.shape[2]):
            x, z = rows[0, item, frame], rows[2, item, frame]
            rows[0, item, frame] = cos * x + sin * z
            rows[2, item, frame] = cos * z - sin * x


def _swing_block(block_directions, bone, axes, signs, n_frames, swing):
    """Swings ``(4, n_frames)`` of bone ``bone`` from ``block_directions (3, 21, >= n_frames)``, as (w, x, y, z)."""
    d0, d1, d2, d3 = block_directions[axes[0, bone], bone], block_directions[axes[1, bone], bone], \
        block_directions[axes[2, bone], bone], block_directions[axes[3, bone], bone]
    s0, s1, s2, s3 = signs[0, bone], signs[1, bone], signs[2, bone], signs[3, bone]
    for i in range(n_frames):
        w = 1.0 + d0[i] * s0
        # 1 / sqrt(2 * np.maximum(w, 1e-12)), NaN included.
        scale = 1.0 / np.sqrt(2.0 * (w if (w >= 1e-12 or w != w) else 1e-12))
        swing[0, i] = w * scale
        swing[1, i] = d1[i] * s1 * scale
        swing[2, i] = d2[i] * s2 * scale
        swing[3, i] = d3[i] * s3 * scale


def _rotations_block(swing, parent, start, stop, features, at):
    """6D of ``conj(parent) * swing`` (each ``(4, block)``) on frames ``start:stop`` into channels ``at:at + 6``."""
    for frame in range(start, stop):
        i = frame - start
        w1, x1, y1, z1 = parent[0, i], parent[1, i], parent[2, i], parent[3, i]
        w2, x2, y2, z2 = swing[0, i], swing[1, i], swing[2, i], swing[3, i]
        w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
        x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
        y = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
        z = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
        xy, zw, zz = x * y, z * w, z * z
        features[frame, at] = 1.0 - 2.0 * (y * y + zz)
        features[frame, at + 1] = 2.0 * (xy + zw)
        features[frame, at + 2] = 2.0 * (x * z - y * w)
        features[frame, at + 3] = 2.0 * (xy - zw)
        features[frame, at + 4] = 1.0 - 2.0 * (x * x + zz)
        features[frame, at + 5] = 2.0 * (y * z + x * w)


def _turned_block(a, b, shift, cos_a, sin_a, start, stop, features, at):
    """Channels ``at:at + 3`` of frames ``start:stop``: ``d = a[:, t + shift] - b[:, t]`` with (x, z) turned.

    ``a, b (3, T)`` rows x, y, z; the turn by (cos, sin) of the frame is
    ``cos x + sin z, cos z - sin x``.
    """
    for frame in range(start, stop):
        cos, sin = cos_a[frame], sin_a[frame]
        x = a[0, frame + shift] - b[0, frame]
        z = a[2, frame + shift] - b[2, frame]
        features[frame, at] = cos * x + sin * z
        features[frame, at + 1] = a[1, frame + shift] - b[1, frame]
        features[frame, at + 2] = cos * z - sin * x


def encode(positions, joints, parents, facing, root_rot, cos_a, sin_a, ik_parent, swing_axes, swing_signs, feet,
           threshold, overrides, features, starts, opposite):
    """Foot contacts, 6D IK rotations, RIC positions and local velocities of every output frame into ``features``.

    ``positions (3, 22, T)`` in the world frame; the bone directions are those
    of ``joints (T, J, 3)`` (``parents (J,)``) turned by ``facing`` (cos, sin),
    as :func:`directions` gives them; ``root_rot (T, 4)`` and its yaw
    ``cos_a, sin_a (T,)``.
    ``ik_parent (21,)``: the joint whose bone's swing is the parent rotation of
    bone k, or -1 for the root rotation.  ``swing_axes, swing_signs (4, 21)``:
    bone k's rest direction is the axis ``signs[0, k] * e[axes[0, k]]``, so
    ``u.v`` and the components of ``u x v`` are ``signs[i, k] * v[axes[i, k]]``;
    the swing is ``(1 + u.v, u x v) / sqrt(2 (1 + u.v))``.  A foot joint of
    ``feet (4,)`` is in contact when its squared step to the next frame is below
    ``threshold``.  ``features (T - 1, 263)``; ``starts``: first channel of the
    contacts, rotations, RIC positions and velocities.

    A swing with w below 1e-6 (a bone against its rest direction: the formula
    has no shortest arc) is replaced by the row ``(frame, bone, w, x, y, z)`` of
    ``overrides (K, 6)`` for it.  Without overrides (K = 0), the ``(frame, bone)``
    of each such swing goes to ``opposite (capacity, 2)`` and the count is
    returned (the features are complete when it is 0).
    """
    contact_start, rot_start, ric_start, vel_start = starts[0], starts[1], starts[2], starts[3]
    n_bones, n_out = ik_parent.shape[0], features.shape[0]
    # Frame blocks, bone by bone: the inner loops run over contiguous frames, and
    # the directions and swings of one block (the parents of the next bones) stay in cache.
    block_directions = np.empty((3, n_bones, _BLOCK_FRAMES))
    swing = np.empty((n_bones, 4, _BLOCK_FRAMES))
    root = np.empty((4, _BLOCK_FRAMES))
    # RIC is relative to the root in x and z only: y is taken minus +0.0 (exact).
    ric_origin = np.zeros((3, positions.shape[2]))
    ric_origin[0], ric_origin[2] = positions[0, 0], positions[2, 0]
    found = 0
    for start in range(0, n_out, _BLOCK_FRAMES):
        stop = min(start + _BLOCK_FRAMES, n_out)
        for frame in range(start, stop):
            for part in range(4):
                root[part, frame - start] = root_rot[frame, part]
        for index in range(feet.shape[0]):
            x, y, z = positions[0, feet[index]], positions[1, feet[index]], positions[2, feet[index]]
            for frame in range(start, stop):
                dx, dy, dz = x[frame + 1] - x[frame], y[frame + 1] - y[frame], z[frame + 1] - z[frame]
                features[frame, contact_start + index] = 1.0 if dx * dx + dy * dy + dz * dz < threshold else 0.0
        directions(joints, parents, facing[0], facing[1], start, stop, block_directions)
        for bone in range(n_bones):
            _swing_block(block_directions, bone, swing_axes, swing_signs, stop - start, swing[bone])
            for frame in range(start, stop):
                if swing[bone, 0, frame - start] < 1e-6 and overrides.shape[0] == 0:
                    if found < opposite.shape[0]:
                        opposite[found, 0], opposite[found, 1] = frame, bone
                    found += 1
            for row in range(overrides.shape[0]):
                if overrides[row, 1] == bone and start <= overrides[row, 0] < stop:
                    for part in range(4):
                        swing[bone, part, int(overrides[row, 0]) - start] = overrides[row, 2 + part]
            parent = ik_parent[bone]
            _rotations_block(swing[bone], root if parent < 0 else swing[parent - 1], start, stop, features,
                             rot_start + 6 * bone)
        for bone in range(n_bones):
            # Root-relative, turned into the heading frame.
            _turned_block(positions[:, bone + 1], ric_origin, 0, cos_a, sin_a, start, stop, features,
                          ric_start + 3 * bone)
        for joint in range(n_bones + 1):
            # The step to the next frame, turned into the heading frame.
            _turned_block(positions[:, joint], positions[:, joint], 1, cos_a, sin_a, start, stop, features,
                          vel_start + 3 * joint)
    return found


def place_joints(features, cos_a, sin_a, root_x, root_z, ric_start, out):
    """Joints ``out (N, T, 22, 3)`` from the RIC channels of ``features (N, T, C)`` and the root motion.

    ``cos_a, sin_a (N, T)``: the world-from-heading yaw of each frame;
    ``root_x, root_z (N, T)``: the root position (its height is channel 3).
    Joint j + 1 is at the RIC position ``ric_start + 3 j`` turned by the yaw
    (``cos x + sin z, cos z - sin x``) plus the root in x and z.  Computed in
    float64, stored in the dtype of ``out``.
    """
    n_joints = out.shape[2]
    for sequence in range(out.shape[0]):
        for frame in range(out.shape[1]):
            cos, sin = cos_a[sequence, frame], sin_a[sequence, frame]
            x0, z0 = root_x[sequence, frame], root_z[sequence, frame]
            out[sequence, frame, 0, 0] = x0
            out[sequence, frame, 0, 1] = np.float64(features[sequence, frame, 3])
            out[sequence, frame, 0, 2] = z0
            for joint in range(1, n_joints):
                at = ric_start + 3 * (joint - 1)
                x = np.float64(features[sequence, frame, at])
                z = np.float64(features[sequence, frame, at + 2])
                out[sequence, frame, joint, 0] = (cos * x + sin * z) + x0
                out[sequence, frame, joint, 1] = np.float64(features[sequence, frame, at + 1])
                out[sequence, frame, joint, 2] = (cos * z - sin * x) + z0


class Kernels(NamedTuple):
    """The compiled entry points (same names and arguments as the functions above)."""

    retarget: Callable
    turn: Callable
    directions: Callable
    encode: Callable
    place_joints: Callable


@functools.cache
def compiled() -> Kernels:
    """The kernels, compiled with numba on first use (``import motionkit`` does not load numba)."""
    import numba
    import numba.extending

    def jit(function):
        # error_model="numpy": a division by zero gives inf / NaN as in numpy, not ZeroDivisionError.
        try:
            return numba.njit(cache=True, nogil=True, error_model="numpy")(function)
        except RuntimeError:
            # No writable cache location (read-only install and home): compile per process.
            return numba.njit(nogil=True, error_model="numpy")(function)

    # The helpers compile inline into their callers (plain Python under NUMBA_DISABLE_JIT).
    for helper in (_load_block, _squared_bone, _swing_block, _rotations_block, _turned_block, directions):
        numba.extending.register_jitable(helper)
    return Kernels(jit(retarget), jit(turn), jit(directions), jit(encode), jit(place_joints))
