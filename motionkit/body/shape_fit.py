"""The shape of :func:`motionkit.body.fit_smpl`: ``betas`` and every frame's pose, by joint Newton steps.

A body model's rest joints are linear in the shape coefficients,
``J(beta) = T + D beta`` (``BodyModel.template_joints`` and
``joint_shapedirs``), so with the world rotations held the posed joints are
linear in ``beta``: ``dp_fj / dbeta = D_0 + sum_c G_f,parent(c) (D_c -
D_parent(c))`` over the bones ``c`` on the path to ``j``.  One step solves the
whole problem (every frame's turns and translation, and ``beta``) at once:

- every frame's pose is eliminated by the tree solve of
  :func:`motionkit.body.tree_solve.tree_step`, run with ``M = 1 + B``
  right-hand sides (the residual and the ``B`` derivative columns): the frame's
  best step for each, and the joint displacements it causes;
- what is left is a ``B x B`` system in ``beta`` (the Schur complement, summed
  over frames, plus ``shape_prior^2 I``);
- one damping for the whole problem, raised when a step does not lower the
  total cost (data + prior), lowered when it does.

Alternating poses and shape instead converges slowly when the shape
directions also turn the rest bones (the pose must turn back each time).
Written on the array API (numpy or torch).
"""

from __future__ import annotations

from array_api_compat import device

from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS
from .ik import world_rotations_ik
from .refine import apply_step, joint_cost
from .tree_solve import tree_step

__all__ = ["fit_shape", "shape_jacobian"]

_PARENTS = [int(p) for p in T2M_PARENTS[1:]]
#: Relative decrease of the total cost below which the shape has converged.
_STALL = 1e-12
#: Converged too when the joints are this close on average (metres): exact input.
_EXACT = 1e-11
#: Gauss-Newton steps before the Newton steps: the shape's start (zero) can be far, where the
#: curvature of the turns (proportional to the residual) misleads.
_GAUSS_NEWTON_STEPS = 3


def shape_jacobian(xp, world, directions, path):
    """``dp / dbeta`` ``(F, 22, 3, B)`` of the posed joints with the world rotations ``world`` held.

    ``directions`` ``(22, 3, B)``: how each coefficient moves each rest joint;
    ``path``: :func:`motionkit.body.ik.path_matrix` in ``xp``.
    """
    num_frames, num_betas = world.shape[0], directions.shape[-1]
    moved = xp.matmul(world[:, _PARENTS], directions[1:] - directions[_PARENTS])  # (F, 21, 3, B)
    linear = xp.matmul(path, xp.reshape(moved, (num_frames, HML_NUM_JOINTS - 1, 3 * num_betas)))
    return xp.reshape(linear, (num_frames, HML_NUM_JOINTS, 3, num_betas)) + directions[0]


def _total(xp, cost, betas, shape_prior: float):
    return xp.sum(cost) + shape_prior ** 2 * xp.sum(betas * betas)


def _joint_step(xp, state, targets, template, directions, path, shape_prior, damping, newton):
    """The damped Newton step of all poses and ``betas`` together; returns the candidate state."""
    world, translation, betas, residual = state
    rest = template + xp.matmul(directions, betas)
    bones = xp.matmul(world[:, _PARENTS], (rest[1:] - rest[_PARENTS])[..., None])[..., 0]
    jacobian = shape_jacobian(xp, world, directions, path)
    rhs = xp.concat([residual[..., None], jacobian], axis=-1)
    frame_damping = xp.full((world.shape[0],), damping, dtype=world.dtype, device=device(world))
    turns, moves = tree_step(xp, bones, residual, rhs, xp.matrix_transpose(path), frame_damping, newton)
    # Schur complement: the cost after each frame's best step, as a function of the shape step.
    flat = xp.reshape(jacobian, (-1, jacobian.shape[-1]))
    projected = xp.reshape(rhs + moves, (-1, rhs.shape[-1]))
    reduced = xp.matmul(xp.matrix_transpose(flat), projected)  # (B, 1 + B)
    eye = xp.eye(betas.shape[0], dtype=betas.dtype, device=device(betas))
    normal = reduced[:, 1:] + shape_prior ** 2 * eye
    normal = normal + damping * xp.linalg.diagonal(normal)[:, None] * eye
    step = -xp.linalg.solve(normal, (reduced[:, 0] + shape_prior ** 2 * betas)[:, None])  # (B, 1)
    combine = xp.concat([xp.ones_like(step[:1]), step], axis=0)[:, 0]  # [1, step]: residual column + shape columns
    frame_turns = xp.sum(turns * combine, axis=-1)
    frame_move = xp.sum(moves[:, 0] * combine, axis=-1)
    new_world, new_translation = apply_step(xp, world, translation, frame_turns, frame_move)
    return new_world, new_translation, betas + step[:, 0]


def fit_shape(xp, targets, template, directions, path, *, shape_prior: float, max_iterations: int):
    """Shape coefficients and poses that best place ``targets`` (damped joint Newton steps from ``beta = 0``).

    Parameters
    ----------
    targets : array, shape (F, 22, 3)
    template : array, shape (22, 3)
        Rest joints at zero shape.
    directions : array, shape (22, 3, B)
    path : array, shape (22, 21)
    shape_prior : float
        Weight of the residual ``shape_prior * beta``.
    max_iterations : int
        Joint steps at most.

    Returns
    -------
    betas : array, shape (B,)
    """
    betas = xp.zeros((directions.shape[-1],), dtype=targets.dtype, device=device(targets))
    world, translation = world_rotations_ik(xp, targets, template)
    residual, cost = joint_cost(xp, world, translation, template, targets, path)
    total, damping = _total(xp, cost, betas, shape_prior), 1e-3
    floor = _EXACT ** 2 * targets.shape[0] * HML_NUM_JOINTS
    for iteration in range(max_iterations):
        state = (world, translation, betas, residual)
        new_world, new_translation, new_betas = _joint_step(
            xp, state, targets, template, directions, path, shape_prior, damping,
            newton=iteration >= _GAUSS_NEWTON_STEPS)
        rest = template + xp.matmul(directions, new_betas)
        new_residual, new_cost = joint_cost(xp, new_world, new_translation, rest, targets, path)
        new_total = _total(xp, new_cost, new_betas, shape_prior)
        change = float(abs(total - new_total))
        if float(new_total) < float(total):
            world, translation, betas, residual, total = new_world, new_translation, new_betas, new_residual, new_total
            damping = max(damping / 3.0, 1e-12)
        else:
            damping *= 10.0
        if change <= _STALL * float(total) or float(total) <= floor or damping > 1e10:
            break
    return betas
