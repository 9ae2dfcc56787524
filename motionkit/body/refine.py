"""Batched damped Newton steps on the frames the closed-form IK leaves off (non-SMPL joints).

Joints that a body with the given rest skeleton can take (SMPL-representable
input) are placed exactly by :mod:`motionkit.body.ik`.  Other input (another
skeleton's bone lengths, noise, a generated motion) is not: the IK turns each
bone the right way, but bone-length errors add up along the chains.  Every
frame whose worst joint is further than ``tolerance`` from its target then
minimises its own ``sum_j |p_j - x_j|^2 / 2``, all such frames at once:

- unknowns per frame: a small world rotation ``w_k`` of each of the 17 joints
  with a child (``G_k <- exp([w_k]) G_k``: no axis-angle wrap, no gimbal) and
  the translation.  In world rotations each posed bone ``b_c = G_parent(c)
  (J_c - J_parent(c))`` turns with one joint only, and a turn of joint ``k``
  moves everything below its bone ``c`` by ``w_k x b_c``;
- steps: one Gauss-Newton step, then Newton steps, whose Hessian adds the
  curvature of the turns (``exp([w]) b = b + w x b + w x (w x b) / 2``): a limb
  that cannot reach its target (another skeleton's bone lengths) then
  converges in a few steps instead of crawling;
- a joint with one child cannot be seen turning about its own bone: steps turn
  it only about axes orthogonal to the bone (twist is left to the IK);
- a Levenberg-Marquardt damping per frame, raised when a step does not lower
  that frame's cost (the step is then not taken), lowered when it does;
- a frame stops when it is within ``tolerance``, when its cost stops falling,
  or after ``max_iterations`` steps.

The linear system of a step is solved by elimination along the kinematic
tree (:mod:`motionkit.body.tree_solve`): a few 3x3 products per joint, batched
over frames, instead of a dense 54x54 solve per frame.  Written on the array
API: numpy arrays or torch tensors on any device.
"""

from __future__ import annotations

import numpy as np
from array_api_compat import device

from .._array_api import asarray_like
from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS
from .ik import CHILDREN, joint_positions, quaternion_matrix
from .tree_solve import tree_step

__all__ = ["refine_frames", "rotation_exp", "apply_step", "joint_cost"]

_PARENTS = [int(p) for p in T2M_PARENTS[1:]]
#: Gauss-Newton steps before the Newton steps (far from the optimum the Hessian can be indefinite).
_GAUSS_NEWTON_STEPS = 1
#: Relative change of a frame's cost below which it has converged (positions then within ~1e-5 of the
#: residual of the optimum: micrometres).
_STALL = 1e-10
_INITIAL_DAMPING = 1e-3


def rotation_exp(xp, vectors):
    """Rotation matrices ``exp([w])`` ``(..., 3, 3)`` of rotation vectors ``(..., 3)`` (radians)."""
    angle = xp.sqrt(xp.sum(vectors * vectors, axis=-1))
    small = angle < 1e-8
    safe = xp.where(small, xp.ones_like(angle), angle)
    scale = xp.where(small, 0.5 - angle * angle / 48.0, xp.sin(0.5 * safe) / safe)  # sin(a/2) / a
    return quaternion_matrix(xp, xp.cos(0.5 * angle), scale * vectors[..., 0], scale * vectors[..., 1],
                             scale * vectors[..., 2])


def joint_cost(xp, world, translation, rest, targets, path):
    residual = joint_positions(xp, world, translation, rest, path) - targets
    return residual, xp.sum(xp.reshape(residual * residual, (residual.shape[0], -1)), axis=-1)


def apply_step(xp, world, translation, turns, move):
    """Turn every joint by ``exp([w])`` in the world (leaves follow their parents) and move the root."""
    turned = xp.matmul(rotation_exp(xp, turns), world)
    columns = [turned[:, joint] if CHILDREN[joint] else None for joint in range(HML_NUM_JOINTS)]
    for joint in range(HML_NUM_JOINTS):
        if columns[joint] is None:
            columns[joint] = columns[int(T2M_PARENTS[joint])]
    return xp.stack(columns, axis=1), translation + move


