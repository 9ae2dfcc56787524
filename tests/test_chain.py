"""One end-to-end chain, each command reading the previous command's files as a user would (issue 20).

``motionkit demo`` -> ``mcm train`` (text, then control) -> ``mcm sample --num-samples 3`` ->
``motionkit eval --metric all`` on those samples -> ``motionkit fit smpl`` -> ``motionkit export bvh`` ->
``motionkit render``.  Tiny model, a few steps on the CPU: the numbers are not a trained model's, the
test shows that every file one command writes is one the next command reads.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

pytest.importorskip("torch")


def _run(group, *args):
    result = CliRunner().invoke(group, [str(arg) for arg in args])
    assert result.exit_code == 0, result.output
    return result.output


def test_demo_train_sample_eval_fit_export_render(demo_folder, tmp_path):
    from mcm.cli import cli as mcm
    from motionkit_cli.main import cli as motionkit

    from bvh_reader import read_bvh
    from video_probe import probe

    out, music = demo_folder / "out", demo_folder / "aist" / "music"
    test_clip = (out / "full_test.txt").read_text().split()[0]  # a whole test dance: its audio and its music
    text, control, samples = tmp_path / "text.pt", tmp_path / "control.pt", tmp_path / "samples"
    _run(mcm, "train", "--data", out, "--stage", "text", "--config", "tiny", "--text-encoder", "hashing",
         "--steps", 2, "--batch-size", 2, "--out", text)
    _run(mcm, "train", "--data", out, "--stage", "control", "--init", text, "--steps", 2, "--batch-size", 2,
         "--out", control)
    _run(mcm, "sample", "--checkpoint", control, "--text", "a dancer performs a basic break dance", "--audio",
         out / "audio_features" / f"{test_clip}.npy", "--num-samples", 3, "--frames", 100, "--steps", 2,
         "--out", samples)
    names = sorted(path.name for path in samples.glob("*.npy"))
    assert names == [f"{test_clip}_{k:03d}.npy" for k in range(3)]  # named after the audio file's clip

    scores = json.loads(_run(motionkit, "eval", "--metric", "all", "--pred", samples, "--gt", out, "--music", music,
                             "--format", "json"))
    assert set(scores["summary"]) == {"fid_k", "fid_g", "div_k", "div_g", "bas", "pfc"}
    assert all(np.isfinite(value) for value in scores["summary"].values())
    assert len(scores["per_sequence"]) == 3  # each sample found its music through the one name rule
    assert scores["info"]["reference_clips"] == 3  # the bank: the whole dances of joints60/, never slices

    sample = samples / names[0]
    fit = tmp_path / "fit.npz"
    _run(motionkit, "fit", "smpl", sample, fit, "--max-evaluations", 3)
    with np.load(fit) as parameters:
        assert parameters["smpl_poses"].shape == (100, 72) and float(np.ravel(parameters["fps"])[0]) == 20.0
    bvh = tmp_path / "dance.bvh"
    _run(motionkit, "export", "bvh", fit, bvh)
    parsed = read_bvh(bvh.read_text())
    assert parsed["motion"].shape[0] == 100 and len(parsed["names"]) == 22
    video = tmp_path / "dance.mp4"
    _run(motionkit, "render", sample, "-o", video, "--size", 128, "--music", music / f"{test_clip.split('_')[4]}.wav")
    frames, seconds = probe(video)
    assert frames == 100 and seconds == pytest.approx(5.0, abs=0.06)
