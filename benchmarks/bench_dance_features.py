"""Speed of the AIST++ dance features: motionkit vs the reference loop code, and the full reference bank.

Usage::

    python benchmarks/bench_dance_features.py [--frames 1200] [--repeat 20]
        [--reference-dir DIR] [--bank-clips 1363] [--skip-bank]

1. Kinetic + geometric features of one ``--frames``-frame, 24-joint, 60-FPS
   clip.  With ``--reference-dir`` (a checkout of google/aistplusplus_api,
   the folder that holds ``aist_plusplus/``), the same clip also goes through
   its ``extract_kinetic_features`` / ``extract_manual_features``, in the same
   process, and the speed-up and the largest difference are printed.
2. The Bailando reference bank: ``--bank-clips`` clips (1363 = all AIST++
   sequences but the ignore list) with AIST++-like lengths (about 1.1 M frames
   in total, 5.2 h at 60 FPS) are written as ``joints60/*.npy`` to a temporary
   folder, then :func:`motionkit.evaluation.dance.reference_bank` reads them
   and computes both feature sets, timed end to end.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import median_time

from motionkit.evaluation.dance import reference_bank, reference_paths
from motionkit.features import geometric_features, kinetic_features


def synthetic_clip(n_frames: int, seed: int) -> np.ndarray:
    """A smooth (T, 24, 3) float32 dance-like clip: rest pose + per-joint sinusoids + a wandering root."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames)[:, None, None] / 60.0
    rest = rng.uniform(-0.4, 0.4, size=(24, 3)) + np.array([0.0, 1.0, 0.0])
    freq = rng.uniform(0.2, 2.0, size=(3, 24, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(3, 24, 3))
    motion = sum(0.08 * np.sin(2 * np.pi * freq[i] * t + phase[i]) for i in range(3))
    root = np.cumsum(rng.normal(0, 0.002, size=(n_frames, 1, 3)), axis=0)
    return (rest + motion + root).astype(np.float32)


def bench_clip(n_frames: int, repeat: int, reference_dir: str | None) -> None:
    clip = synthetic_clip(n_frames, seed=0)
    both = lambda: (kinetic_features(clip), geometric_features(clip))  # noqa: E731
    both()
    t_kin = median_time(lambda: kinetic_features(clip), repeat)
    t_geo = median_time(lambda: geometric_features(clip), repeat)
    print(f"clip: {n_frames} frames x 24 joints at 60 FPS")
    print(f"  motionkit kinetic   {t_kin * 1e3:8.2f} ms")
    print(f"  motionkit geometric {t_geo * 1e3:8.2f} ms")
    print(f"  motionkit both      {(t_kin + t_geo) * 1e3:8.2f} ms")
    if reference_dir is None:
        print("  reference: not timed (pass --reference-dir; see docs/dance_metrics.md for numbers measured here)")
        return
    sys.path.insert(0, reference_dir)
    kinetic_ref = importlib.import_module("aist_plusplus.features.kinetic")
    manual_ref = importlib.import_module("aist_plusplus.features.manual")
    start = time.perf_counter()
    ref_k = kinetic_ref.extract_kinetic_features(clip)
    t_ref_kin = time.perf_counter() - start
    start = time.perf_counter()
    ref_g = manual_ref.extract_manual_features(clip)
    t_ref_geo = time.perf_counter() - start
    print(f"  reference kinetic   {t_ref_kin * 1e3:8.1f} ms  ({t_ref_kin / t_kin:6.0f}x)")
    print(f"  reference geometric {t_ref_geo * 1e3:8.1f} ms  ({t_ref_geo / t_geo:6.0f}x)")
    t_ref, t_ours = t_ref_kin + t_ref_geo, t_kin + t_geo
    print(f"  reference both      {t_ref * 1e3:8.1f} ms  ({t_ref / t_ours:6.0f}x)")
    print(
        f"  max |difference|: kinetic {np.max(np.abs(ref_k - kinetic_features(clip))):.3g}, "
        f"geometric {np.max(np.abs(ref_g - geometric_features(clip))):.3g}"
    )


def bench_bank(n_clips: int) -> None:
    rng = np.random.default_rng(1)
    # AIST++ sequences last about 8-60 s; this mix averages ~14 s (1.1 M frames for 1363 clips).
    lengths = np.clip(rng.lognormal(np.log(720), 0.45, size=n_clips), 480, 3600).astype(int)
    with tempfile.TemporaryDirectory() as folder:
        joints_dir = Path(folder) / "joints60"
        joints_dir.mkdir()
        for index, length in enumerate(lengths):
            np.save(joints_dir / f"clip{index:04d}.npy", synthetic_clip(int(length), seed=index))
        start = time.perf_counter()
        bank = reference_bank(reference_paths(folder), protocol="bailando")
        elapsed = time.perf_counter() - start
    total = int(lengths.sum())
    print(f"reference bank: {n_clips} clips, {total} frames ({total / 60 / 3600:.2f} h at 60 FPS)")
    print(
        f"  motionkit reference_bank (read + kinetic + geometric): {elapsed:.1f} s "
        f"({total / elapsed / 1e3:.0f} k frames/s), features {bank['kinetic'].shape}, {bank['geometric'].shape}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=1200)
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--reference-dir", default=None)
    parser.add_argument("--bank-clips", type=int, default=1363)
    parser.add_argument("--skip-bank", action="store_true")
    args = parser.parse_args()
    bench_clip(args.frames, args.repeat, args.reference_dir)
    if not args.skip_bank:
        bench_bank(args.bank_clips)


if __name__ == "__main__":
    main()
