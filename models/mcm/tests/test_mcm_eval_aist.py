"""``mcm eval aist`` on the ``motionkit demo`` corpus: tiny model, and a perfect "model"."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import motionkit

import mcm
from mcm.cli import cli

METRICS = ("fid_k", "fid_g", "div_k", "div_g", "bas")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    from motionkit_cli.main import cli as motionkit_cli

    workdir = tmp_path_factory.mktemp("demo")
    result = CliRunner().invoke(motionkit_cli, ["demo", "--workdir", str(workdir), "-n", "4", "-j", "1"])
    assert result.exit_code == 0, result.output
    return {"data": workdir / "out", "music": workdir / "aist" / "music"}


@pytest.fixture(scope="module")
def control_checkpoint(demo, tmp_path_factory):
    config = mcm.load_config("tiny").replace(text_encoder="hashing", max_frames=32, min_frames=24, ddim_steps=4)
    trainer = mcm.make_trainer(demo["data"], stage="text", config=config, seed=0)
    for _ in range(3):
        trainer.step()
    folder = tmp_path_factory.mktemp("ckpt")
    text = trainer.save(folder / "text.pt", data_dir=demo["data"])
    control = mcm.make_trainer(demo["data"], stage="control", init_checkpoint=text, seed=0)
    for _ in range(2):
        control.step()
    return control.save(folder / "control.pt", data_dir=demo["data"])


def _run(args):
    result = CliRunner().invoke(cli, ["eval", "aist", *map(str, args)])
    assert result.exit_code == 0, result.output
    return result


@pytest.mark.slow
def test_tiny_model_scores_finite_and_reproducible(demo, control_checkpoint, tmp_path):
    common = ["--data", demo["data"], "--checkpoint", control_checkpoint, "--music", demo["music"],
              "--replications", "2", "--seed", "5", "--overlap", "8"]
    _run([*common, "--out", tmp_path / "a"])
    _run([*common, "--out", tmp_path / "b"])
    report = json.loads((tmp_path / "a" / "eval_aist.json").read_text())
    again = json.loads((tmp_path / "b" / "eval_aist.json").read_text())
    assert set(report["metrics"]) == set(METRICS)
    for name in METRICS:
        values = report["metrics"][name]
        assert len(values["values"]) == 2 and all(np.isfinite(values["values"]))
        assert np.isfinite(values["ci95"]) and values["mean"] == pytest.approx(np.mean(values["values"]))
        assert values == again["metrics"][name]  # the same seed gives the same numbers
    assert report["seed"] == 5 and [run["seed"] for run in report["runs"]] == [5, 6]
    assert report["motionkit_version"] == motionkit.__version__ and report["mcm_version"] == mcm.__version__
    assert report["config"] == mcm.read_checkpoint(control_checkpoint)["config"] and report["stage"] == "control"
    assert report["splits"] == ["val", "test"] and report["protocol"] == "bailando"
    # Full-length dances, written where the JSON says.
    for run in report["runs"]:
        for clip in run["clips"]:
            motion = np.load(tmp_path / "a" / f"rep_{run['seed'] - 5:02d}" / f"{clip['id']}.npy")
            source = np.load(demo["data"] / "new_joint_vecs" / f"{clip['id']}.npy")
            assert motion.shape == (clip["frames"], 263) and clip["frames"] == len(source) > 32
    # Two replications differ (different seeds).
    assert report["runs"][0]["summary"] != report["runs"][1]["summary"]


def test_perfect_model_scores_zero_fid_through_the_same_command(demo, tmp_path):
    _run(["--data", demo["data"], "--ground-truth", "--bank", "evaluated", "--music", demo["music"],
          "--out", tmp_path / "gt"])
    report = json.loads((tmp_path / "gt" / "eval_aist.json").read_text())
    assert report["metrics"]["fid_k"]["mean"] == pytest.approx(0.0, abs=1e-6)
    assert report["metrics"]["fid_g"]["mean"] == pytest.approx(0.0, abs=1e-6)
    assert report["metrics"]["div_k"]["mean"] > 0 and np.isfinite(report["metrics"]["bas"]["mean"])
    assert report["bank_clips"] == report["clips"]
    # Bailando's bank of every clip: the train clip joins the reference, so FID is no longer 0.
    _run(["--data", demo["data"], "--ground-truth", "--out", tmp_path / "all"])
    everything = json.loads((tmp_path / "all" / "eval_aist.json").read_text())
    assert len(everything["bank_clips"]) > len(everything["clips"]) and everything["bank"] == "all"
    assert everything["metrics"]["fid_k"]["mean"] > 1e-3 and "bas" not in everything["metrics"]
    # The 60-FPS capture bank: the conversion's own error is what remains.
    _run(["--data", demo["data"], "--ground-truth", "--bank", "evaluated", "--reference", "joints60",
          "--out", tmp_path / "j60"])
    raw = json.loads((tmp_path / "j60" / "eval_aist.json").read_text())
    assert raw["metrics"]["fid_k"]["mean"] > 1e-3


def test_needs_a_model_or_ground_truth(demo, tmp_path):
    result = CliRunner().invoke(cli, ["eval", "aist", "--data", str(demo["data"]), "--out", str(tmp_path)])
    assert result.exit_code != 0 and "exactly one of --checkpoint and --ground-truth" in result.output
