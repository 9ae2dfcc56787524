"""SMPL fitting speed and worst-frame accuracy: today's fit against the former solver, in the same run.

Usage::

    python benchmarks/bench_fit.py [--aistpp-dir ../shared/data/aistpp] [--motions-dir DIR ...]
                                   [--old-commit 99761bd] [--no-old] [--torch-device cpu] [--repeats 3]

Motions (20 FPS, metres):

- with known SMPL parameters (exact solutions exist): the real AIST++ fits of
  ``--aistpp-dir`` and of every ``--motions-dir`` (``*.pkl``, 60 -> 20 FPS as
  the converter), the generated hard motions of
  :func:`motionkit.synthetic.hard_smpl_motion` (fast spin, jumps, floor work,
  near-straight limbs; 200 frames each) and two demo dances;
- without (every frame goes through the Newton steps): the hard motions on
  bones scaled by 0.92-1.08 with 3 mm noise, and the real HumanML3D
  ``new_joints/012314.npy`` (the target skeleton, not SMPL MALE's) when the
  shared data are there.

For each: frames per CPU second of the one core it runs on (``f/s cpu``:
single-threaded, BLAS held to one thread, so this is the rate per core even
on a loaded machine) and per wall second, the median of ``--repeats`` runs
after a warm-up; the worst frame-joint error, the mean and the frames with a
joint more than 10 mm off, for

- ``new``: :func:`motionkit.body.fit_smpl` of this checkout;
- ``old``: the former whole-sequence least squares, ``fit_smpl`` of
  ``--old-commit`` (default ``99761bd``, the last commit before issue 22),
  exported from this repository's git history into a temporary folder
  (``git archive``) and run in a subprocess on the same joints.  The former
  solver is not kept in the package: nothing but this comparison needs it.
- ``torch``: with ``--torch-device``, ``fit_smpl(backend="torch")``.

Errors are distances between the FK of the returned parameters and the input
(motionkit's FK; the tests check the fit with an independent one).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SINGLE_THREAD = {name: "1" for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                        "NUMBA_NUM_THREADS")}

#: Run in a subprocess with the old package first on sys.path: fit every motion, print errors and times.
_OLD_RUNNER = """
import json, sys, time
import numpy as np
from threadpoolctl import threadpool_limits
import motionkit
from motionkit.body import fit_smpl
assert motionkit.__file__.startswith(sys.argv[1]), motionkit.__file__
threadpool_limits(1)
motions = np.load(sys.argv[2])
fit_smpl(motions[motions.files[0]][:20])  # warm-up (the 263 kernels compile once)
results = {}
for name in motions.files:
    joints = motions[name]
    start, cpu = time.perf_counter(), time.process_time()
    fit = fit_smpl(joints)
    results[name] = {"seconds": time.perf_counter() - start, "cpu": time.process_time() - cpu,
                     "joints": fit.joints().tolist()}
print(json.dumps(results))
"""


def _aistpp(folder: Path) -> dict:
    from motionkit.body import safe_load_pickle, smpl_joints

    motions = {}
    for path in sorted(folder.glob("*.pkl")) if folder.is_dir() else []:
        data = safe_load_pickle(path)
        joints = smpl_joints(data["smpl_poses"], translation=data["smpl_trans"] / data["smpl_scaling"])
        motions[path.stem] = joints[::3, :22]
    return motions


def _generated(rng) -> tuple:
    from motionkit.body import SMPL_MALE_REST_JOINTS, smpl_joints
    from motionkit.convert.demo import synthesize_dance
    from motionkit.synthetic import HARD_MOTION_KINDS, hard_smpl_motion

    exact, off_body = {}, {}
    rest = np.asarray(SMPL_MALE_REST_JOINTS)
    parents = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21])
    scaled = rest.copy()
    for joint, scale in zip(range(1, 24), rng.uniform(0.92, 1.08, 23)):
        scaled[joint] = scaled[parents[joint]] + scale * (rest[joint] - rest[parents[joint]])
    for seed, kind in enumerate(HARD_MOTION_KINDS):
        poses, trans = hard_smpl_motion(kind, 200, seed=seed)
        exact[f"hard {kind}"] = smpl_joints(poses, translation=trans)[:, :22]
        other = smpl_joints(poses, translation=trans, rest_joints=scaled)[:, :22]
        off_body[f"off-body {kind}"] = other + rng.normal(0, 0.003, other.shape)
    for seed in (1, 2):
        data = synthesize_dance(600, bpm=100 + 10 * seed, seed=seed)
        exact[f"demo dance {seed}"] = smpl_joints(data["smpl_poses"], translation=data["smpl_trans"]
                                                  / data["smpl_scaling"])[::3, :22]
    return exact, off_body


def _humanml3d(folder: Path) -> dict:
    path = folder / "new_joints" / "012314.npy"
    return {"humanml3d 012314": np.load(path).astype(np.float64)} if path.is_file() else {}


def old_solver(commit: str, motions: dict) -> dict:
    """``{name: (fitted joints, wall seconds, CPU seconds)}`` of ``fit_smpl`` at ``commit``, exported from git
    into a temporary folder."""
    with tempfile.TemporaryDirectory() as folder:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", commit, "motionkit"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", folder], input=archive, check=True)
        np.savez(Path(folder) / "motions.npz", **motions)
        env = {**os.environ, **SINGLE_THREAD, "PYTHONPATH": folder, "PYTHONWARNINGS": "ignore"}
        output = subprocess.run([sys.executable, "-c", _OLD_RUNNER, folder, str(Path(folder) / "motions.npz")],
                                check=True, capture_output=True, text=True, env=env, cwd=folder).stdout
    results = json.loads(output)
    return {name: (np.array(row["joints"]), row["seconds"], row["cpu"]) for name, row in results.items()}


def new_solver(joints, *, repeats: int, **options):
    """(fit, median wall seconds, median CPU seconds) of this checkout's ``fit_smpl``."""
    from motionkit.body import fit_smpl

    walls, cpus = [], []
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        fit = fit_smpl(joints, **options)
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return fit, float(np.median(walls)), float(np.median(cpus))


