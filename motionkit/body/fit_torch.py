"""The optional torch backend of :func:`motionkit.body.fit_smpl`: L-BFGS on the same residual.

The whole sequence is one batch (no per-frame loop): forward kinematics of all
frames in torch, the squared residual of :mod:`motionkit.body.fit` (data,
temporal differences, warm-start prior, shape prior) minimised by
``torch.optim.LBFGS`` with a strong-Wolfe line search, in float64, on the
device of ``device`` (CPU by default; a GPU when asked).  torch is imported
only when this backend is used.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import MissingDependencyError
from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS

__all__ = ["solve_torch"]


def _torch():
    try:
        import torch
    except ImportError as error:
        raise MissingDependencyError("backend='torch' needs torch: pip install torch") from error
    return torch


def _fk(torch, poses, trans, rest):
    """Joints (T, 22, 3) of axis-angle poses (T, 22, 3) on rest joints (22, 3), Rodrigues in torch."""
    angle = torch.sqrt((poses * poses).sum(-1, keepdim=True) + 1e-24)
    axis = poses / angle
    x, y, z = axis.unbind(-1)
    zero = torch.zeros_like(x)
    skew = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(poses.shape[:-1] + (3, 3))
    sin, cos = torch.sin(angle)[..., None], torch.cos(angle)[..., None]
    local = torch.eye(3, dtype=poses.dtype, device=poses.device) + sin * skew + (1 - cos) * (skew @ skew)
    world, positions = [local[:, 0]], [rest[0] + trans]
    for joint in range(1, HML_NUM_JOINTS):  # over joints, batched over frames
        parent = T2M_PARENTS[joint]
        positions.append(positions[parent] + world[parent] @ (rest[joint] - rest[parent]))
        world.append(world[parent] @ local[:, joint])
    return torch.stack(positions, 1)


def solve_torch(positions, initial, *, fitted_joints, rest_of_betas, num_betas: int, weights: dict,
                max_iterations: int, device: str = "cpu"):
    """Minimise the fit residual with L-BFGS; returns the parameter vector (numpy) like the scipy path.

    ``rest_of_betas(betas) -> (22, 3)`` must be linear in ``betas``: it is
    evaluated once at 0 and once per shape direction, then used in torch.
    """
    torch = _torch()
    as_tensor = lambda array: torch.tensor(np.array(array, dtype=np.float64), device=device)  # noqa: E731
    num_frames = len(positions)
    rest0 = rest_of_betas(np.zeros(num_betas))
    directions = np.stack([rest_of_betas(np.eye(num_betas)[k]) - rest0 for k in range(num_betas)], -1) \
        if num_betas else np.zeros((HML_NUM_JOINTS, 3, 0))
    target, rest0, directions = as_tensor(positions), as_tensor(rest0), as_tensor(directions)
    params = as_tensor(initial).clone().requires_grad_(True)
    anchor = as_tensor(initial[: num_frames * (3 * len(fitted_joints) + 3)])
    index = torch.as_tensor(np.asarray(fitted_joints), device=device)
    optimizer = torch.optim.LBFGS([params], lr=1.0, max_iter=max_iterations, history_size=50,
                                  tolerance_grad=1e-12, tolerance_change=1e-15, line_search_fn="strong_wolfe")

    def loss_of(vector):
        frames = vector[: len(anchor)].reshape(num_frames, -1)
        poses = torch.zeros((num_frames, HML_NUM_JOINTS, 3), dtype=torch.float64, device=device)
        poses = poses.index_copy(1, index, frames[:, :-3].reshape(num_frames, -1, 3))
        betas = vector[len(anchor):]
        fitted = _fk(torch, poses, frames[:, -3:], rest0 + directions @ betas)
        return (((fitted - target) ** 2).sum() + weights["smoothness"] ** 2 * ((frames[1:] - frames[:-1]) ** 2).sum()
                + weights["prior"] ** 2 * ((vector[: len(anchor)] - anchor) ** 2).sum()
                + weights["shape_prior"] ** 2 * (betas ** 2).sum())

    def closure():
        optimizer.zero_grad()
        loss = loss_of(params)
        loss.backward()
        return loss

    optimizer.step(closure)
    return params.detach().cpu().numpy()
