"""evaluate_embeddings: the text-to-motion protocol on an embedding file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.evaluation.t2m import evaluate_embeddings
from motionkit.metrics import diversity, multimodality
from motionkit.report import render


def sampled_diversity(activation, times, generator):
    """text-to-motion utils/metrics.py::calculate_diversity, written out here (not motionkit's function)."""
    first = generator.choice(activation.shape[0], times, replace=False)
    second = generator.choice(activation.shape[0], times, replace=False)
    return np.sqrt(((activation[first] - activation[second]) ** 2).sum(axis=1)).mean()


def sampled_multimodality(activation, times, generator):
    """text-to-motion utils/metrics.py::calculate_multimodality, written out here."""
    first = generator.choice(activation.shape[1], times, replace=False)
    second = generator.choice(activation.shape[1], times, replace=False)
    return np.sqrt(((activation[:, first] - activation[:, second]) ** 2).sum(axis=2)).mean()


@pytest.fixture(scope="module")
def ref(test_data_dir):
    with np.load(test_data_dir / "t2m" / "metrics_reference.npz") as data:
        return {key: data[key] for key in data.files}


@pytest.fixture
def embeddings(rng):
    motion = rng.normal(size=(340, 8))
    return {
        "text": motion + rng.normal(size=motion.shape),
        "motion": motion,
        "gt_motion": rng.normal(size=(200, 8)) + 0.1,
        "mm_motion": rng.normal(size=(12, 30, 8)),
    }


def test_unshuffled_file_matches_reference_values(ref, tmp_path, t2m_r_precision_reference):
    path = tmp_path / "emb.npz"
    np.savez(path, text=ref["text"], motion=ref["motion"], gt_motion=ref["gt_motion"])
    result = evaluate_embeddings(path, metrics=["r_precision", "matching_score", "fid"], shuffle=False)
    summary = result["summary"]
    got = [summary[f"r_precision_top{k}"] for k in (1, 2, 3)]
    np.testing.assert_array_equal(got, t2m_r_precision_reference)
    assert summary["matching_score"] == pytest.approx(float(ref["matching_score_all"]), rel=1e-12)
    assert summary["fid"] == pytest.approx(float(ref["fid_gt_motion"]), rel=1e-9)
    assert result["per_sequence"] == []
    assert result["info"]["pairs_in_full_batches"] == 96 and result["info"]["source"] == str(path)


def test_default_metrics_and_draw_order(embeddings):
    result = evaluate_embeddings(embeddings, seed=4)
    summary = result["summary"]
    assert list(summary) == [
        "r_precision_top1", "r_precision_top2", "r_precision_top3",
        "matching_score", "fid", "diversity", "multimodality",
    ]  # fmt: skip
    # One generator, draws in the documented order: permutation, diversity, MM.
    generator = np.random.default_rng(4)
    generator.permutation(340)
    assert summary["diversity"] == pytest.approx(sampled_diversity(embeddings["motion"], 300, generator), rel=1e-12)
    assert summary["multimodality"] == pytest.approx(
        sampled_multimodality(embeddings["mm_motion"], 10, generator), rel=1e-12)
    assert evaluate_embeddings(embeddings, seed=4) == result  # reproducible


def test_all_pairs_variants(embeddings):
    summary = evaluate_embeddings(embeddings, metrics=("diversity", "multimodality"), diversity_times=None, mm_times=None)["summary"]
    assert summary["diversity"] == pytest.approx(diversity(embeddings["motion"]))
    assert summary["multimodality"] == pytest.approx(multimodality(embeddings["mm_motion"]))


def test_replications_give_mean_and_interval(embeddings):
    result = evaluate_embeddings(embeddings, replications=5, seed=1)
    summary = result["summary"]
    assert summary["matching_score_ci95"] == 0.0 and summary["fid_ci95"] == 0.0  # fixed embeddings
    assert summary["diversity_ci95"] > 0 and summary["r_precision_top1_ci95"] > 0
    # The mean is the mean of five single replications drawn from the same generator.
    generator = np.random.default_rng(1)
    values = []
    for _ in range(5):
        generator.permutation(340)
        values.append(sampled_diversity(embeddings["motion"], 300, generator))
        sampled_multimodality(embeddings["mm_motion"], 10, generator)
    assert summary["diversity"] == pytest.approx(np.mean(values))
    assert summary["diversity_ci95"] == pytest.approx(1.96 * np.std(values) / np.sqrt(5))
    assert result["info"]["replications"] == 5


def test_render_formats(embeddings):
    result = evaluate_embeddings(embeddings, replications=2)
    parsed = json.loads(render(result, "json"))
    assert parsed["summary"]["fid"] == pytest.approx(result["summary"]["fid"])
    assert "r_precision_top3_ci95" in render(result, "table")
    assert render(result, "csv").splitlines()[0] == "metric,value"


def test_multimodality_skipped_without_mm_array(embeddings):
    del embeddings["mm_motion"]
    result = evaluate_embeddings(embeddings)
    assert "multimodality" not in result["summary"]
    assert "no mm_motion" in result["info"]["multimodality"]
    assert evaluate_embeddings(embeddings, metrics="t2m") == result
    with pytest.raises(ParameterError, match="lacks \\['mm_motion'\\]"):
        evaluate_embeddings(embeddings, metrics=["t2m", "multimodality"])


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda e: e.pop("gt_motion"), r"lacks \['gt_motion'\]"),
        (lambda e: e.update(text=e["text"][:-1]), "paired row by row"),
        (lambda e: e.update(gt_motion=e["gt_motion"][:, :5]), "same size D"),
        (lambda e: e.update(motion=e["motion"][..., None]), r"'motion' must have shape \(N, D\)"),
        (lambda e: e.update(mm_motion=e["mm_motion"][0]), r"\(C, R, D\)"),
        (lambda e: e.update(mm_motion=e["mm_motion"][:, :10]), "11 generations per text"),
        (lambda e: e.update(text=e["text"][:20], motion=e["motion"][:20]), "full batch of 32"),
        (lambda e: e.update(text=e["text"][:300], motion=e["motion"][:300]), "N > diversity_times"),
        (lambda e: e["text"].__setitem__((0, 0), np.nan), "NaN"),
    ],
)
def test_bad_inputs_raise_clear_errors(embeddings, change, match):
    change(embeddings)
    with pytest.raises(ParameterError, match=match):
        evaluate_embeddings(embeddings)


