"""The linear system of one damped Newton step of the fit, solved by elimination along the kinematic tree.

Unknowns of a frame: a small world rotation ``w_k`` of every joint with a
child, and the displacement of the root.  In world rotations each posed bone
``b_c`` turns with its parent joint only, so the joints below a joint ``v``
see everything above ``v`` only through ``v``'s displacement ``u_v``: their
best response makes their cost a quadratic ``u^T K_v u / 2 + g_v^T u`` (a 3x3
stiffness and a gradient), and eliminating ``v``'s own turn passes that model
to its parent:

- a child ``c`` moves by ``u_c = u_v + B_c w_v`` with ``B_c = -[b_c]x``;
- ``H = sum_c B_c^T K_c B_c`` (+ the curvature of the turns for Newton steps,
  + the damping), ``C = sum_c K_c B_c``, ``e = sum_c B_c^T g_c``;
- ``w_v = -H^-1 (C^T u_v + e)``, ``K_v = I + sum_c K_c - C H^-1 C^T``,
  ``g_v = r_v + sum_c g_c - C H^-1 e``.

Leaves first, then the root's displacement, then every turn root first: the
exact solution of the ``54 x 54`` normal equations of a frame with a few 3x3
products per joint.  The joints of one tree depth are done together (8
depths), batched over frames, so the cost in Python is a few hundred array
operations per step, whatever the number of frames.  Works on numpy arrays
and torch tensors alike (only operators, ``swapaxes`` and the array namespace
``xp``).
"""

from __future__ import annotations

import numpy as np
from array_api_compat import device

from .._array_api import asarray_like
from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS

__all__ = ["tree_step"]


def _levels():
    """Per tree depth with children: (parents, children, for each child its parent's position, single-child mask)."""
    depth = np.zeros(HML_NUM_JOINTS, dtype=np.int64)
    for joint in range(1, HML_NUM_JOINTS):
        depth[joint] = depth[T2M_PARENTS[joint]] + 1
    levels = []
    for level in range(int(depth.max())):
        children = [int(c) for c in np.flatnonzero(depth == level + 1)]
        parents = sorted({int(T2M_PARENTS[c]) for c in children})
        position = [parents.index(int(T2M_PARENTS[c])) for c in children]
        counts = np.bincount(position, minlength=len(parents))
        levels.append((parents, children, position, counts == 1))
    return levels


_LEVELS = _levels()
_LEAVES = [joint for joint in range(HML_NUM_JOINTS) if joint not in set(T2M_PARENTS[1:].tolist())]


# Frames last: numpy's stacked 3x3 products are about 3x faster as einsum over a long last axis than as
# matmul over a leading one (measured), and torch does either.  Shapes: joints, rows, columns, frames.


def _mm(xp, a, b):
    return xp.einsum("nijf,njkf->nikf", a, b)


def _tm(xp, a, b):
    """``a^T b``."""
    return xp.einsum("njif,njkf->nikf", a, b)


def _mt(xp, a, b):
    """``a b^T``."""
    return xp.einsum("nijf,nkjf->nikf", a, b)


def _skew(xp, vectors):
    """``[v]x`` ``(n, 3, 3, F)`` of vectors ``(n, 3, F)``."""
    zero = xp.zeros_like(vectors[:, 0])
    x, y, z = vectors[:, 0], vectors[:, 1], vectors[:, 2]
    rows = (xp.stack((zero, -z, y), axis=1), xp.stack((z, zero, -x), axis=1), xp.stack((-y, x, zero), axis=1))
    return xp.stack(rows, axis=1)


def _cross(xp, a, b):
    """Cross products over axis 1 of ``(n, 3, F)`` arrays."""
    return xp.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def inverse3(xp, matrices):
    """Inverses of 3x3 matrices ``(n, 3, 3, F)``: the adjugate from cross products of the rows, over the determinant."""
    r0, r1, r2 = matrices[:, 0], matrices[:, 1], matrices[:, 2]
    adjugate = xp.stack([_cross(xp, r1, r2), _cross(xp, r2, r0), _cross(xp, r0, r1)], axis=2)
    determinant = xp.sum(r0 * adjugate[:, :, 0], axis=1)
    return adjugate / determinant[:, None, None]


def _sum_to_parents(xp, summing, values):
    """Sum ``values`` ``(children, ...)`` into their parents ``(parents, ...)`` with a 0/1 matrix."""
    return xp.einsum("pc,c...->p...", summing, values)


