"""Closed-form SMPL inverse kinematics: the world joint rotations that place 22 joints.

Joint positions fix the world direction of every bone, but not the twist of a
bone about itself.  Each joint ``k`` with children gets the world rotation
``G_k`` that turns its rest bones ``J_c - J_k`` onto the observed bones
``x_c - x_k``:

- the pelvis (children: hips, spine1) and spine3 (neck, collars) carry three
  bones each, which see all three degrees of freedom: ``G_k`` is the rotation
  that best turns the three rest bones onto the observed ones (Kabsch, by a
  3x3 SVD);
- a joint with one child takes the shortest-arc turn (swing) of its rest bone
  onto the observed bone in its parent's frame, so its local rotation has no
  twist about its rest bone (twist is invisible to joints: this is the
  convention of the fit);
- the leaves (feet, head, wrists) keep their parent's rotation.

On joints of the same rest skeleton (SMPL-representable input) this is exact
to rounding, whatever the pose: there is no iteration and no warm start.
Everything is written once on the array API (:mod:`motionkit._array_api`), so
the same code runs on numpy arrays and on torch tensors on any device; frames
are a batch axis (no per-frame Python loop).
"""

from __future__ import annotations

import numpy as np
from array_api_compat import device

from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS

__all__ = ["CHILDREN", "FITTED_JOINTS", "world_rotations_ik", "joint_positions", "local_rotations", "path_matrix",
           "quaternion_matrix", "swing_matrices", "kabsch"]

#: Children of each of the 22 joints.
CHILDREN = tuple(tuple(int(c) for c in np.flatnonzero(T2M_PARENTS == joint)) for joint in range(HML_NUM_JOINTS))
#: The 17 joints whose rotation moves at least one of the 22 joints (every joint with a child).
FITTED_JOINTS = np.array([joint for joint in range(HML_NUM_JOINTS) if CHILDREN[joint]])


def path_matrix() -> np.ndarray:
    """(22, 21) 0/1: ``[j, c - 1]`` is 1 when bone ``c`` (parent(c) -> c) lies on the path root -> j."""
    path = np.zeros((HML_NUM_JOINTS, HML_NUM_JOINTS - 1))
    for joint in range(1, HML_NUM_JOINTS):  # parents come first: inherit the parent's path
        path[joint] = path[T2M_PARENTS[joint]]
        path[joint, joint - 1] = 1.0
    return path


def _unit(xp, vectors):
    norm = xp.sqrt(xp.sum(vectors * vectors, axis=-1, keepdims=True))
    return vectors / xp.where(norm > 0, norm, xp.ones_like(norm))