def test_bad_files_and_options(tmp_path, embeddings):
    with pytest.raises(ParameterError, match="not found"):
        evaluate_embeddings(tmp_path / "absent.npz")
    np.save(tmp_path / "single.npy", embeddings["motion"])
    with pytest.raises(ParameterError, match="not an .npz"):
        evaluate_embeddings(tmp_path / "single.npy")
    with pytest.raises(ParameterError, match="unknown text-to-motion metric"):
        evaluate_embeddings(embeddings, metrics=["fid_k"])
    with pytest.raises(ParameterError, match="replications"):
        evaluate_embeddings(embeddings, replications=0)
    with pytest.raises(ParameterError, match="diversity_times"):
        evaluate_embeddings(embeddings, diversity_times=0)
    with pytest.raises(ParameterError, match="path to an .npz"):
        evaluate_embeddings(3)


def test_cli_t2m_metric_on_embedding_file(embeddings, tmp_path):
    from click.testing import CliRunner
    from motionkit_cli.main import cli

    del embeddings["mm_motion"]
    path = tmp_path / "emb.npz"
    np.savez(path, **embeddings)
    out = CliRunner().invoke(cli, ["eval", "--metric", "t2m", "--embeddings", str(path), "--format", "json"])
    assert out.exit_code == 0, out.output
    assert json.loads(out.output)["summary"] == pytest.approx(evaluate_embeddings(path)["summary"])
    out = CliRunner().invoke(cli, ["eval", "--metric", "multimodality", "--embeddings", str(path)])
    assert out.exit_code != 0 and "mm_motion" in out.output and "Traceback" not in out.output


def test_t2m_modules_do_not_import_torch():
    import subprocess
    import sys

    code = (
        "import sys, motionkit.metrics, motionkit.evaluation.t2m, motionkit.t2m, motionkit.t2m.text; "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