def _eliminate(xp, level, bones, below, stiffness_of, gradient_of, damping, newton: bool, tables):
    """Eliminate the turns of one depth's parents: their systems and their subtree models ``(K, g)``."""
    parents, children, position, _ = level
    summing, mask, eye = tables
    k_child, g_child = stiffness_of[children], gradient_of[children]
    bone = bones[[c - 1 for c in children]]  # (n, 3, F)
    turn = -_skew(xp, bone)  # B_c
    k_turn = _mm(xp, k_child, turn)
    stiffness = _sum_to_parents(xp, summing, _tm(xp, turn, k_turn))
    coupling = _sum_to_parents(xp, summing, k_turn)
    gradient = _sum_to_parents(xp, summing, _tm(xp, turn, g_child))
    # Single-child parents only swing: the turn about the bone is no unknown (unit weight on it).
    axis = bone[[position.index(p) for p in range(len(parents))]]
    axis = axis / xp.sqrt(xp.sum(axis * axis, axis=1))[:, None] * mask
    along = axis[:, :, None] * axis[:, None, :]
    hessian = stiffness + along
    if newton:
        residual = below[[c - 1 for c in children]]
        outer = residual[:, :, None] * bone[:, None, :]
        dot = xp.sum(residual * bone, axis=1)[:, None, None]
        curvature = _sum_to_parents(xp, summing, 0.5 * (outer + xp.permute_dims(outer, (0, 2, 1, 3))) - dot * eye)
        across = eye - along
        hessian = hessian + _mm(xp, across, _mm(xp, curvature, across))
    scale = (stiffness[:, 0, 0] + stiffness[:, 1, 1] + stiffness[:, 2, 2]) / 3.0
    inverse = inverse3(xp, hessian + (damping * scale)[:, None, None] * eye)
    reduced = _mm(xp, coupling, inverse)
    k_parent = eye + _sum_to_parents(xp, summing, k_child) - _mt(xp, reduced, coupling)
    g_parent = _sum_to_parents(xp, summing, g_child) - _mm(xp, reduced, gradient)
    return (inverse, coupling, gradient, turn), k_parent, g_parent


def _tables(xp, like):
    """Per depth: the 0/1 child -> parent summing matrix and the single-child mask, in ``like``'s namespace."""
    tables = []
    eye = asarray_like(xp, np.eye(3)[:, :, None], like)  # (3, 3, 1): broadcasts over frames
    for parents, children, position, single in _LEVELS:
        summing = np.zeros((len(parents), len(children)))
        summing[position, np.arange(len(children))] = 1.0
        tables.append((asarray_like(xp, summing, like), asarray_like(xp, single[:, None, None], like), eye))
    return tables


def tree_step(xp, bones, residual, rhs, path_t, damping, newton: bool):
    """One damped (Gauss-)Newton step of every frame: turns and joint displacements for each right-hand side.

    Parameters
    ----------
    bones : array, shape (F, 21, 3)
        Posed bones ``b_c`` (index ``c - 1``).
    residual : array, shape (F, 22, 3)
        ``p - x``, for the curvature of the Newton steps.
    rhs : array, shape (F, 22, 3, M)
        Right-hand sides: joint residuals whose step is wanted (``residual[..., None]``
        for the fit; the shape fit adds the joints' derivatives by ``betas``).
    path_t : array, shape (21, 22)
        Transposed :func:`motionkit.body.ik.path_matrix`.
    damping : array, shape (F,)
        Levenberg-Marquardt damping, relative to each joint's stiffness.
    newton : bool
        Add the curvature of the turns (else Gauss-Newton).

    Returns
    -------
    turns : array, shape (F, 22, 3, M)
        World rotation vectors (radians; 0 for leaves).
    moves : array, shape (F, 22, 3, M)
        The joints' displacements under the step (``J @ step``); ``moves[:, 0]``
        is the translation step.
    """
    tables = _tables(xp, bones)
    eye = tables[0][2]
    bones_t = xp.permute_dims(bones, (1, 2, 0))  # (21, 3, F)
    below = xp.permute_dims(path_t @ residual, (1, 2, 0))  # the residual summed below each bone
    rhs_t = xp.permute_dims(rhs, (1, 2, 3, 0))  # (22, 3, M, F)
    stiffness = xp.zeros((HML_NUM_JOINTS, 3, 3, bones.shape[0]), dtype=bones.dtype, device=device(bones))
    stiffness[_LEAVES] = eye
    gradient = xp.asarray(rhs_t, copy=True)
    systems = [None] * len(_LEVELS)
    for index in range(len(_LEVELS) - 1, -1, -1):  # deepest parents first
        parents = _LEVELS[index][0]
        systems[index], k_parent, g_parent = _eliminate(xp, _LEVELS[index], bones_t, below, stiffness, gradient,
                                                        damping, newton, tables[index])
        stiffness[parents] = k_parent
        gradient[parents] = g_parent + rhs_t[parents]
    root = stiffness[:1]
    scale = (root[:, 0, 0] + root[:, 1, 1] + root[:, 2, 2]) / 3.0
    moves = xp.zeros_like(rhs_t)
    turns = xp.zeros_like(rhs_t)
    moves[:1] = -_mm(xp, inverse3(xp, root + (damping * scale)[:, None, None] * eye), gradient[:1])
    for index, (parents, children, position, _) in enumerate(_LEVELS):  # root first
        inverse, coupling, own_gradient, turn = systems[index]
        parent_turns = -_mm(xp, inverse, _tm(xp, coupling, moves[parents]) + own_gradient)
        turns[parents] = parent_turns
        moves[children] = moves[[parents[p] for p in position]] + _mm(xp, turn, parent_turns[position])
    return xp.permute_dims(turns, (3, 0, 1, 2)), xp.permute_dims(moves, (3, 0, 1, 2))
