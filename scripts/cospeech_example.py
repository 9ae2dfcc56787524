"""The worked example of docs/cospeech_metrics.md.

Run from the repository root:  python scripts/cospeech_example.py OUT_DIR

1. BC of gestures on, after and off the speech onsets: OUT_DIR/{on_beat,late,unrelated}/2_scott_0_1_1.npy
   (30-FPS joints) against OUT_DIR/audio/ (the espeak-ng clip of tests/data/speech); prints each
   folder's BC and L1div and draws OUT_DIR/on_beat_beats.png.
2. A BEAT2-layout folder (OUT_DIR/beat2: SMPL-X motion, speech, semantic labels, split table), a random
   SMPL-X-layout model (OUT_DIR/SMPLX_NEUTRAL_2020.npz) and two predictions: the ground truth itself
   (OUT_DIR/perfect) and another motion (OUT_DIR/other), for ``motionkit eval --task speech``.

Everything is synthetic: no BEAT2 data, no real model files.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

from motionkit.audio import load_speech, speech_onsets
from motionkit.evaluation.speech import evaluate_speech
from motionkit.metrics.beat_consistency import BC_UPPER_BODY
from motionkit.synthetic import beat2_motion, gesture_positions, make_beat2_corpus, synthetic_smplx_model
from motionkit.viz.speech_beats_plot import plot_speech_beats

CLIP, FPS, FRAMES = "2_scott_0_1_1", 30.0, 186
WAV = Path(__file__).resolve().parents[1] / "tests" / "data" / "speech" / "speech_16k.wav"


def gestures(onsets: np.ndarray, delay: float = 0.0, seed: int = 0) -> np.ndarray:
    """Upper-body joints sweeping at 0.5 m/s that slow to 0.15 m/s at every onset (+ delay); 55 joints."""
    rng = np.random.default_rng(seed)
    time = np.arange(FRAMES) / FPS
    dips = np.exp(-((time[:, None] - onsets[None, :] - delay) ** 2) / (2 * 0.06**2)).max(axis=1)
    speed = 0.5 - 0.35 * dips  # metres per second
    positions = np.tile(rng.normal(0, 0.3, (1, 55, 3)), (FRAMES, 1, 1))  # a still body...
    for joint in BC_UPPER_BODY:  # ...whose upper body moves at that speed along a slowly turning direction
        angle = rng.uniform(0, 2 * np.pi) + 0.8 * time
        direction = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
        positions[:, joint] += np.cumsum(direction * speed[:, None] / FPS, axis=0)
    return positions


def main(out: Path) -> None:
    (out / "audio").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(WAV, out / "audio" / f"{CLIP}.wav")
    onsets = speech_onsets(load_speech(WAV))
    motions = {"on_beat": gestures(onsets), "late": gestures(onsets, delay=0.25),
               "unrelated": gesture_positions(3, FRAMES)}
    for name, positions in motions.items():
        (out / name).mkdir(exist_ok=True)
        np.save(out / name / f"{CLIP}.npy", positions.astype(np.float32))
        result = evaluate_speech(out / name, audio_dir=out / "audio", fps=FPS, details=True)
        summary = result["summary"]
        print(f"{name:10s} BC {summary['bc']:.4f}  L1div {summary['l1div']:.4f}  "
              f"onsets {result['per_sequence'][0]['onsets']}  motion beats {result['per_sequence'][0]['motion_beats']}")
        if name == "on_beat":
            figure = plot_speech_beats(result["details"][CLIP], title=f"{CLIP} (on_beat)")
            figure.savefig(out / "on_beat_beats.png", dpi=80)


def beat2_folders(out: Path) -> None:
    make_beat2_corpus(out / "beat2", [(CLIP, 21, FRAMES)], WAV)
    np.savez(out / "SMPLX_NEUTRAL_2020.npz", **synthetic_smplx_model())
    for name, motion in (("perfect", beat2_motion(21, FRAMES)), ("other", beat2_motion(71, FRAMES))):
        (out / name).mkdir(exist_ok=True)
        np.savez(out / name / f"{CLIP}.npz", **motion)


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "cospeech_example")
    main(folder)
    beat2_folders(folder)
