"""Speed of the text-to-motion protocol and of the T2M evaluator bridge.

Usage::

    python benchmarks/bench_t2m.py [--pairs 4384] [--replications 20] [--motions 256] [--skip-evaluator]

1. :func:`motionkit.evaluation.t2m.evaluate_embeddings` at the HumanML3D test-set size
   (4384 pairs = 137 batches of 32, 512-d, 4384 ground-truth embeddings, 100 × 30
   MultiModality generations), ``--replications`` times.  Goal: well under the time the
   evaluator itself needs to embed the set (seconds, not minutes).
2. :meth:`motionkit.t2m.T2MEvaluator.embed_motions` throughput on a random checkpoint
   with the layout of ``finest.tar`` (needs torch), 196-frame motions, batch 32.  The
   reference wrapper runs the same networks; on the 2-core development machine both
   embedded 10-20 motions/s (noisy, shared machine).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from motionkit.evaluation.t2m import evaluate_embeddings


def bench_protocol(pairs: int, replications: int) -> None:
    rng = np.random.default_rng(0)
    motion = rng.standard_normal((pairs, 512)).astype(np.float32)
    arrays = {
        "text": motion + rng.standard_normal(motion.shape).astype(np.float32),
        "motion": motion,
        "gt_motion": rng.standard_normal((pairs, 512)).astype(np.float32),
        "mm_motion": rng.standard_normal((100, 30, 512)).astype(np.float32),
    }
    start = time.perf_counter()
    evaluate_embeddings(arrays, replications=replications)
    elapsed = time.perf_counter() - start
    print(f"evaluate_embeddings: {pairs} pairs, {replications} replications: {elapsed:.2f} s")


def bench_evaluator(motions: int) -> None:
    try:
        import torch
    except ImportError:
        print("embed_motions: skipped (torch not installed)")
        return
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from t2m_random_checkpoint import load_layout, random_checkpoint

    from motionkit.t2m import load_evaluator

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "finest.tar"
        torch.save(random_checkpoint(load_layout(), 0), path)
        evaluator = load_evaluator(path, mean=np.zeros(263), std=np.ones(263))
    rng = np.random.default_rng(1)
    features = rng.standard_normal((motions, 196, 263)).astype(np.float32)
    lengths = rng.integers(10, 50, motions) * 4
    evaluator.embed_motions(features[:32], lengths[:32], batch_size=32)  # warm-up
    start = time.perf_counter()
    evaluator.embed_motions(features, lengths, batch_size=32)
    elapsed = time.perf_counter() - start
    print(f"embed_motions: {motions} motions in {elapsed:.2f} s ({motions / elapsed:.1f} motions/s, "
          f"{torch.get_num_threads()} threads)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=4384)
    parser.add_argument("--replications", type=int, default=20)
    parser.add_argument("--motions", type=int, default=256)
    parser.add_argument("--skip-evaluator", action="store_true")
    args = parser.parse_args()
    bench_protocol(args.pairs, args.replications)
    if not args.skip_evaluator:
        bench_evaluator(args.motions)


if __name__ == "__main__":
    main()
