"""Benchmark: convert an AIST++-sized synthetic corpus (1408 sequences, 5.2 h at 60 FPS, 60 tracks).

    python benchmarks/bench_convert.py [--jobs 2] [--workdir /tmp/motionkit-bench] [--scale 1.0]

The corpus (seeded SMPL dances + click-track music, ``motionkit.synthetic``)
is written once to WORKDIR/aist and reused; the conversion goes to a fresh
WORKDIR/out each run.  Reported: corpus generation time (not part of the
conversion), the conversion wall time split into audio and motion stages, the
throughput, and a rerun (resume) time.  Goal: under 60 s on a 2-core machine.

For scale: the reference HumanML3D ``motion_representation`` runs at about 24
files/s on CPU (its own log in EricGuo5513/HumanML3D#122; not re-measured
here), i.e. about 59 s for 1408 files of features alone, without FK, audio or
any I/O besides reading joints.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from motionkit.convert.aistpp import aist_conversion
from motionkit.synthetic import make_aist_corpus
from motionkit.convert.runner import run_conversion
from motionkit.convert.texts import AIST_GENRES

NUM_SEQUENCES = 1408
TOTAL_HOURS = 5.2
MUSIC_IDS = tuple(f"m{genre[1:]}{digit}" for genre in AIST_GENRES for digit in range(6))  # 60 tracks


def corpus_durations(num_sequences: int, total_seconds: float, seed: int = 0) -> list:
    """AIST++-like clip lengths: mostly short basic dances, some long advanced ones, within 7.4-48 s."""
    rng = np.random.default_rng(seed)
    basic = rng.uniform(7.4, 12.6, num_sequences)
    advanced = rng.uniform(25.0, 48.0, num_sequences)
    # Music is assigned round-robin, so blocks of 60 alternate basic/advanced:
    # every track gets both kinds (its length is set by its longest dance).
    is_advanced = (np.arange(num_sequences) // 60) % 5 == 4
    seconds = np.where(is_advanced, advanced, basic)
    # Scale to the wanted total, keeping every clip inside AIST++'s range.
    for _ in range(20):
        seconds = np.clip(seconds * total_seconds / seconds.sum(), 7.4, 48.0)
    return [float(s) for s in seconds.round(2)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--workdir", default="/tmp/motionkit-bench")
    parser.add_argument("--scale", type=float, default=1.0, help="fraction of the corpus (for quick runs)")
    args = parser.parse_args(argv)

    num_sequences = max(8, int(round(NUM_SEQUENCES * args.scale)))
    durations = corpus_durations(num_sequences, TOTAL_HOURS * 3600 * args.scale)
    workdir = Path(args.workdir)
    corpus = workdir / "aist"
    stamp = {"sequences": num_sequences, "seconds": round(sum(durations), 1), "music": len(MUSIC_IDS), "v": 2}
    stamp_path = workdir / "corpus.json"
    if not stamp_path.is_file() or json.loads(stamp_path.read_text()) != stamp:
        shutil.rmtree(corpus, ignore_errors=True)
        started = time.perf_counter()
        make_aist_corpus(corpus, durations=durations, music_ids=MUSIC_IDS, seed=1, num_val=20, num_test=20,
                         num_ignored=45)
        stamp_path.write_text(json.dumps(stamp))
        print(f"corpus generated in {time.perf_counter() - started:.1f} s (not part of the conversion)")
    frames = int(sum(round(d * 60) for d in durations))
    print(f"corpus: {num_sequences} sequences, {sum(durations) / 3600:.2f} h, {frames} frames at 60 FPS, "
          f"{len(MUSIC_IDS)} music tracks -> {corpus}")

    out = workdir / "out"
    shutil.rmtree(out, ignore_errors=True)
    stages = {}

    class Timed:
        def __init__(self, total, label):
            self.label = label

        def __enter__(self):
            self.start = time.perf_counter()
            return self

        def __exit__(self, *exc):
            stages[self.label] = time.perf_counter() - self.start
            return False

        def update(self, n):
            pass

    started = time.perf_counter()
    summary = run_conversion(aist_conversion(corpus, out), jobs=args.jobs, progress=Timed)
    wall = time.perf_counter() - started
    counts = summary.counts
    print(f"conversion (--jobs {args.jobs}): {wall:.1f} s wall "
          f"(audio {stages.get('audio tracks', 0):.1f} s, motions {stages.get('sequences', 0):.1f} s, "
          f"index/stats/manifest {wall - sum(stages.values()):.1f} s); "
          f"{counts.ok} ok, {counts.failed} failed, {counts.ignored} ignored")
    print(f"throughput: {counts.ok / wall:.1f} sequences/s, {frames / wall / 1e3:.1f} k frames (60 FPS)/s")
    print("reference for scale: HumanML3D motion_representation ~24 files/s for the 263-dim features alone "
          "(its log in EricGuo5513/HumanML3D#122; not measured here)")
    started = time.perf_counter()
    rerun = run_conversion(aist_conversion(corpus, out), jobs=args.jobs)
    print(f"rerun (everything resumed: {rerun.resumed}): {time.perf_counter() - started:.1f} s")
    goal = 60.0 * args.scale
    print(f"goal: under {goal:.0f} s -> {'met' if wall < goal else 'NOT met'}")
    return 0 if not summary.errors else 1


if __name__ == "__main__":
    sys.exit(main())