def _row(name, method, joints, fitted, wall, cpu) -> str:
    errors = 1000 * np.linalg.norm(fitted - joints, axis=-1)
    frame_worst = errors.max(axis=1)
    return (f"{name:30s} {len(joints):6d} {method:>6s} {len(joints) / cpu:9.0f} {len(joints) / wall:9.0f} "
            f"{frame_worst.max():10.3g} {errors.mean():9.3g} {int((frame_worst > 10).sum()):7d}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--aistpp-dir", type=Path, default=REPO.parent / "shared/data/aistpp")
    parser.add_argument("--humanml3d-dir", type=Path, default=REPO.parent / "shared/data/humanml3d")
    parser.add_argument("--motions-dir", type=Path, action="append", default=[],
                        help="More AIST++ motions/*.pkl folders (real fits) to time.")
    parser.add_argument("--old-commit", default="99761bd", help="The former solver's commit.")
    parser.add_argument("--no-old", action="store_true", help="Skip the former solver.")
    parser.add_argument("--torch-device", default=None, help="Also time backend='torch' on this device.")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    from threadpoolctl import threadpool_limits

    from motionkit.body import fit_smpl

    threadpool_limits(1)
    exact = _aistpp(args.aistpp_dir / "motions")
    for folder in args.motions_dir:
        exact.update({name: joints for name, joints in _aistpp(folder).items() if name not in exact})
    generated, off_body = _generated(np.random.default_rng(0))
    motions = {**exact, **generated, **off_body, **_humanml3d(args.humanml3d_dir)}
    old = {} if args.no_old else old_solver(args.old_commit, motions)
    fit_smpl(next(iter(motions.values()))[:20])  # warm-up
    print(f"{'motion':30s} {'frames':>6s} {'method':>6s} {'f/s cpu':>9s} {'f/s wall':>9s} {'worst mm':>10s} "
          f"{'mean mm':>9s} {'>10 mm':>7s}")
    totals = {}
    for name, joints in motions.items():
        fit, wall, cpu = new_solver(joints, repeats=args.repeats)
        rows = [("new", fit.joints(), wall, cpu)]
        if name in old:
            rows.append(("old", *old[name]))
        if args.torch_device:
            torch_fit, torch_wall, torch_cpu = new_solver(joints, repeats=args.repeats, backend="torch",
                                                          device=args.torch_device)
            rows.append(("torch", torch_fit.joints(), torch_wall, torch_cpu))
        group = "exact" if name in exact or name in generated else "refined"
        for method, fitted, took, cpu in rows:
            print(_row(name, method, joints, fitted, took, cpu))
            total = totals.setdefault((group, method), [0, 0.0, 0.0])
            total[0] += len(joints)
            total[1] += took
            total[2] += cpu
    for (group, method), (frames, wall, cpu) in totals.items():
        print(f"{group} motions, {method}: {frames} frames, {frames / cpu:.0f} frames per CPU second (one core), "
              f"{frames / wall:.0f} per wall second")


if __name__ == "__main__":
    main()
