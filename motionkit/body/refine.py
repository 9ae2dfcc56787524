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

The linear system of a step is solved by elimination along the kinematic tree
(leaves first): the part of the body below a joint reacts to everything above
it only through that joint's displacement (3 numbers), so each joint costs a
few 3x3 products, batched over frames, instead of a dense 54x54 solve per
frame.  Written on the array API: numpy arrays or torch tensors on any device.
"""

from __future__ import annotations

import numpy as np
from array_api_compat import device

from .._array_api import asarray_like
from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS
from .ik import CHILDREN, FITTED_JOINTS, joint_positions, quaternion_matrix

__all__ = ["refine_frames", "rotation_exp", "newton_step", "apply_step", "joint_cost"]

_PARENTS = [int(p) for p in T2M_PARENTS[1:]]
#: Gauss-Newton steps before the Newton steps (far from the optimum the Hessian can be indefinite).
_GAUSS_NEWTON_STEPS = 1
#: Relative decrease of a frame's cost below which it has converged.
_STALL = 1e-12
_INITIAL_DAMPING = 1e-3


def rotation_exp(xp, vectors):
    """Rotation matrices ``exp([w])`` ``(..., 3, 3)`` of rotation vectors ``(..., 3)`` (radians)."""
    angle = xp.sqrt(xp.sum(vectors * vectors, axis=-1))
    small = angle < 1e-8
    safe = xp.where(small, xp.ones_like(angle), angle)
    scale = xp.where(small, 0.5 - angle * angle / 48.0, xp.sin(0.5 * safe) / safe)  # sin(a/2) / a
    return quaternion_matrix(xp, xp.cos(0.5 * angle), scale * vectors[..., 0], scale * vectors[..., 1],
                             scale * vectors[..., 2])


def _skew(xp, vectors):
    zero = xp.zeros_like(vectors[..., 0])
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    rows = (zero, -z, y, z, zero, -x, -y, x, zero)
    return xp.reshape(xp.stack(rows, axis=-1), tuple(vectors.shape[:-1]) + (3, 3))


def _inverse3(xp, matrices):
    """Inverses of 3x3 matrices ``(..., 3, 3)`` by their adjugate (one vectorised expression, no LAPACK loop)."""
    m = [[matrices[..., i, j] for j in range(3)] for i in range(3)]
    cofactor = [[m[(j + 1) % 3][(i + 1) % 3] * m[(j + 2) % 3][(i + 2) % 3]
                 - m[(j + 1) % 3][(i + 2) % 3] * m[(j + 2) % 3][(i + 1) % 3] for j in range(3)] for i in range(3)]
    determinant = m[0][0] * cofactor[0][0] + m[0][1] * cofactor[1][0] + m[0][2] * cofactor[2][0]
    rows = [cofactor[i][j] / determinant for i in range(3) for j in range(3)]
    return xp.reshape(xp.stack(rows, axis=-1), tuple(matrices.shape[:-2]) + (3, 3))


def _transpose(xp, matrices):
    return xp.matrix_transpose(matrices)


def _joint_system(xp, joint, bones, below, models, damping, newton: bool):
    """Eliminate joint ``joint``'s turn: its system ``(H^-1, C, e)`` and the model ``(K, g)`` of its subtree.

    ``models[c] = (K_c, g_c)``: the cost of the subtree of child ``c`` is
    ``u^T K_c u / 2 + g_c^T u`` in the displacement ``u`` of ``c`` (its turns
    eliminated; ``g`` has one column per right-hand side).  ``u_c = u + B_c w``
    with ``B_c = -[b_c]x``.
    """
    eye = xp.eye(3, dtype=bones.dtype, device=device(bones))
    stiffness, coupling, gradient, curvature = 0.0, 0.0, 0.0, 0.0
    stiffness_below, gradient_below = 0.0, 0.0
    children = CHILDREN[joint]
    for child in children:
        bone = bones[:, child - 1]
        turn = -_skew(xp, bone)  # B_c
        k_child, g_child = models[child]
        k_turn = xp.matmul(k_child, turn)
        stiffness = stiffness + xp.matmul(_transpose(xp, turn), k_turn)
        coupling = coupling + k_turn
        gradient = gradient + xp.matmul(_transpose(xp, turn), g_child)
        stiffness_below, gradient_below = stiffness_below + k_child, gradient_below + g_child
        if newton:
            residual = below[:, child - 1]
            dot = xp.sum(residual * bone, axis=-1)[:, None, None]
            outer = residual[:, :, None] * bone[:, None, :]
            curvature = curvature + 0.5 * (outer + _transpose(xp, outer)) - dot * eye
    hessian = stiffness + curvature
    if len(children) == 1:
        # Only swings: the turn about the bone is no unknown (unit weight on it, curvature projected off it).
        axis = bones[:, children[0] - 1]
        axis = axis / xp.sqrt(xp.sum(axis * axis, axis=-1))[:, None]
        along = axis[:, :, None] * axis[:, None, :]
        across = eye - along
        hessian = stiffness + xp.matmul(across, xp.matmul(curvature, across)) + along if newton else stiffness + along
    scale = xp.sum(xp.linalg.diagonal(stiffness), axis=-1) / 3.0
    inverse = _inverse3(xp, hessian + (damping * scale)[:, None, None] * eye)
    reduced = xp.matmul(coupling, inverse)
    k_joint = eye + stiffness_below - xp.matmul(reduced, _transpose(xp, coupling))
    return (inverse, coupling, gradient), (k_joint, gradient_below - xp.matmul(reduced, gradient))



def newton_step(xp, bones, residual, rhs, path_t, damping, newton: bool):
    """One damped (Gauss-)Newton step of every frame, by elimination along the tree (leaves first).

    Parameters
    ----------
    bones : array, shape (F, 21, 3)
        Posed bones ``b_c``.
    residual : array, shape (F, 22, 3)
        ``p - x``: the curvature of the Newton steps.
    rhs : array, shape (F, 22, 3, M)
        Right-hand sides: joint residuals whose step is wanted (``residual[..., None]``
        for the fit; the shape step adds the joints' derivatives by ``betas``).
    path_t : array, shape (21, 22)
        Transposed :func:`motionkit.body.ik.path_matrix`.
    damping : array, shape (F,)

    Returns
    -------
    turns : array, shape (F, 22, 3, M)
        World rotation vectors of the joints (0 for leaves) for each right-hand side.
    moves : array, shape (F, 22, 3, M)
        The joints' displacement under that step (``J @ step``); ``moves[:, 0]`` is the translation step.
    """
    below = xp.matmul(path_t, residual)  # (F, 21, 3): residual summed below each bone
    eye = xp.eye(3, dtype=bones.dtype, device=device(bones))
    models, systems = [None] * HML_NUM_JOINTS, [None] * HML_NUM_JOINTS
    for joint in range(HML_NUM_JOINTS - 1, -1, -1):  # leaves first
        if not CHILDREN[joint]:
            models[joint] = (xp.broadcast_to(eye, (residual.shape[0], 3, 3)), rhs[:, joint])
            continue
        systems[joint], (k_joint, g_joint) = _joint_system(xp, joint, bones, below, models, damping, newton)
        models[joint] = (k_joint, g_joint + rhs[:, joint])
    k_root, g_root = models[0]
    scale = xp.sum(xp.linalg.diagonal(k_root), axis=-1) / 3.0
    moves = [None] * HML_NUM_JOINTS
    moves[0] = -xp.matmul(_inverse3(xp, k_root + (damping * scale)[:, None, None] * eye), g_root)
    turns = [xp.zeros_like(moves[0])] * HML_NUM_JOINTS
    for joint in range(HML_NUM_JOINTS):  # root first: each joint's turn from its displacement
        if systems[joint] is None:
            continue
        inverse, coupling, gradient = systems[joint]
        turns[joint] = -xp.matmul(inverse, xp.matmul(_transpose(xp, coupling), moves[joint]) + gradient)
        for child in CHILDREN[joint]:
            moves[child] = moves[joint] + xp.matmul(-_skew(xp, bones[:, child - 1]), turns[joint])
    return xp.stack(turns, axis=1), xp.stack(moves, axis=1)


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
    turns, moves = newton_step(xp, bones, residual, residual[..., None], xp.matrix_transpose(path), damping, newton)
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
