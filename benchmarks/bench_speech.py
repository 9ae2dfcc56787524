"""Speed of the co-speech protocol (``motionkit eval --task speech``) on BEAT2-sized clips.

Usage::

    python benchmarks/bench_speech.py [--clips 2] [--seconds 60] [--vertices 10475]

Builds a synthetic BEAT2 folder (``motionkit.synthetic``: SMPL-X-layout model with
``--vertices`` vertices, 300 shape + 100 expression directions; motions at 30 FPS;
the espeak-ng speech of ``tests/data/speech`` tiled to the clip length) and random
FGD-encoder weights, then times :func:`motionkit.evaluation.speech.evaluate_speech`
with every metric, per metric family.  BEAT2's English test split is about an hour
of speech; the goal is minutes on a laptop core, not the reference's GPU loop.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def build(root: Path, clips: int, seconds: float, vertices: int) -> dict:
    import torch

    from motionkit.skeleton import SMPLX_PARENTS
    from motionkit.speech.networks import SkeletonEncoder
    from motionkit.synthetic import beat2_motion, make_beat2_corpus, synthetic_smplx_model, write_wav
    from speech_random_encoder import load_layout, random_state

    frames = int(seconds * 30)
    from scipy.io import wavfile

    _, speech = wavfile.read(ROOT / "tests" / "data" / "speech" / "speech_16k.wav")
    tiled = np.tile(speech / 32768.0, int(np.ceil(seconds * 16000 / len(speech))))[: int(seconds * 16000)]
    write_wav(root / "speech.wav", tiled, 16000)
    names = [(f"2_scott_0_{i}_{i}", 30 + i, frames) for i in range(1, clips + 1)]
    make_beat2_corpus(root / "gt", names, root / "speech.wav")
    (root / "pred").mkdir()
    for name, seed, length in names:
        np.savez(root / "pred" / f"{name}.npz", **beat2_motion(seed + 50, length))
    np.savez(root / "model.npz", **synthetic_smplx_model(num_vertices=vertices))
    fixed = {f"encoder.{k}": v.numpy() for k, v in SkeletonEncoder(SMPLX_PARENTS).state_dict().items()}
    state = random_state(load_layout(), fixed)
    torch.save({"model_state": {k: torch.from_numpy(v) for k, v in state.items()}}, root / "weights.bin")
    return {"gt_dir": root / "gt", "body_model": root / "model.npz", "fgd_weights": root / "weights.bin"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--vertices", type=int, default=10475)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    from motionkit.evaluation.speech import evaluate_speech

    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        inputs = build(root, args.clips, args.seconds, args.vertices)
        evaluate_speech(root / "pred", metrics=["bc", "fgd"], **inputs)  # imports and JIT of librosa, torch
        minutes = args.clips * args.seconds / 60
        for metrics in (["bc", "l1div", "srgr"], ["face_mse", "face_lvd"], ["fgd"]):
            start = time.perf_counter()
            evaluate_speech(root / "pred", metrics=metrics, **inputs)
            elapsed = time.perf_counter() - start
            print(f"{'+'.join(metrics):20s} {elapsed:7.2f} s for {minutes:.1f} min of motion "
                  f"({elapsed / minutes:.2f} s per minute, {args.vertices} vertices)")


if __name__ == "__main__":
    main()
