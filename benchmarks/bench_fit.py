"""SMPL fitting speed and accuracy: motionkit's sparse least squares vs an MDM-style Adam loop.

Usage::

    python benchmarks/bench_fit.py [--aistpp-dir ../shared/data/aistpp] [--threads 2] [--batch 196]

Motions with known SMPL parameters: the real AIST++ fits (60 -> 20 FPS, as the
converter) when ``--aistpp-dir`` holds them, and two seeded demo dances
(``motionkit.convert.demo.synthesize_dance``).  For each it prints frames per
second and the mean joint error (mm) of

- ``motionkit``: :func:`motionkit.body.fit_smpl` (numpy/scipy, whole sequence);
- ``adam``: the baseline MDM's ``joints2smpl`` stands for, written here from its
  description: torch Adam (lr 0.01) on the *same* residual (joint positions,
  temporal differences, warm-start prior), from the same 263 warm start,
  150 iterations per batch of ``--batch`` frames (MDM: 196);
- ``mk-torch`` with ``--torch-device``: ``fit_smpl(backend="torch")`` (L-BFGS);
  ``--torch-device cuda`` is ready for a GPU machine but was never run.

and the 263 per-channel-group mean absolute error of ``fit -> FK -> 263``
against the input's 263 (both variants).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def _motions(aistpp_dir: Path) -> dict:
    from motionkit.body import safe_load_pickle, smpl_joints
    from motionkit.convert.demo import synthesize_dance

    motions = {}
    for path in sorted((aistpp_dir / "motions").glob("*.pkl")) if aistpp_dir.is_dir() else []:
        data = safe_load_pickle(path)
        joints = smpl_joints(data["smpl_poses"], translation=data["smpl_trans"] / data["smpl_scaling"])
        motions[path.stem] = joints[::3, :22]
    for seed in (1, 2):
        data = synthesize_dance(600, bpm=100 + 10 * seed, seed=seed)
        joints = smpl_joints(data["smpl_poses"], translation=data["smpl_trans"] / data["smpl_scaling"])
        motions[f"demo_dance_{seed}"] = joints[::3, :22]
    return motions


def _torch_fk(torch, poses, trans, rest, parents):
    """FK of axis-angle poses (B, 22, 3) in torch (Rodrigues), same tree as motionkit."""
    angle = poses.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    axis = poses / angle
    x, y, z = axis.unbind(-1)
    zero = torch.zeros_like(x)
    skew = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(poses.shape[:-1] + (3, 3))
    eye = torch.eye(3, dtype=poses.dtype)
    sin, cos = angle.sin()[..., None], angle.cos()[..., None]
    local = eye + sin * skew + (1 - cos) * skew @ skew
    world, positions = [local[:, 0]], [rest[0] + trans]
    for joint in range(1, 22):
        parent = parents[joint]
        positions.append(positions[parent] + torch.einsum("bij,j->bi", world[parent], rest[joint] - rest[parent]))
        world.append(world[parent] @ local[:, joint])
    return torch.stack(positions, 1)


def adam_fit(joints, *, batch: int, iterations: int = 150, smoothness=0.01, prior=0.001):
    """MDM-style baseline: Adam, ``iterations`` steps per batch of frames; returns (joints, seconds)."""
    import torch

    from motionkit.body import SMPL_MALE_REST_JOINTS
    from motionkit.body.fit import FITTED_JOINTS
    from motionkit.body.warm_start import hml263_warm_start
    from motionkit.skeleton import T2M_PARENTS

    start = time.perf_counter()
    warm_poses, warm_trans = hml263_warm_start(joints, SMPL_MALE_REST_JOINTS)
    rest = torch.tensor(SMPL_MALE_REST_JOINTS[:22])
    mask = torch.zeros(22, 1, dtype=torch.float64)
    mask[FITTED_JOINTS] = 1.0
    fitted = []
    for first in range(0, len(joints), batch):  # per frame batch, as MDM's joints2smpl
        frames = slice(first, first + batch)
        target = torch.tensor(joints[frames])
        anchor_pose, anchor_trans = torch.tensor(warm_poses[frames]), torch.tensor(warm_trans[frames])
        pose, trans = anchor_pose.clone().requires_grad_(True), anchor_trans.clone().requires_grad_(True)
        optimizer = torch.optim.Adam([pose, trans], lr=0.01)
        for _ in range(iterations):
            optimizer.zero_grad()
            predicted = _torch_fk(torch, pose * mask, trans, rest, T2M_PARENTS)
            params = torch.cat([(pose * mask).flatten(1), trans], 1)
            anchor = torch.cat([(anchor_pose * mask).flatten(1), anchor_trans], 1)
            loss = ((predicted - target) ** 2).sum() + smoothness ** 2 * ((params[1:] - params[:-1]) ** 2).sum() \
                + prior ** 2 * ((params - anchor) ** 2).sum()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            fitted.append(_torch_fk(torch, pose * mask, trans, rest, T2M_PARENTS).numpy())
    return np.concatenate(fitted), time.perf_counter() - start


def _group_errors(original, refitted):
    from motionkit.features import HML263_LAYOUT, joints_to_hml263

    rows = {}
    for variant in ("humanml3d", "fixed"):
        a, b = joints_to_hml263(original, variant=variant), joints_to_hml263(refitted, variant=variant)
        rows[variant] = {name: float(np.abs(a[:, g] - b[:, g]).mean()) for name, g in HML263_LAYOUT.items()}
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--aistpp-dir", type=Path, default=Path(__file__).resolve().parents[2] / "shared/data/aistpp")
    parser.add_argument("--threads", type=int, default=1,
                        help="BLAS and torch threads (1: the fit is single-threaded by design)")
    parser.add_argument("--batch", type=int, default=196)
    parser.add_argument("--no-adam", action="store_true", help="Skip the torch baseline.")
    parser.add_argument("--torch-device", default=None,
                        help="Also time fit_smpl(backend='torch') on this device (cpu, cuda; cuda never run here).")
    args = parser.parse_args()
    from threadpoolctl import threadpool_limits

    from motionkit.body import fit_smpl

    threadpool_limits(args.threads)
    if not args.no_adam:
        import torch

        torch.set_num_threads(args.threads)
    print(f"{'motion':34s} {'frames':>6s} {'method':>9s} {'frames/s':>9s} {'mean mm':>8s} {'max mm':>8s}")
    for name, joints in _motions(args.aistpp_dir).items():
        start = time.perf_counter()
        fit = fit_smpl(joints)
        seconds = time.perf_counter() - start
        results = {"motionkit": (fit.joints(), seconds)}
        if args.torch_device:
            start = time.perf_counter()
            torch_fit = fit_smpl(joints, backend="torch", device=args.torch_device)
            results["mk-torch"] = (torch_fit.joints(), time.perf_counter() - start)
        if not args.no_adam:
            results["adam"] = adam_fit(joints, batch=args.batch)
        for method, (fitted, seconds) in results.items():
            error = 1000 * np.linalg.norm(fitted - joints, axis=-1)
            print(f"{name:34s} {len(joints):6d} {method:>9s} {len(joints) / seconds:9.1f} "
                  f"{error.mean():8.3f} {error.max():8.2f}")
        for variant, row in _group_errors(joints, fit.joints()).items():
            print(f"    263 |fit - input| ({variant}): " + ", ".join(f"{k} {v:.2e}" for k, v in row.items()))


if __name__ == "__main__":
    main()
