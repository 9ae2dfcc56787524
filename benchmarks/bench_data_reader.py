"""Throughput of ``motionkit.data.MotionWindows`` on a synthetic HumanML3D-layout folder.

Usage::

    python benchmarks/bench_data_reader.py [--clips 2000] [--batch 64] [--max-frames 196]

Writes a temporary folder of ``--clips`` clips (40-199 frames of 263 features,
35-d audio rows, two captions each), then prints the time to open the split
(headers of every file are read and checked) and the windows per second of one
shuffled epoch with audio and ``feat_bias=25`` (files memory-mapped per item;
the OS file cache is warm after writing).  There is no reference reader to
compare with: text-to-motion's loaders are torch ``Dataset`` classes that
load every clip into memory first.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from motionkit.data import MotionWindows


def make_folder(root: Path, clips: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for sub in ("new_joint_vecs", "texts", "audio_features"):
        (root / sub).mkdir(parents=True)
    ids = []
    for index in range(clips):
        frames = int(rng.integers(40, 200))
        clip_id = f"{index:06d}"
        ids.append(clip_id)
        np.save(root / "new_joint_vecs" / f"{clip_id}.npy", rng.normal(size=(frames, 263)).astype(np.float32))
        np.save(root / "audio_features" / f"{clip_id}.npy", rng.normal(size=(frames, 35)).astype(np.float32))
        (root / "texts" / f"{clip_id}.txt").write_text(
            "a person walks#a/DET person/NOUN walk/VERB#0.0#0.0\nsomeone runs#someone/PRON run/VERB#0.0#0.0\n"
        )
    np.save(root / "Mean.npy", np.zeros(263, np.float32))
    np.save(root / "Std.npy", np.ones(263, np.float32))
    (root / "train.txt").write_text("\n".join(ids) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--max-frames", type=int, default=196)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        make_folder(root, args.clips)
        started = time.perf_counter()
        windows = MotionWindows(root, max_frames=args.max_frames, feat_bias=25.0)
        opened = time.perf_counter() - started
        print(f"open {len(windows)} clips (header checks): {opened:.2f} s ({len(windows) / opened:.0f} clips/s)")
        started = time.perf_counter()
        count = 0
        for batch in windows.epoch(args.batch, np.random.default_rng(0)):
            count += len(batch["id"])
        elapsed = time.perf_counter() - started
        print(
            f"one epoch: {count} windows in {elapsed:.2f} s = {count / elapsed:.0f} windows/s "
            f"({count / elapsed / args.batch:.1f} batches of {args.batch}/s, with audio)"
        )


if __name__ == "__main__":
    main()
