"""Rendering speed: ``motionkit.viz.render_motion`` vs HumanML3D's ``plot_3d_motion``, same clip.

Usage::

    python benchmarks/bench_render.py [--seconds 10] [--fps 20] [--motion FILE.npy] [--reference-dir DIR]

Renders ``--seconds`` of one motion at ``--fps`` to an ``.mp4`` (H.264 through
imageio-ffmpeg's ffmpeg in both cases) and prints the wall time and frames per
second.  The clip is ``--motion`` (joints ``(T, 22, 3)``, looped to length) or a
synthetic walk.  ``--reference-dir`` is a folder with a module ``hml3d_plot.py``
exposing ``plot_3d_motion`` (code cell 2 of HumanML3D's ``animation.ipynb`` with
the matplotlib >= 3.5 shims listed in benchmarks/README.md); with it the same
clip is rendered by the reference in the same process.  Both figures are
drawn at 480 x 480 pixels.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from motionkit.viz import motion_from_array, render_motion

HML_CHAINS = [[0, 2, 5, 8, 11], [0, 1, 4, 7, 10], [0, 3, 6, 9, 12, 15], [9, 14, 17, 19, 21], [9, 13, 16, 18, 20]]


def _clip(path, frames: int) -> np.ndarray:
    if path:
        joints = np.load(path)[:, :22]
    else:
        sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
        import synthetic_motions

        joints = synthetic_motions.walking(n_frames=frames, seed=0)[:, :22]
    repeats = -(-frames // joints.shape[0])
    return np.concatenate([joints] * repeats)[:frames].astype(np.float64)


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--fps", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3, help="Interleaved runs of each; the median is printed.")
    parser.add_argument("--motion", default=None)
    parser.add_argument("--reference-dir", default=None)
    args = parser.parse_args()
    frames = int(round(args.seconds * args.fps))
    joints = _clip(args.motion, frames)
    out = Path(tempfile.mkdtemp(prefix="bench-render-"))
    motion = motion_from_array(joints, fps=args.fps, title="benchmark")
    ours = lambda: render_motion(motion, out / "motionkit.mp4", fps=args.fps, panel_pixels=480)  # noqa: E731
    theirs = None
    if args.reference_dir:
        sys.path.insert(0, args.reference_dir)
        reference = importlib.import_module("hml3d_plot")
        theirs = lambda: reference.plot_3d_motion(  # noqa: E731
            str(out / "reference.mp4"), HML_CHAINS, joints.copy(), title="benchmark", figsize=(4.8, 4.8),
            fps=args.fps, radius=4)
    _timed(ours)  # warm-up: imports, font cache
    times = {"ours": [], "theirs": []}
    for _ in range(args.repeat):  # interleaved, so both see the same machine load
        times["ours"].append(_timed(ours))
        if theirs is not None:
            times["theirs"].append(_timed(theirs))
    print(f"{frames} frames ({args.seconds:g} s at {args.fps:g} FPS), 480x480 mp4, median of {args.repeat}")
    ours_s = float(np.median(times["ours"]))
    print(f"motionkit render_motion      {ours_s:7.2f} s   {frames / ours_s:6.1f} frames/s")
    if theirs is not None:
        theirs_s = float(np.median(times["theirs"]))
        print(f"HumanML3D plot_3d_motion     {theirs_s:7.2f} s   {frames / theirs_s:6.1f} frames/s")
        print(f"speed-up                     {theirs_s / ours_s:7.1f}x")


if __name__ == "__main__":
    main()
