"""``mcm eval t2m`` with a randomly initialised T2M evaluator of the published layout.

The evaluator weights are the user's (``text_mot_match/model/finest.tar``); here
they come from ``tests/t2m_random_checkpoint.py`` (the layout of the real file,
seeded random values), the GloVe table is random vectors for the captions' words.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import mcm
from mcm.eval_t2m import TABLE_COLUMNS, checkpoint_text_sampler, paper_table, run_eval_t2m
from mcm.synthetic import make_folder

REPO_TESTS = Path(__file__).resolve().parents[3] / "tests"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = make_folder(tmp_path_factory.mktemp("t2m") / "synthetic", n_clips=32, n_frames=44, seed=2)
    (root / "test.txt").write_text((root / "all.txt").read_text())
    return root


@pytest.fixture(scope="module")
def evaluator(folder):
    from motionkit.t2m import load_evaluator

    sys.path.insert(0, str(REPO_TESTS))
    try:
        from t2m_random_checkpoint import load_layout, random_checkpoint
    finally:
        sys.path.remove(str(REPO_TESTS))
    return load_evaluator(random_checkpoint(load_layout(), 7), mean=np.load(folder / "Mean.npy"),
                          std=np.load(folder / "Std.npy"))


@pytest.fixture(scope="module")
def word_vectors():
    rng = np.random.default_rng(0)
    words = "sos eos unk a person walks slowly fast with big steps".split()
    return {word: rng.standard_normal(300).astype(np.float32) for word in words}


@pytest.fixture(scope="module")
def loaded(folder, tmp_path_factory):
    config = mcm.load_config("tiny").replace(text_encoder="hashing", hashing_dim=16, latent_dim=32, ff_size=32,
                                             num_layers=1, text_latent_dim=16, text_ff_size=16, ddim_steps=3)
    trainer = mcm.make_trainer(folder, stage="text", config=config, seed=0)
    trainer.step()
    return mcm.load_checkpoint(trainer.save(tmp_path_factory.mktemp("ckpt") / "text.pt"))


def _run(folder, loaded, evaluator, word_vectors, out_path=None):
    return run_eval_t2m(folder, checkpoint_text_sampler(loaded), evaluator, word_vectors, replications=3,
                        seed=4, mm_captions=4, mm_repeats=3, diversity_times=10, mm_times=2, out_path=out_path)


def test_five_metrics_over_replications_with_intervals(folder, loaded, evaluator, word_vectors, tmp_path):
    report = _run(folder, loaded, evaluator, word_vectors, tmp_path / "t2m.json")
    assert set(report["metrics"]) == {key for key, _ in TABLE_COLUMNS}
    for key, value in report["metrics"].items():
        values = np.asarray(value["values"])
        assert len(values) == 3 and np.all(np.isfinite(values)), key
        # The protocol's interval, computed here independently.
        assert value["ci95"] == pytest.approx(1.96 * values.std() / np.sqrt(3))
    for key in ("r_precision_top1", "r_precision_top2", "r_precision_top3"):
        assert all(0.0 <= v <= 1.0 for v in report["metrics"][key]["values"])
    tops = [report["metrics"][f"r_precision_top{k}"]["mean"] for k in (1, 2, 3)]
    assert tops == sorted(tops)
    # Generated motions differ between replications (other seeds), so FID varies.
    assert len(set(report["metrics"]["fid"]["values"])) == 3
    assert json.loads((tmp_path / "t2m.json").read_text())["metrics"] == report["metrics"]
    again = _run(folder, loaded, evaluator, word_vectors)
    assert again["metrics"] == report["metrics"]


def test_paper_table_layout():
    metrics = {"r_precision_top1": {"mean": 0.5021, "ci95": 0.0031}, "fid": {"mean": 0.0534, "ci95": 0.00271}}
    lines = paper_table(metrics).splitlines()
    assert lines[0].startswith("| R-Prec Top-1 ↑ | Top-2 ↑ | Top-3 ↑ | FID ↓ | MM Dist ↓ | Diversity → |")
    assert lines[2] == "| 0.502±0.003 | - | - | 0.053±0.003 | - | - | - |"
