"""Throughput of the HumanML3D 263 representation: motionkit vs the reference.

Usage::

    python benchmarks/bench_hml263.py [--frames 400] [--repeat 50] [--reference-dir DIR]

Prints frames per second for ``joints_to_hml263`` and ``hml263_to_joints`` on
one sequence, on a batch (``hml263_to_joints`` of a padded ``(B, T, 263)``
array), and for a folder-sized list of sequences through the process pool.

``--reference-dir`` points to a runnable copy of the HumanML3D reference (a
module ``hml3d_reference.py`` exposing ``process_file``, ``recover_from_ric``
and the globals of ``motion_representation.ipynb``, importing ``common/`` of
the HumanML3D repository; see benchmarks/README.md).  With it, the same
sequence is timed through the reference in the same process, interleaved
with motionkit, so that both see the same machine load.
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

        ref_roundtrip = lambda: ref.recover_from_ric(  # noqa: E731
            torch.from_numpy(ref.process_file(joints[:, :22].copy(), 0.002)[0]).unsqueeze(0).float(), 22
        )
        ref_roundtrip()
        ref_times, our_times = [], []
        for _ in range(args.repeat):
            # Interleaved, so that both see the same load.
            ref_times.append(median_time(ref_roundtrip, 1))
            our_times.append(median_time(roundtrip, 1))
        t_ref, t_ours = float(np.median(ref_times)), float(np.median(our_times))
        print(f"reference (HumanML3D process_file + recover_from_ric), torch threads={torch.get_num_threads()}")
        print(f"  {'both directions, 1 sequence':<48s} {args.frames / t_ref:>12,.0f} frames/s  ({t_ref * 1e3:8.2f} ms)")
        print(f"  speed-up of motionkit: {t_ref / t_ours:.1f}x")


if __name__ == "__main__":
    main()
