"""Co-speech: the control stage on a converted BEAT2 folder (speech audio features) and
sampling from a speech ``.wav`` with text and audio guidance together.

The BEAT2 input is synthetic (SMPL-X-layout ``.npz`` at 30 FPS, 16-kHz noise "speech",
a Praat TextGrid transcript) and goes through ``motionkit``'s own BEAT2 converter.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

import mcm
from mcm.cli import cli
from motionkit.synthetic import textgrid_text

CLIPS = {"2_scott_0_1_1": "train", "2_scott_0_2_2": "train", "4_lawrence_0_3_3": "test"}
FRAMES_30 = 120


@pytest.fixture(scope="module")
def beat_folder(tmp_path_factory):
    from motionkit.convert.beat2 import beat_conversion
    from motionkit.convert.demo import synthesize_dance, write_wav
    from motionkit.convert.runner import run_conversion

    root = tmp_path_factory.mktemp("beat") / "beat_english_v2.0.0"
    for folder in ("smplxflame_30", "wave16k", "textgrid"):
        (root / folder).mkdir(parents=True)
    rng = np.random.default_rng(3)
    for seed, clip in enumerate(CLIPS):
        dance = synthesize_dance(FRAMES_30, bpm=90, seed=seed, fps=30)
        poses = np.zeros((FRAMES_30, 165))
        poses[:, :66] = 0.5 * dance["smpl_poses"][:, :66]
        trans = dance["smpl_trans"] / dance["smpl_scaling"][0] * np.array([0.3, 1.0, 0.3])
        np.savez(root / "smplxflame_30" / f"{clip}.npz", poses=poses, trans=trans, betas=np.zeros(300),
                 expressions=np.zeros((FRAMES_30, 100)), mocap_frame_rate=np.array(30))
        write_wav(root / "wave16k" / f"{clip}.wav", 0.1 * rng.standard_normal(16000 * FRAMES_30 // 30), 16000)
        (root / "textgrid" / f"{clip}.TextGrid").write_text(textgrid_text(["hello", "everyone", "today"], FRAMES_30 / 30))
    with open(root / "train_test_split.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["id", "type"])
        writer.writerows(CLIPS.items())
    out = root.parent / "out"
    run_conversion(beat_conversion(root, out), jobs=1, allow_empty_split=True)  # 2 train clips, 1 test, no val
    return {"root": root, "out": out}


@pytest.mark.slow
def test_control_stage_on_speech_and_sampling_from_a_wav(beat_folder, tmp_path):
    out = beat_folder["out"]
    config = mcm.load_config("tiny").replace(text_encoder="hashing", hashing_dim=16, max_frames=32,
                                             latent_dim=32, ff_size=32, num_layers=1, text_latent_dim=16,
                                             text_ff_size=16, batch_size_text=4, batch_size_control=4, ddim_steps=3)
    trainer = mcm.make_trainer(out, stage="text", config=config, seed=0)
    trainer.step()
    text_ckpt = trainer.save(tmp_path / "text.pt", data_dir=out)
    runner = CliRunner()
    control_ckpt = tmp_path / "speech.pt"
    result = runner.invoke(cli, ["train", "--data", str(out), "--stage", "control", "--init", str(text_ckpt),
                                 "--steps", "2", "--out", str(control_ckpt)])
    assert result.exit_code == 0, result.output
    payload = mcm.read_checkpoint(control_ckpt)
    assert payload["audio_dim"] == 35 and payload["stage"] == "control"
    # The speech rows were z-normalised with the train split's statistics.
    from motionkit.data import ConvertedFolder, audio_mean_std

    folder = ConvertedFolder(out)
    expected_mean, _ = audio_mean_std(folder, folder.split_ids("train"))
    np.testing.assert_allclose(payload["audio_mean"].numpy(), expected_mean, rtol=1e-5, atol=1e-6)

    # `mcm sample --audio speech.wav`: the converter's recipe, as long as the speech (past the 32-frame window).
    clip = "4_lawrence_0_3_3"
    wav = beat_folder["root"] / "wave16k" / f"{clip}.wav"
    stored = np.load(out / "audio_features" / f"{clip}.npy")
    rows = mcm.load_audio_rows(wav)
    np.testing.assert_allclose(rows[: len(stored)], stored, rtol=1e-4, atol=1e-4)
    samples = tmp_path / "samples"
    result = runner.invoke(cli, ["sample", "--checkpoint", str(control_ckpt), "--audio", str(wav),
                                 "--text", 'a person says "hello everyone today"', "--guidance-text", "2",
                                 "--guidance-audio", "2", "--overlap", "8", "--out", str(samples)])
    assert result.exit_code == 0, result.output
    motion = np.load(samples / f"{clip}.npy")
    assert motion.shape == (len(rows), 263) and len(rows) > 32 and np.all(np.isfinite(motion))
    listing = json.loads((samples / "samples.json").read_text())
    assert listing["guidance_text"] == 2.0 and listing["guidance_audio"] == 2.0
    assert listing["window"] == 32 and listing["overlap"] == 8 and listing["windows"] > 1
