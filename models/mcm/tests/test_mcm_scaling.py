"""Training that scales: DDP (gloo, 2 CPU processes), resume, gradient accumulation, autocast,
the JSON-lines log, and the single-branch ablation of the control stage.

Every run is a handful of steps of a very small model on the synthetic walking folder.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch
from click.testing import CliRunner

import mcm
from mcm.cli import cli
from mcm.model import CONTROL_PREFIXES
from mcm.synthetic import make_folder

SMALL = dict(
    text_encoder="hashing", hashing_dim=16, max_frames=24, min_frames=24,
    latent_dim=32, ff_size=32, num_layers=1, num_heads=2,
    text_latent_dim=16, text_ff_size=16, text_num_layers=1, text_num_heads=2,
    batch_size_text=4, batch_size_control=4, lr=1e-3, feat_bias=1.0, log_every=1, save_every=0,
)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return make_folder(tmp_path_factory.mktemp("scale") / "synthetic", n_clips=6, n_frames=40, seed=1)


@pytest.fixture(scope="module")
def config():
    return mcm.load_config("tiny").replace(name="scale", **SMALL)


def _state(trainer) -> dict:
    return {key: value.detach().clone() for key, value in trainer.model.state_dict().items()}


def _assert_same_weights(a: dict, b: dict, **tolerance) -> None:
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], **tolerance, msg=lambda m, key=key: f"{key}: {m}")


def _ddp_worker(rank: int, world: int, init_file: str, data_dir: str, config_dict: dict, out: str) -> None:
    import torch.distributed as dist

    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=world)
    try:
        trainer = mcm.make_trainer(data_dir, stage="text", config=mcm.MCMConfig.from_dict(config_dict),
                                   seed=0, distributed=True)
        assert trainer.micro_batch == config_dict["batch_size_text"] // world
        for _ in range(2):
            trainer.step()
        if rank == 0:
            torch.save(_state(trainer), out)
        assert trainer.save(out + ".ckpt") is None or rank == 0  # only process 0 writes
    finally:
        dist.destroy_process_group()


@pytest.mark.slow
def test_ddp_two_processes_equal_one_process_on_the_doubled_batch(data_dir, config, tmp_path):
    import torch.multiprocessing as mp

    global_batch = config.replace(batch_size_text=8)  # 2 processes x 4 items
    out = str(tmp_path / "ddp.pt")
    mp.spawn(_ddp_worker, args=(2, str(tmp_path / "init"), str(data_dir), global_batch.to_dict(), out),
             nprocs=2, join=True)
    single = mcm.make_trainer(data_dir, stage="text", config=global_batch, seed=0)
    assert single.micro_batch == 8
    for _ in range(2):
        single.step()
    ddp_state = torch.load(out, weights_only=True)
    _assert_same_weights(ddp_state, _state(single), rtol=1e-5, atol=1e-6)
    # Not trivially equal: the two steps moved the weights.
    fresh = mcm.make_trainer(data_dir, stage="text", config=global_batch, seed=0)
    assert any(not torch.equal(ddp_state[k], v) for k, v in _state(fresh).items())
    assert not (tmp_path / "ddp.pt.ckpt").exists() or (tmp_path / "ddp.pt.ckpt").is_file()


def test_gradient_accumulation_equals_the_whole_batch(data_dir, config):
    whole = mcm.make_trainer(data_dir, stage="text", config=config, seed=0)
    split = mcm.make_trainer(data_dir, stage="text", config=config.replace(grad_accum=2), seed=0)
    assert split.micro_batch == 2
    for _ in range(2):
        assert whole.step() == pytest.approx(split.step(), rel=1e-5)
    _assert_same_weights(_state(whole), _state(split), rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="must be divisible by processes x grad_accum"):
        mcm.make_trainer(data_dir, stage="text", config=config.replace(grad_accum=3), seed=0)


def test_resume_after_n_steps_equals_an_uninterrupted_2n_run(data_dir, config, tmp_path):
    torch.use_deterministic_algorithms(True)
    try:
        first = mcm.train(data_dir, stage="text", out=tmp_path / "a.pt", config=config, steps=3,
                          log_path=tmp_path / "a.jsonl")
        resumed = mcm.train(data_dir, stage="text", out=tmp_path / "b.pt", resume=tmp_path / "a.pt", steps=6,
                            log_path=tmp_path / "a.jsonl")
        straight = mcm.train(data_dir, stage="text", out=tmp_path / "c.pt", config=config, steps=6)
    finally:
        torch.use_deterministic_algorithms(False)
    assert first.trainer.step_count == 3 and resumed.trainer.step_count == 6
    _assert_same_weights(_state(resumed.trainer), _state(straight.trainer), rtol=0, atol=0)
    assert resumed.losses == straight.losses
    # The optimiser moments came back too (a fresh optimiser would give other weights).
    state = mcm.read_checkpoint(tmp_path / "b.pt")["training_state"]
    assert state["step"] == 6 and len(state["optimizer"]["state"]) > 0
    records = [json.loads(line) for line in (tmp_path / "a.jsonl").read_text().splitlines()]
    assert [r["step"] for r in records] == [1, 2, 3, 4, 5, 6]
    assert all({"loss", "lr", "steps_per_s"} <= set(r) for r in records)
    assert [r["loss"] for r in records] == pytest.approx(straight.losses)
    assert all(r["lr"] == config.lr and r["steps_per_s"] > 0 for r in records)


def test_resume_refuses_a_checkpoint_without_training_state(data_dir, config, tmp_path):
    trainer = mcm.make_trainer(data_dir, stage="text", config=config, seed=0)
    trainer.step()
    path = tmp_path / "plain.pt"
    mcm.save_checkpoint(path, trainer.model, stage="text", text_encoder=trainer.text_encoder,
                        mean=trainer.windows.mean, std=trainer.windows.std)
    with pytest.raises(ValueError, match="with a training state"):
        mcm.make_trainer(data_dir, stage="text", resume=path)


def test_bf16_autocast_step_is_close_to_fp32(data_dir, config):
    trainer = mcm.make_trainer(data_dir, stage="text", config=config, seed=0)
    for _ in range(3):  # the zero-initialised output head predicts exactly 0 in any precision
        trainer.step()
    eval_set = trainer.make_eval_set(4, seed=3)
    reference = trainer.eval_loss(eval_set)
    trainer.config = config.replace(precision="bf16")
    low = trainer.eval_loss(eval_set)
    assert low != reference and low == pytest.approx(reference, rel=0.05)
    assert np.isfinite(trainer.step())
    with pytest.raises(ValueError, match="precision must be one of"):
        config.replace(precision="fp8")


@pytest.fixture(scope="module")
def text_checkpoint(data_dir, config, tmp_path_factory):
    trainer = mcm.make_trainer(data_dir, stage="text", config=config, seed=0)
    for _ in range(3):
        trainer.step()
    return trainer.save(tmp_path_factory.mktemp("single") / "text.pt", data_dir=data_dir)


def test_single_branch_trains_the_main_branch_and_has_no_control_branch(data_dir, config, text_checkpoint):
    trainer = mcm.make_trainer(data_dir, stage="control", init_checkpoint=text_checkpoint,
                               config=config.replace(single_branch=True), seed=0)
    model = trainer.model
    assert model.single_branch and not hasattr(model, "control_branch") and not hasattr(model, "zero_proj_layers")
    keys = list(model.state_dict())
    assert not any(k.startswith(("control_branch.", "zero_proj_layers.")) for k in keys)
    trained = {n for n, p in model.named_parameters() if p.requires_grad}
    assert trained == {n for n in keys if n.startswith(("main_branch.", "control_encoder."))}
    before = _state(trainer)
    text_state = mcm.read_checkpoint(text_checkpoint)["state_dict"]
    # It starts as the text model (zero-initialised audio projection output).
    assert all(torch.equal(before[k], text_state[k]) for k in text_state)
    for _ in range(2):
        trainer.step()
    after = _state(trainer)
    main = [k for k in keys if k.startswith("main_branch.")]
    assert any(not torch.equal(after[k], before[k]) for k in main)
    assert any(not torch.equal(after[k], before[k]) for k in keys if k.startswith("control_encoder."))
    frozen = [k for k in keys if not k.startswith(("main_branch.", "control_encoder."))]
    assert frozen and all(torch.equal(after[k], before[k]) for k in frozen)


def test_single_branch_from_the_cli_samples_with_audio(data_dir, text_checkpoint, tmp_path):
    out = tmp_path / "single.pt"
    result = CliRunner().invoke(cli, ["train", "--data", str(data_dir), "--stage", "control", "--init",
                                      str(text_checkpoint), "--single-branch", "--steps", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    payload = mcm.read_checkpoint(out)
    assert payload["config"]["single_branch"] is True and payload["stage"] == "control"
    assert not any(k.startswith(CONTROL_PREFIXES[1:]) for k in payload["state_dict"])
    assert (tmp_path / "single.jsonl").is_file()
    loaded = mcm.load_checkpoint(out)
    audio = np.load(data_dir / "audio_features" / "clip000.npy")
    motion = mcm.generate(loaded, ["a person walks"], frames=30, audio_rows=audio, steps=3, seed=0,
                          guidance_text=2.0, guidance_audio=2.0)
    assert motion.shape == (1, 30, 263) and np.all(np.isfinite(motion))
    result = CliRunner().invoke(cli, ["train", "--data", str(data_dir), "--stage", "text", "--single-branch",
                                      "--steps", "1", "--out", str(tmp_path / "x.pt")])
    assert result.exit_code != 0 and "control-stage option" in result.output


def test_dual_branch_control_is_unchanged_by_the_ablation_switch(data_dir, config, text_checkpoint):
    trainer = mcm.make_trainer(data_dir, stage="control", init_checkpoint=text_checkpoint, config=config, seed=0)
    assert not trainer.model.single_branch and hasattr(trainer.model, "control_branch")
    trained = {n for n, p in trainer.model.named_parameters() if p.requires_grad}
    assert trained and all(n.startswith(CONTROL_PREFIXES) for n in trained)
    assert os.environ.get("WORLD_SIZE", "1") == "1"
