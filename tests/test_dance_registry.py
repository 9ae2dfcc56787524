"""The dance-metric registry: CLI choices, docs table and evaluate_dance all follow it."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.evaluation import dance, dance_metrics
from motionkit.evaluation.dance_metrics import DANCE_METRICS, DanceMetric, metric_table

DOCS = Path(__file__).resolve().parents[1] / "docs" / "dance_metrics.md"


def test_docs_table_is_the_registry_table():
    text = DOCS.read_text(encoding="utf-8")
    table = re.search(r"<!-- registry table -->\n(.*?)\n<!-- /registry table -->", text, re.S).group(1)
    assert table == metric_table()


def test_cli_choices_come_from_the_registry():
    from motionkit_cli import eval_cmd

    assert eval_cmd.DANCE_CHOICES == (*DANCE_METRICS, "all")


def test_a_named_metric_without_its_input_names_the_option(tmp_path):
    (tmp_path / "p").mkdir()
    np.save(tmp_path / "p" / "a.npy", np.zeros((10, 22, 3)))
    with pytest.raises(ParameterError, match=r"bas: no music folder \(--music\); it needs --music"):
        dance.evaluate_dance(tmp_path / "p", metrics=["bas"], fps=60)


def test_a_new_metric_is_one_registry_row(tmp_path, monkeypatch):
    """Registering a sequence metric makes evaluate_dance compute it; nothing else changes."""
    rng = np.random.default_rng(0)
    pred = tmp_path / "pred"
    pred.mkdir()
    clips = {f"c{i}": rng.normal(0, 0.1, (30, 22, 3)) + np.array([0, 1, 0]) for i in range(3)}
    for name, joints in clips.items():
        np.save(pred / f"{name}.npy", joints)
    extra = DanceMetric("mean_height", "sequence", False, False, "mean root height", "none (test)",
                        lambda joints, beats, protocol: float(joints[:, 0, 1].mean()))
    monkeypatch.setitem(dance_metrics.DANCE_METRICS, "mean_height", extra)
    result = dance.evaluate_dance(pred, metrics=["mean_height", "pfc"], fps=60)
    heights = [float(clips[f"c{i}"][:, 0, 1].mean()) for i in range(3)]  # 60 FPS in: no resampling
    assert [row["mean_height"] for row in result["per_sequence"]] == pytest.approx(heights, rel=1e-12)
    assert result["summary"]["mean_height"] == pytest.approx(np.mean(heights), rel=1e-12)
    assert "pfc" in result["summary"]
