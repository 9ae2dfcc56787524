"""``mcm eval beat2`` on a synthetic BEAT2 folder converted by motionkit: the real motion scored as a "model"."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mcm.cli import cli

SPEECH_WAV = Path(__file__).resolve().parents[3] / "tests" / "data" / "speech" / "speech_16k.wav"
CLIPS = (("2_scott_0_1_1", 21, 186), ("2_scott_0_2_2", 22, 175))


@pytest.fixture(scope="module")
def beat2(tmp_path_factory):
    from motionkit.convert.beat2 import beat_conversion
    from motionkit.convert.runner import run_conversion
    from motionkit.synthetic import make_beat2_corpus

    root = tmp_path_factory.mktemp("beat2")
    make_beat2_corpus(root / "beat_english_v2.0.0", CLIPS, SPEECH_WAV)
    # Two clips cannot fill train, val and test: the empty val split is asked for.
    run_conversion(beat_conversion(root / "beat_english_v2.0.0", root / "out"), jobs=1, allow_empty_split=True)
    return root


def test_ground_truth_scores_through_the_speech_protocol(beat2, tmp_path):
    source = beat2 / "beat_english_v2.0.0"
    result = CliRunner().invoke(cli, ["eval", "beat2", "--data", str(beat2 / "out"), "--ground-truth",
                                      "--audio", str(source / "wave16k"), "--semantic", str(source / "sem"),
                                      "--out", str(tmp_path / "eval")])
    assert result.exit_code == 0, result.output
    report = json.loads((tmp_path / "eval" / "eval_beat2.json").read_text())
    assert report["clips"] == [name for name, _, _ in CLIPS] and list(report["metrics"]) == ["bc", "l1div", "srgr"]
    assert 0 < report["metrics"]["bc"]["mean"] < 1 and report["metrics"]["l1div"]["mean"] > 0
    # The real motion, decoded from its 263 features, is within 0.1 m of new_joints at every joint and
    # frame, so SRGR is the frame-weighted mean semantic weight / 0.165 (the reference's scale).
    weights = []
    for name, _, frames in CLIPS:
        labels = np.loadtxt(source / "sem" / f"{name}.txt", usecols=(1, 2, 4), ndmin=2)
        scored = next(row["frames"] for row in report["runs"][0]["per_sequence"] if row["id"] == name)
        times = np.arange(scored) / 30
        first = [next((w for start, end, w in labels if start <= t <= end), 0.0) for t in times]
        weights += first
    assert report["metrics"]["srgr"]["mean"] == pytest.approx(np.mean(weights) / 0.165, rel=1e-9)
    assert any(line.startswith("fgd: needs SMPL-X rotations") for line in report["skipped"])
    assert "20 -> 30 FPS" in report["evaluation_info"]["resampling"]
    assert (tmp_path / "eval" / "rep_00" / "2_scott_0_1_1.npy").is_file()


def test_needs_a_model_or_ground_truth(beat2, tmp_path):
    result = CliRunner().invoke(cli, ["eval", "beat2", "--data", str(beat2 / "out"), "--out", str(tmp_path)])
    assert result.exit_code == 1 and "exactly one of --checkpoint and --ground-truth" in result.output


def test_an_earlier_report_is_kept_and_non_finite_options_are_usage_errors(beat2, tmp_path):
    # The overwrite rule of every motionkit / mcm command: an earlier run's report is not replaced
    # unless asked, and a NaN guidance scale is refused before any work.
    out = tmp_path / "eval"
    out.mkdir()
    (out / "eval_beat2.json").write_text("earlier run")
    result = CliRunner().invoke(cli, ["eval", "beat2", "--data", str(beat2 / "out"), "--ground-truth",
                                      "--out", str(out)])
    assert result.exit_code == 1 and "eval_beat2.json exists (use --overwrite to replace it)" in result.output
    assert (out / "eval_beat2.json").read_text() == "earlier run"
    for option, value in (("--guidance-text", "nan"), ("--steps", "0"), ("--replications", "-1")):
        result = CliRunner().invoke(cli, ["eval", "beat2", "--data", str(beat2 / "out"), "--ground-truth",
                                          "--out", str(tmp_path / "other"), option, value])
        assert result.exit_code == 2 and option in result.output, (option, result.output)
    assert not (tmp_path / "other").exists()
