"""Throughput of the HumanML3D 263 representation: motionkit vs the reference.

Usage::

    python benchmarks/bench_hml263.py [--frames 400] [--repeat 50] [--reference-dir DIR]
                                      [--lengths 200,640,1000,2000]

Prints frames per second for ``joints_to_hml263`` and ``hml263_to_joints`` on
one sequence, on a batch (``hml263_to_joints`` of a padded ``(B, T, 263)``
array), and for a folder-sized list of sequences through the process pool.

``--reference-dir`` points to a runnable copy of the HumanML3D reference (a
module ``hml3d_reference.py`` exposing ``process_file``, ``recover_from_ric``
and the globals of ``motion_representation.ipynb``, importing ``common/`` of
the HumanML3D repository; see benchmarks/README.md).  With it, the same
sequence is timed through the reference in the same process, interleaved
with motionkit, so that both see the same machine load, and again at every
length of ``--lengths`` (the issue-9 goal: >= 20x from 200 to 2,000 frames).
Times are process CPU times (``time.process_time``), which a machine shared
with other jobs inflates less than wall time; both sides are measured the
same way, torch on one thread.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

import numpy as np
from _timing import median_time

from motionkit.features import hml263_to_joints, joints_to_hml263
from motionkit.features.batch import batch_joints_to_hml263


def _sequence(n_frames: int, seed: int = 0) -> np.ndarray:
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
    import synthetic_motions

    walk = synthetic_motions.walking(n_frames=n_frames, seed=seed)
    return walk.astype(np.float32)


def _load_reference(reference_dir: str):
    sys.path.insert(0, reference_dir)
    module = importlib.import_module("hml3d_reference")
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--repeat", type=int, default=50)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--folder-size", type=int, default=256)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--reference-dir", default=None)
    parser.add_argument("--lengths", default="200,640,1000,2000", help="frame counts of the reference sweep")
    args = parser.parse_args()

    joints = _sequence(args.frames)
    features = joints_to_hml263(joints)
    roundtrip = lambda: hml263_to_joints(joints_to_hml263(joints))  # noqa: E731
    for _ in range(3):
        roundtrip()

    rows = []
    t_fwd = median_time(lambda: joints_to_hml263(joints), args.repeat)
    t_inv = median_time(lambda: hml263_to_joints(features), args.repeat)
    t_both = median_time(roundtrip, args.repeat)
    rows.append(("joints_to_hml263, 1 sequence", args.frames / t_fwd, t_fwd))
    rows.append(("hml263_to_joints, 1 sequence", len(features) / t_inv, t_inv))
    rows.append(("both directions, 1 sequence", args.frames / t_both, t_both))

    batch = np.stack([features] * args.batch)
    t_batch = median_time(lambda: hml263_to_joints(batch), max(3, args.repeat // 10))
    rows.append((f"hml263_to_joints, batch of {args.batch}", batch.shape[0] * batch.shape[1] / t_batch, t_batch))

    folder = [_sequence(args.frames, seed=i) for i in range(args.folder_size)]
    start = time.perf_counter()
    batch_joints_to_hml263(folder, jobs=1)
    t_serial = time.perf_counter() - start
    start = time.perf_counter()
    batch_joints_to_hml263(folder, jobs=args.jobs)
    t_pool = time.perf_counter() - start
    total = args.folder_size * args.frames
    rows.append((f"batch_joints_to_hml263, {args.folder_size} seqs, jobs=1", total / t_serial, t_serial))
    rows.append((f"batch_joints_to_hml263, {args.folder_size} seqs, jobs={args.jobs}", total / t_pool, t_pool))

    print(f"motionkit HumanML3D 263 throughput ({args.frames}-frame sequences, median of {args.repeat})")
    for name, fps, seconds in rows:
        print(f"  {name:<48s} {fps:>12,.0f} frames/s  ({seconds * 1e3:8.2f} ms)")

    if args.reference_dir:
        ref = _load_reference(args.reference_dir)
        import torch

        torch.set_num_threads(1)
        print("reference (HumanML3D process_file + recover_from_ric, torch 1 thread) vs motionkit, both "
              f"directions, process CPU time, median of {args.repeat} interleaved runs")
        for n_frames in [int(value) for value in args.lengths.split(",")]:
            t_ref, t_ours = _versus_reference(ref, torch, _sequence(n_frames), args.repeat)
            print(f"  {n_frames:5d} frames: reference {t_ref * 1e3:8.2f} ms, motionkit {t_ours * 1e3:6.2f} ms, "
                  f"speed-up {t_ref / t_ours:5.1f}x")


def _versus_reference(ref, torch, joints: np.ndarray, repeat: int):
    """Median CPU seconds of the reference round trip and of motionkit's, interleaved."""
    def reference():
        features = ref.process_file(joints[:, :22].copy(), 0.002)[0]
        ref.recover_from_ric(torch.from_numpy(features).unsqueeze(0).float(), 22)

    def ours():
        hml263_to_joints(joints_to_hml263(joints))

    reference(), ours()
    times = {reference: [], ours: []}
    for _ in range(repeat):
        for function, values in times.items():
            start = time.process_time()
            function()
            values.append(time.process_time() - start)
    return float(np.median(times[reference])), float(np.median(times[ours]))

if __name__ == "__main__":
    main()
