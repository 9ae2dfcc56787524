"""hml263_to_joints on a torch training batch, forward + backward, against MDM's recover_from_ric.

Usage::

    python benchmarks/bench_hml263_torch.py [--batch 64] [--frames 196] [--device cpu] [--mdm-dir DIR]

Times ``hml263_to_joints(features)`` followed by ``joints.square().sum().backward()``
on a ``(B, T, 263)`` float32 batch (MDM's training batch is 64 x 196), against
two baselines in the same run, interleaved:

- "quaternion formulas": the recovery as MDM and HumanML3D compute it
  (data_formats.md section 5.3: yaw quaternions from the cumulated rotation
  velocity, ``qrot(qinv(q), v)`` for the root steps and the RIC joints,
  in-place root additions), written here from those formulas;
- with ``--mdm-dir``, MDM's own ``recover_from_ric``
  (``data_loaders/humanml/scripts/motion_process.py`` of a checkout of
  GuyTevet/motion-diffusion-model; on numpy 2, ``np.finfo(np.float)`` ->
  ``np.finfo(float)`` in its ``common/quaternion.py`` and
  ``scipy.ndimage.filters`` -> ``scipy.ndimage`` in ``common/skeleton.py``).

Every baseline's joints are compared with motionkit's before timing.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import torch

from motionkit.features import hml263_to_joints, joints_to_hml263


def _features(batch: int, frames: int) -> np.ndarray:
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
    import synthetic_motions

    return np.stack(
        [joints_to_hml263(synthetic_motions.walking(n_frames=frames + 1, seed=seed)) for seed in range(batch)]
    )


def _rotate(quaternions: torch.Tensor, vectors: torch.Tensor) -> torch.Tensor:
    """``v + 2 w (u x v) + 2 u x (u x v)`` for unit quaternions ``(w, u)``."""
    axis = quaternions[..., 1:]
    uv = torch.linalg.cross(axis, vectors, dim=-1)
    return vectors + 2.0 * (quaternions[..., :1] * uv + torch.linalg.cross(axis, uv, dim=-1))


def quaternion_recovery(features: torch.Tensor) -> torch.Tensor:
    """recover_from_ric by the quaternion formulas MDM uses (see the module docstring)."""
    angle = torch.zeros_like(features[..., 0])
    angle[..., 1:] = features[..., :-1, 0]
    angle = torch.cumsum(angle, dim=-1)
    inverse = torch.zeros(features.shape[:-1] + (4,), dtype=features.dtype, device=features.device)
    inverse[..., 0] = torch.cos(angle)
    inverse[..., 2] = -torch.sin(angle)
    step = torch.zeros(features.shape[:-1] + (3,), dtype=features.dtype, device=features.device)
    step[..., 1:, 0] = features[..., :-1, 1]
    step[..., 1:, 2] = features[..., :-1, 2]
    root = torch.cumsum(_rotate(inverse, step), dim=-2)
    root[..., 1] = features[..., 3]
    ric = features[..., 4:67].reshape(features.shape[:-1] + (21, 3))
    body = _rotate(inverse[..., None, :].expand(ric.shape[:-1] + (4,)), ric)
    body[..., 0] += root[..., 0:1]
    body[..., 2] += root[..., 2:3]
    return torch.cat([root[..., None, :], body], dim=-2)


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _forward_backward(function, features: torch.Tensor, device: str) -> float:
    features.grad = None
    _sync(device)
    started = time.perf_counter()
    function(features).square().sum().backward()
    _sync(device)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--frames", type=int, default=196)
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1: a shared machine)")
    parser.add_argument("--mdm-dir", default=None)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    batch = _features(args.batch, args.frames)
    features = torch.from_numpy(batch).to(args.device).requires_grad_()
    candidates = {"motionkit hml263_to_joints": hml263_to_joints, "quaternion formulas (MDM-style)": quaternion_recovery}
    if args.mdm_dir:
        sys.path.insert(0, args.mdm_dir)
        from data_loaders.humanml.scripts.motion_process import recover_from_ric

        candidates["MDM recover_from_ric"] = lambda x: recover_from_ric(x, 22)

    expected = hml263_to_joints(batch)
    for name, function in candidates.items():
        with torch.no_grad():
            error = float(np.abs(function(features).double().cpu().numpy() - expected).max())
        print(f"{name:<34s} max |joints - numpy motionkit| = {error:.2e} m")
        for _ in range(3):
            _forward_backward(function, features, args.device)

    times = {name: [] for name in candidates}
    for _ in range(args.repeat):  # interleaved, so that all see the same load
        for name, function in candidates.items():
            times[name].append(_forward_backward(function, features, args.device))
    print(f"forward + backward of a ({args.batch}, {args.frames}, 263) float32 batch on {args.device}, "
          f"torch {torch.__version__}, {args.threads} thread(s), median of {args.repeat}")
    ours = float(np.median(times["motionkit hml263_to_joints"]))
    for name, values in times.items():
        median = float(np.median(values))
        print(f"  {name:<34s} {median * 1e3:8.2f} ms  ({median / ours:.2f}x motionkit's time)")


if __name__ == "__main__":
    main()