def _iterate(xp, state, rest, targets, path, damping, newton: bool):
    """One damped step of every frame in ``state``; returns the new state, damping and which frames stalled."""
    world, translation, residual, cost = state
    offsets = rest[1:] - rest[_PARENTS]
    bones = xp.matmul(world[:, _PARENTS], offsets[..., None])[..., 0]
    turns, moves = tree_step(xp, bones, residual, residual[..., None], xp.matrix_transpose(path), damping, newton)
    new_world, new_translation = apply_step(xp, world, translation, turns[..., 0], moves[:, 0, :, 0])
    new_residual, new_cost = joint_cost(xp, new_world, new_translation, rest, targets, path)
    better = new_cost < cost
    world = xp.where(better[:, None, None, None], new_world, world)
    translation = xp.where(better[:, None], new_translation, translation)
    residual = xp.where(better[:, None, None], new_residual, residual)
    # Converged: the step changed the cost by rounding only (taken or not).
    stalled = xp.abs(cost - new_cost) <= _STALL * cost
    cost = xp.where(better, new_cost, cost)
    damping = xp.where(better, xp.where(damping > 3e-12, damping / 3.0, damping), damping * 10.0)
    return (world, translation, residual, cost), damping, stalled


def refine_frames(xp, world, translation, targets, rest, path, *, max_iterations: int, tolerance: float):
    """Least-squares refinement of the frames whose worst joint error is above ``tolerance``.

    Parameters
    ----------
    xp : namespace
    world : array, shape (F, 22, 3, 3)
        World rotations (from :func:`motionkit.body.ik.world_rotations_ik`).
    translation : array, shape (F, 3)
    targets : array, shape (F, 22, 3)
        Joint positions to match, metres.
    rest : array, shape (22, 3)
        Rest joints of the body.
    path : array, shape (22, 21)
        :func:`motionkit.body.ik.path_matrix` in ``xp``.
    max_iterations : int
        Steps at most per frame.
    tolerance : float
        Metres: frames whose every joint is this close are left as they are.

    Returns
    -------
    world, translation : arrays like the inputs (new arrays; refined frames replaced)
    refined : np.ndarray of int
        The frames that were refined.
    """
    world, translation = xp.asarray(world, copy=True), xp.asarray(translation, copy=True)
    residual, cost = joint_cost(xp, world, translation, rest, targets, path)
    worst = xp.max(xp.sum(residual * residual, axis=-1), axis=-1)
    active = np.flatnonzero(_to_numpy(worst) > tolerance * tolerance)
    refined = active.copy()
    damping = asarray_like(xp, np.full(len(active), _INITIAL_DAMPING), cost)
    for iteration in range(max_iterations if len(active) else 0):
        index = _index(xp, active, world)
        state = (world[index], translation[index], residual[index], cost[index])
        state, damping, stalled = _iterate(xp, state, rest, targets[index], path, damping,
                                           iteration >= _GAUSS_NEWTON_STEPS)
        world[index], translation[index], residual[index], cost[index] = state
        frame_worst = xp.max(xp.sum(state[2] * state[2], axis=-1), axis=-1)
        going = _to_numpy(~(stalled | (frame_worst <= tolerance * tolerance) | (damping > 1e10))).astype(bool)
        active, damping = active[going], damping[_index(xp, np.flatnonzero(going), world)]
        if not len(active):
            break
    return world, translation, refined


def _index(xp, indices: np.ndarray, like):
    return xp.asarray(np.asarray(indices, dtype=np.int64), device=device(like))


def _to_numpy(array) -> np.ndarray:
    return array.detach().cpu().numpy() if hasattr(array, "detach") else np.asarray(array)
