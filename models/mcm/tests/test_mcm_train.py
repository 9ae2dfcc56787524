"""End to end on the CPU: text stage, control stage, sampling, checkpoints and the CLI.

The data are a seeded synthetic converted folder (:mod:`mcm.synthetic`): walking
clips of the HumanML3D target skeleton whose gait phase is also in the audio
rows.  Sizes and step counts are small so that the module runs in well under a
minute on two cores.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from click.testing import CliRunner

import motionkit
from motionkit.features import hml263_to_joints
from motionkit.skeleton import HML_TARGET_OFFSETS, bone_lengths

import mcm
from mcm.cli import cli
from mcm.model import CONTROL_PREFIXES

from mcm.synthetic import make_folder

TEXT_STEPS = 200
CONTROL_STEPS = 80
#: The text stage must bring the fixed-set loss below this fraction of its start.
TEXT_LOSS_FRACTION = 0.3
#: The control stage must bring the audio-conditioned loss below this fraction of its start.
CONTROL_LOSS_FRACTION = 0.7

CONFIG = dict(
    text_encoder="hashing", hashing_dim=32, max_frames=40, min_frames=24,
    latent_dim=64, ff_size=128, num_layers=2, num_heads=4,
    text_latent_dim=32, text_ff_size=64, text_num_layers=1, text_num_heads=4,
    batch_size_text=16, batch_size_control=16, lr=1e-3, feat_bias=1.0, ddim_steps=20,
)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return make_folder(tmp_path_factory.mktemp("mcm") / "synthetic", n_clips=8, n_frames=60, seed=0)


@pytest.fixture(scope="module")
def config():
    return mcm.load_config("tiny").replace(name="test", **CONFIG)


@pytest.fixture(scope="module")
def text_run(data_dir, config, tmp_path_factory):
    trainer = mcm.make_trainer(data_dir, stage="text", config=config, seed=0)
    eval_set = trainer.make_eval_set(32, seed=123)
    start = trainer.eval_loss(eval_set)
    for _ in range(TEXT_STEPS):
        trainer.step()
    end = trainer.eval_loss(eval_set)
    path = trainer.save(tmp_path_factory.mktemp("ckpt") / "text.pt", data_dir=data_dir)
    return {"trainer": trainer, "start": start, "end": end, "checkpoint": path}


@pytest.fixture(scope="module")
def control_run(data_dir, text_run, tmp_path_factory):
    trainer = mcm.make_trainer(data_dir, stage="control", init_checkpoint=text_run["checkpoint"], seed=1)
    model = trainer.model
    before = {k: v.detach().clone() for k, v in model.state_dict().items()}
    eval_set = trainer.make_eval_set(32, seed=123)
    start = trainer.eval_loss(eval_set)
    for _ in range(CONTROL_STEPS):
        trainer.step()
    end = trainer.eval_loss(eval_set)
    path = trainer.save(tmp_path_factory.mktemp("ckpt") / "control.pt", data_dir=data_dir)
    return {"trainer": trainer, "start": start, "end": end, "checkpoint": path, "before": before}


def test_text_stage_lowers_the_loss(text_run):
    assert np.isfinite(text_run["start"]) and text_run["start"] > 0
    assert text_run["end"] < TEXT_LOSS_FRACTION * text_run["start"], (text_run["start"], text_run["end"])


def test_control_stage_starts_at_the_text_model_and_lowers_the_audio_loss(text_run, control_run):
    # Zero bridges: the fresh dual-branch model is the text model, so the same fixed set
    # (same windows, timesteps, noise) gives the same loss.
    assert control_run["start"] == pytest.approx(text_run["end"], rel=1e-6)
    assert control_run["end"] < CONTROL_LOSS_FRACTION * control_run["start"], (control_run["start"], control_run["end"])


def test_control_stage_trains_only_the_control_parts(control_run, text_run):
    model = control_run["trainer"].model
    before = control_run["before"]
    after = model.state_dict()
    text_state = text_run["trainer"].model.state_dict()
    frozen = [k for k in after if not k.startswith(CONTROL_PREFIXES)]
    assert frozen and all(torch.equal(after[k], before[k]) for k in frozen)
    assert all(torch.equal(after[k], text_state[k]) for k in frozen)
    # The control branch started as the trained main branch ...
    for key in text_state:
        if key.startswith("main_branch."):
            assert torch.equal(before["control_branch." + key[len("main_branch."):]], text_state[key])
    # ... and every trained part moved.
    for prefix in CONTROL_PREFIXES:
        keys = [k for k in after if k.startswith(prefix)]
        assert keys and any(not torch.equal(after[k], before[k]) for k in keys), prefix
    assert all(not p.requires_grad for n, p in model.named_parameters() if not n.startswith(CONTROL_PREFIXES))


def _check_skeletons(features: np.ndarray, data_dir) -> None:
    assert features.dtype == np.float32 and np.all(np.isfinite(features))
    joints = hml263_to_joints(features)
    lengths = bone_lengths(joints)[..., 1:]  # (B, T, 21)
    target = np.linalg.norm(HML_TARGET_OFFSETS, axis=-1)[1:]
    relative = lengths / target - 1.0
    # Every bone's average length is the target's within 5%, and 95% of all per-frame lengths are.
    assert np.abs(lengths.mean(axis=(0, 1)) / target - 1.0).max() < 0.05
    assert np.quantile(np.abs(relative), 0.95) < 0.05
    # Not a frozen mean pose: the local joint positions move about as much as in the data.
    data = np.stack([np.load(data_dir / "new_joint_vecs" / f"clip{i:03d}.npy")[:40] for i in range(8)])
    motion_std = features[..., 4:67].std(axis=1).mean()
    data_std = data[..., 4:67].std(axis=1).mean()
    assert 0.3 * data_std < motion_std < 2.0 * data_std, (motion_std, data_std)


def test_text_samples_are_plausible_skeletons(text_run, data_dir):
    loaded = mcm.load_checkpoint(text_run["checkpoint"])
    captions = ["a person walks slowly", "a person walks fast with big steps"] * 2
    features = mcm.generate(loaded, captions, frames=40, sampler="ddim", steps=20, seed=0)
    assert features.shape == (4, 40, 263)
    _check_skeletons(features, data_dir)
    again = mcm.generate(loaded, captions, frames=40, sampler="ddim", steps=20, seed=0)
    np.testing.assert_array_equal(features, again)


def test_audio_samples_are_plausible_skeletons(control_run, data_dir):
    loaded = mcm.load_checkpoint(control_run["checkpoint"])
    audio = np.load(data_dir / "audio_features" / "clip000.npy")
    captions = ["a person walks slowly"] * 4
    features = mcm.generate(loaded, captions, frames=40, audio_rows=audio, sampler="ddim", steps=20, seed=0)
    _check_skeletons(features, data_dir)
    guided = mcm.generate(
        loaded, captions, frames=40, audio_rows=audio, steps=20, seed=0, guidance_text=2.0, guidance_audio=2.0
    )
    assert np.all(np.isfinite(guided)) and not np.array_equal(guided, features)


def test_ddpm_sampler_runs(text_run):
    loaded = mcm.load_checkpoint(text_run["checkpoint"])
    features = mcm.generate(loaded, ["a person walks slowly"], frames=24, sampler="ddpm", seed=0)
    assert features.shape == (1, 24, 263) and np.all(np.isfinite(features))


def test_checkpoint_records_config_and_versions(text_run, control_run, config):
    text_payload = mcm.read_checkpoint(text_run["checkpoint"])
    assert text_payload["stage"] == "text" and text_payload["audio_dim"] is None
    assert mcm.MCMConfig.from_dict(text_payload["config"]) == config
    assert text_payload["motionkit_version"] == motionkit.__version__
    assert text_payload["mcm_version"] == mcm.__version__
    assert text_payload["text_encoder"] == {"name": "hashing", "dim": 32}
    assert len(text_payload["losses"]) == TEXT_STEPS and text_payload["step"] == TEXT_STEPS
    control_payload = mcm.read_checkpoint(control_run["checkpoint"])
    assert control_payload["stage"] == "control" and control_payload["audio_dim"] == 8
    assert control_payload["audio_mean"].shape == (8,)
    torch.testing.assert_close(control_payload["std"], text_payload["std"])


def test_cli_train_and_sample(data_dir, tmp_path):
    config_path = tmp_path / "small.json"
    small = dict(CONFIG, latent_dim=32, ff_size=64, num_layers=1, log_every=1, save_every=0, name="cli")
    config_path.write_text(json.dumps(small))
    runner = CliRunner()
    text_ckpt, control_ckpt = tmp_path / "t.pt", tmp_path / "c.pt"
    result = runner.invoke(cli, ["train", "--data", str(data_dir), "--stage", "text", "--config", str(config_path),
                                 "--steps", "3", "--out", str(text_ckpt)])
    assert result.exit_code == 0, result.output
    assert "step 3/3" in result.output and text_ckpt.is_file()
    result = runner.invoke(cli, ["train", "--data", str(data_dir), "--stage", "control", "--init", str(text_ckpt),
                                 "--steps", "2", "--out", str(control_ckpt)])
    assert result.exit_code == 0, result.output
    out_dir = tmp_path / "samples"
    result = runner.invoke(cli, ["sample", "--checkpoint", str(control_ckpt), "--text", "a person walks",
                                 "--text", "someone walks fast", "--num-samples", "2",
                                 "--audio", str(data_dir / "audio_features" / "clip001.npy"),
                                 "--frames", "16", "--steps", "5", "--out", str(out_dir)])
    assert result.exit_code == 0, result.output
    listing = json.loads((out_dir / "samples.json").read_text())
    assert [s["caption"] for s in listing["samples"]] == ["a person walks"] * 2 + ["someone walks fast"] * 2
    assert [s["file"] for s in listing["samples"]] == [f"clip001_{i:03d}.npy" for i in range(4)]
    for record in listing["samples"]:
        motion = np.load(out_dir / record["file"])
        assert motion.shape == (16, 263) and motion.dtype == np.float32 and np.all(np.isfinite(motion))
    # A second run into the same folder replaces its samples.json: only with --overwrite (issue 21).
    result = runner.invoke(cli, ["sample", "--checkpoint", str(text_ckpt), "--text", "a person walks",
                                 "--frames", "12", "--steps", "3", "--out", str(out_dir), "--name", "walk"])
    assert result.exit_code == 1 and "samples.json exists (use --overwrite to replace it)" in result.output
    result = runner.invoke(cli, ["sample", "--checkpoint", str(text_ckpt), "--text", "a person walks",
                                 "--frames", "12", "--steps", "3", "--out", str(out_dir), "--name", "walk",
                                 "--overwrite"])
    assert result.exit_code == 0, result.output
    assert np.load(out_dir / "walk.npy").shape == (12, 263)
    # One-line errors for the user.
    result = runner.invoke(cli, ["train", "--data", str(data_dir), "--stage", "control", "--steps", "1"])
    assert result.exit_code != 0 and "--init" in result.output
    result = runner.invoke(cli, ["sample", "--checkpoint", str(text_ckpt), "--text", "x", "--frames", "16",
                                 "--audio", str(data_dir / "audio_features" / "clip001.npy"),
                                 "--out", str(tmp_path / "fresh")])
    assert result.exit_code != 0 and "no control branch" in result.output


def test_unreadable_checkpoint_is_a_one_line_error(tmp_path):
    from mcm.checkpoint import read_checkpoint

    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a checkpoint")
    with pytest.raises(motionkit.ParameterError, match="not a readable MCM checkpoint"):
        read_checkpoint(broken)
    torch.save({"format": "something else"}, tmp_path / "other.pt")
    with pytest.raises(motionkit.ParameterError, match="not an MCM checkpoint"):
        read_checkpoint(tmp_path / "other.pt")
    result = CliRunner().invoke(cli, ["sample", "--checkpoint", str(broken), "--text", "hi", "--frames", "8",
                                      "--out", str(tmp_path / "s")])
    assert result.exit_code == 1 and "not a readable MCM checkpoint" in result.output
