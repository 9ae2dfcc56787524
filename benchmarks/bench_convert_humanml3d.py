"""Benchmark: rebuild an AMASS-sized HumanML3D (synthetic corpus) with mirrors.

    python benchmarks/bench_convert_humanml3d.py [--scale 0.1] [--jobs 2] [--workdir /tmp/motionkit-hml-bench]

Full scale (``--scale 1``) is what HumanML3D is built from: ~11,000 AMASS SMPL-H
files (~40 h of motion at mixed frame rates: 120, 60, 100, 59.94, 250 FPS), 13,400
``index.csv`` crops of ~7 s, 1,190 HumanAct12-sized joint files, their texts and
splits -> ~29,200 clips with the mirrors (``new_joints/``, ``new_joint_vecs/``,
``texts/``, Mean/Std, lists, manifest).  Goal: under 5 minutes on 2 cores.

The corpus (seeded smooth SMPL-H poses, the synthetic SMPL-H model files of
``tests/data/humanml3d_build``) is written once to WORKDIR/corpus and reused;
each run converts into a fresh WORKDIR/out.  Files are streamed: each worker
holds one AMASS file at a time, and Mean/Std are accumulated file by file, so
memory does not grow with the corpus (peak RSS is printed).

Reference for scale (not part of this script; docs/converters.md says how it was
timed once): on 60 files of this corpus with real-sized (6,890-vertex) synthetic
SMPL-H files the notebooks took 0.30 CPU-s per AMASS file (``raw_pose_processing``)
plus 21 ms per clip (``motion_representation``) = about 65 CPU-min at full scale in
one process; its notebook says "a few hours" on real data.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "tests" / "data" / "humanml3d_build" / "inputs" / "body_models"
FULL_FILES, FULL_HOURS, FULL_HUMANACT12 = 11000, 40.0, 1190
RATES = (120.0, 60.0, 100.0, 59.94, 250.0)
RATE_WEIGHTS = (0.6, 0.15, 0.15, 0.03, 0.07)
SUBSETS = ("KIT", "CMU", "BMLmovi", "Eyes_Japan_Dataset", "MPI_HDM05", "TotalCapture", "MPI_Limits",
           "Transitions_mocap", "SSM_synced", "ACCAD")
CAPTION = ("a person walks forward and turns left#a/DET person/NOUN walk/VERB forward/ADV and/CCONJ "
           "turn/VERB left/ADV#0.0#0.0\n")


def _poses(rng, frames: int, fps: float) -> tuple:
    t = np.arange(frames)[:, None] / fps
    poses = np.zeros((frames, 156), dtype=np.float32)
    poses[:, 0] = np.pi / 2  # z-up body
    poses[:, 3:66] = 0.3 * np.sin(2 * np.pi * rng.uniform(0.3, 1.5, 63) * t + rng.uniform(0, 6.3, 63))
    trans = np.concatenate([0.5 * t, 0.1 * np.sin(t), 0.9 + 0.02 * np.sin(7 * t)], axis=1).astype(np.float32)
    return poses, trans


def _amass_file(root: Path, index: int, rng, seconds: float) -> tuple:
    fps = float(rng.choice(RATES, p=RATE_WEIGHTS))
    subset = SUBSETS[index % len(SUBSETS)]
    relative = f"{subset}/s{index // 50:03d}/clip{index:05d}_poses"
    frames = int(seconds * fps)
    poses, trans = _poses(rng, frames, fps)
    path = root / "amass" / f"{relative}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, poses=poses, trans=trans, betas=rng.normal(size=16), mocap_framerate=np.array(fps),
             gender=np.array("male" if index % 2 else "female"))
    return relative, int(frames / int(fps / 20))


def _index_rows(relative: str, frames20: int, rng) -> list:
    from motionkit.convert.humanml3d import reference_trim_frames

    usable = frames20 - reference_trim_frames(relative)
    rows = []
    for _ in range(1 + int(rng.random() < 0.22)):  # ~1.22 crops per file, as in HumanML3D
        length = int(min(usable, rng.uniform(60, 200)))
        start = int(rng.integers(0, max(1, usable - length)))
        rows.append((f"./pose_data/{relative}.npy", start, start + length))
    return rows


def make_corpus(root: Path, scale: float, seed: int = 0) -> dict:
    """Write the synthetic corpus under ``root``; returns its size."""
    from motionkit.body import smpl_joints

    rng = np.random.default_rng(seed)
    num_files = max(10, int(FULL_FILES * scale))
    seconds = rng.gamma(2.0, FULL_HOURS * 3600 / FULL_FILES / 2.0, num_files).clip(4.5, 120)
    rows = []
    for index in range(num_files):
        relative, frames20 = _amass_file(root, index, rng, float(seconds[index]))
        rows += _index_rows(relative, frames20, rng)
    (root / "humanact12").mkdir(parents=True, exist_ok=True)
    for index in range(max(2, int(FULL_HUMANACT12 * scale))):
        poses, trans = _poses(rng, int(rng.integers(40, 120)), 20.0)
        joints = smpl_joints(poses[:, :72], translation=trans)[:, :, [0, 2, 1]] * [1, 1, -1]  # z-up -> y-up
        np.save(root / "humanact12" / f"P{index:04d}.npy", joints.astype(np.float32))
        rows.append((f"./pose_data/humanact12/humanact12/P{index:04d}.npy", 0, -1))
    (root / "texts").mkdir(exist_ok=True)
    (root / "splits").mkdir(exist_ok=True)
    lines = ["source_path,start_frame,end_frame,new_name"]
    names = []
    for number, (source, start, end) in enumerate(rows):
        names.append(f"{number:06d}")
        lines.append(f"{source},{start},{end},{number:06d}.npy")
        (root / "texts" / f"{number:06d}.txt").write_text(CAPTION * 3)
    (root / "index.csv").write_text("\n".join(lines) + "\n")
    (root / "splits" / "train.txt").write_text("".join(f"{n}\nM{n}\n" for n in names[: int(0.8 * len(names))]))
    (root / "splits" / "test.txt").write_text("".join(f"{n}\nM{n}\n" for n in names[int(0.8 * len(names)):]))
    return {"amass_files": num_files, "hours": float(seconds.sum() / 3600), "rows": len(rows)}


def _cpu_seconds() -> float:
    return sum(resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
               for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scale", type=float, default=0.1, help="fraction of the full corpus (1 = AMASS-sized)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/motionkit-hml-bench"))
    args = parser.parse_args(argv)
    from motionkit.convert.humanml3d import humanml3d_conversion
    from motionkit.convert.runner import run_conversion

    corpus = args.workdir / f"corpus-{args.scale:g}"
    if not (corpus / "index.csv").is_file():
        shutil.rmtree(corpus, ignore_errors=True)
        started = time.perf_counter()
        size = make_corpus(corpus, args.scale)
        print(f"corpus: {size} written in {time.perf_counter() - started:.1f} s (not part of the conversion)")
    out = args.workdir / "out"
    shutil.rmtree(out, ignore_errors=True)
    conversion = humanml3d_conversion(corpus / "amass", out, humanact12=corpus / "humanact12",
                                      index=corpus / "index.csv", texts=corpus / "texts", splits=corpus / "splits",
                                      body_models=MODELS)
    cpu_before = _cpu_seconds()
    started = time.perf_counter()
    result = run_conversion(conversion, jobs=args.jobs)
    seconds = time.perf_counter() - started
    cpu = _cpu_seconds() - cpu_before
    clips = result.counts.ok
    peak = max(resource.getrusage(who).ru_maxrss for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    print(f"motionkit: {clips} clips ({result.counts.failed} failed) in {seconds:.1f} s "
          f"= {clips / seconds:.0f} clips/s on {args.jobs} workers; peak RSS of one process {peak / 1024:.0f} MiB")
    full_clips = clips / args.scale
    print(f"extrapolated to full scale (x{1 / args.scale:g}, linear): {full_clips:.0f} clips in "
          f"{seconds / args.scale / 60:.1f} min wall as measured (goal: < 5 min)")
    # On a shared machine the wall time depends on the other load; the CPU time does not.
    print(f"CPU time (all processes): {cpu:.1f} s -> {cpu / args.scale / 60:.1f} CPU-min at full scale = "
          f"{cpu / args.scale / 60 / args.jobs:.1f} min on {args.jobs} dedicated cores "
          f"(load average now {os.getloadavg()[0]:.1f})")
    started = time.perf_counter()
    rerun = run_conversion(humanml3d_conversion(corpus / "amass", out, humanact12=corpus / "humanact12",
                                                index=corpus / "index.csv", texts=corpus / "texts",
                                                splits=corpus / "splits", body_models=MODELS), jobs=args.jobs)
    print(f"rerun (resume): {rerun.resumed} resumed in {time.perf_counter() - started:.1f} s")
    print("reference (timed once, docs/converters.md): ~65 CPU-min at full scale in one process "
          "(0.30 CPU-s per AMASS file + 21 ms per clip)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