def _cross(xp, a, b):
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return xp.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def quaternion_matrix(xp, w, x, y, z):
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions given by their components ``(...)``."""
    rows = (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
    return xp.reshape(xp.stack(rows, axis=-1), tuple(w.shape) + (3, 3))


def _half_turn_axis(direction: np.ndarray) -> np.ndarray:
    """A unit vector orthogonal to ``direction`` (3,): the axis of the half turn onto ``-direction``."""
    other = np.eye(3)[np.argmin(np.abs(direction))]
    axis = np.cross(direction, other)
    return axis / np.linalg.norm(axis)


def swing_matrices(xp, rest_direction: np.ndarray, targets):
    """Shortest-arc rotations ``(..., 3, 3)`` turning the unit ``rest_direction`` (3,) onto ``targets`` (..., 3).

    A zero target gives the identity; an exactly opposite one a half turn
    about a fixed axis orthogonal to ``rest_direction``.
    """
    rest = xp.asarray(rest_direction, dtype=targets.dtype, device=device(targets))
    target = _unit(xp, targets)
    w = 1.0 + xp.sum(rest * target, axis=-1)
    axis = _cross(xp, xp.broadcast_to(rest, target.shape), target)
    # 1 + cos < 1e-12: within ~1e-6 rad of a half turn, whose axis the cross product no longer gives.
    opposite = w < 1e-12
    half_turn = xp.asarray(_half_turn_axis(rest_direction), dtype=targets.dtype, device=device(targets))
    axis = xp.where(opposite[..., None], xp.broadcast_to(half_turn, axis.shape), axis)
    w = xp.where(opposite, xp.zeros_like(w), w)
    norm = xp.sqrt(w * w + xp.sum(axis * axis, axis=-1))
    return quaternion_matrix(xp, w / norm, axis[..., 0] / norm, axis[..., 1] / norm, axis[..., 2] / norm)


def kabsch(xp, rest_bones, observed):
    """Rotations ``(..., 3, 3)`` minimising ``sum_i |R a_i - b_i|^2``.

    Parameters
    ----------
    rest_bones : array, shape (n, 3)
        The ``a_i`` (rest bones of one joint).
    observed : array, shape (..., n, 3)
        The ``b_i``.
    """
    covariance = xp.matmul(xp.matrix_transpose(observed), rest_bones)  # sum_i b_i a_i^T
    u, _, vh = xp.linalg.svd(covariance, full_matrices=False)
    # A reflection would fit better when the bones are mirrored: flip the weakest direction instead.
    flip = xp.sign(xp.linalg.det(xp.matmul(u, vh)))
    ones = xp.ones_like(flip)
    u = u * xp.stack([ones, ones, flip], axis=-1)[..., None, :]
    return xp.matmul(u, vh)



def world_rotations_ik(xp, positions, rest):
    """World rotations and translation that place ``positions`` with the ``rest`` skeleton.

    Parameters
    ----------
    xp : namespace
        The array namespace of ``positions`` (:func:`motionkit._array_api.namespace`).
    positions : array, shape (F, 22, 3)
        Joint positions, metres, SMPL order.
    rest : array, shape (22, 3)
        Rest joints, same namespace, dtype and device.

    Returns
    -------
    world : array, shape (F, 22, 3, 3)
        World rotation of every joint (leaves: their parent's).
    translation : array, shape (F, 3)
        SMPL ``transl``: ``positions[:, 0] - rest[0]``.
    """
    rest_np = np.asarray(_as_numpy(rest), dtype=np.float64)
    world = [None] * HML_NUM_JOINTS
    for joint in range(HML_NUM_JOINTS):
        children = CHILDREN[joint]
        parent = int(T2M_PARENTS[joint])
        if len(children) > 1:
            rest_bones = rest[list(children)] - rest[joint]
            observed = xp.stack([positions[:, c] - positions[:, joint] for c in children], axis=1)
            world[joint] = kabsch(xp, rest_bones, observed)
        elif len(children) == 1:
            child = children[0]
            rest_bone = rest_np[child] - rest_np[joint]
            bone = positions[:, child] - positions[:, joint]
            # The observed bone in the parent's frame: the swing is the local rotation.
            local_bone = xp.matmul(xp.matrix_transpose(world[parent]), bone[..., None])[..., 0]
            world[joint] = xp.matmul(world[parent], swing_matrices(xp, rest_bone / np.linalg.norm(rest_bone),
                                                                  local_bone))
        else:
            world[joint] = world[parent]
    return xp.stack(world, axis=1), positions[:, 0] - rest[0]


def _as_numpy(array) -> np.ndarray:
    if isinstance(array, np.ndarray):
        return array
    return array.detach().cpu().numpy() if hasattr(array, "detach") else np.asarray(array)


def joint_positions(xp, world, translation, rest, path):
    """The 22 joints ``(F, 22, 3)`` of world rotations ``(F, 22, 3, 3)`` (forward kinematics).

    ``p_0 = J_0 + transl`` and ``p_c = p_parent + G_parent (J_c - J_parent)``:
    the sum of the posed bones along the path (``path``: :func:`path_matrix`,
    in ``xp``).
    """
    parents = list(int(p) for p in T2M_PARENTS[1:])
    offsets = rest[1:] - rest[parents]
    bones = xp.matmul(world[:, parents], offsets[..., None])[..., 0]  # (F, 21, 3)
    return xp.matmul(path, bones) + (rest[0] + translation)[:, None, :]


def local_rotations(xp, world):
    """Local rotations ``(F, 22, 3, 3)``: ``G_parent^T G_k`` (the pelvis: its world rotation)."""
    parents = list(int(p) for p in T2M_PARENTS[1:])
    local = xp.matmul(xp.matrix_transpose(world[:, parents]), world[:, 1:])
    return xp.concat([world[:, :1], local], axis=1)
