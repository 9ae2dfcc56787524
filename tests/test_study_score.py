"""``study score``: planted preferences recovered, intervals and tests as closed forms, exclusions,
consistency, hostile answers files, the CLI formats."""

from __future__ import annotations

import csv
import io
import json
import math
import os

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit.study import AnswersError, paper_table, score_study
from motionkit_cli.main import cli

from study_helpers import answers_document, planned_key, side_of, simulated_rater

PLANTED = {"beat": 0.75, "text": 0.6, "quality": 0.35}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """15 pairs, 20 attentive raters with the planted preferences, 3 inattentive, 1 inconsistent."""
    folder = tmp_path_factory.mktemp("study")
    plan, key, key_path = planned_key(folder)
    rng = np.random.default_rng(2024)
    answers_dir = folder / "answers"
    answers_dir.mkdir()
    planted = {}
    raters = [(f"r{i:02d}", True, True) for i in range(20)] + [(f"lazy{i}", False, True) for i in range(3)]
    raters.append(("flip", True, False))
    for rater, attentive, consistent in raters:
        document, choices = simulated_rater(key, rater, PLANTED, rng, attentive=attentive, consistent=consistent)
        if attentive:
            planted[rater] = choices
        (answers_dir / f"{rater}.json").write_text(json.dumps(document), encoding="utf-8")
    return key, key_path, answers_dir, planted


def clopper_pearson(k, n, level=0.95):
    """The exact interval from beta quantiles (independent of binomtest)."""
    from scipy.stats import beta

    alpha = 1 - level
    low = 0.0 if k == 0 else beta.ppf(alpha / 2, k, n - k + 1)
    high = 1.0 if k == n else beta.ppf(1 - alpha / 2, k + 1, n - k)
    return low, high


def two_sided_sign_p(k, n):
    """Exact two-sided sign test at p = 1/2: twice the smaller tail, from binomial coefficients."""
    tail = sum(math.comb(n, i) for i in range(0, min(k, n - k) + 1)) / 2**n
    return min(1.0, 2 * tail)


def test_planted_win_rates_are_recovered_within_their_intervals(study):
    key, key_path, answers_dir, planted = study
    result = score_study(key_path, sorted(answers_dir.glob("*.json")))
    included = {r["rater"] for r in result["per_rater"] if r["included"]}
    # the inconsistent rater passed the attention check: included, consistency 0
    assert included == set(planted) and len(included) == 21
    for row in result["per_question"]:
        q = row["question"]
        wins = sum(choice == "a" for choices in planted.values() for (t, question), choice in choices.items()
                   if question == q)
        n = 21 * 15
        assert (row["wins"], row["n"]) == (wins, n)
        assert row["win_rate"] == pytest.approx(wins / n, abs=1e-12)
        low, high = clopper_pearson(wins, n)
        assert (row["ci_low"], row["ci_high"]) == pytest.approx((low, high), abs=1e-9)
        assert row["ci_low"] < PLANTED[q] < row["ci_high"]
        assert row["p_sign"] == pytest.approx(two_sided_sign_p(wins, n), rel=1e-9)
    beat = result["per_question"][0]
    assert beat["p_sign"] < 1e-6 and beat["raters_a"] > beat["raters_b"]


def test_exclusions_and_consistency_are_counted(study):
    key, key_path, answers_dir, planted = study
    result = score_study(key_path, sorted(answers_dir.glob("*.json")), min_consistency=0.5)
    summary = result["summary"]
    assert summary["answers files"] == 24
    assert summary["excluded: attention check"] == 3 and summary["excluded: consistency"] == 1
    assert summary["raters included"] == 20 and summary["excluded: invalid file"] == 0
    rows = {r["rater"]: r for r in result["per_rater"]}
    assert rows["lazy0"]["excluded_for"] == "attention check" and rows["lazy0"]["attention_passed"] == "0/1"
    assert rows["flip"]["consistency"] == 0.0 and rows["r00"]["consistency"] == 1.0
    assert all(r["follows_plan"] for r in rows.values())
    assert summary["mean consistency (included)"] == 1.0
    assert result["per_question"][0]["n"] == 20 * 15


def test_paper_table_and_formats_from_the_cli(study, tmp_path):
    key, key_path, answers_dir, planted = study
    runner = CliRunner()
    table = runner.invoke(cli, ["study", "score", str(key_path), str(answers_dir)])
    assert table.exit_code == 0, table.output
    result = score_study(key_path, sorted(answers_dir.glob("*.json")))
    assert paper_table(result) in table.output
    assert "| Method (win rate vs TM2D) | Beat alignment | Text match | Motion quality |" in table.output
    assert "EXCLUDED (attention check)" in table.output
    as_json = runner.invoke(cli, ["study", "score", str(key_path), str(answers_dir), "--format", "json"])
    parsed = json.loads(as_json.output)
    assert [r["wins"] for r in parsed["per_question"]] == [r["wins"] for r in result["per_question"]]
    as_csv = runner.invoke(cli, ["study", "score", str(key_path), str(answers_dir), "--format", "csv"])
    rows = list(csv.DictReader(io.StringIO(as_csv.output)))
    assert [int(r["wins"]) for r in rows] == [r["wins"] for r in result["per_question"]]
    assert float(rows[0]["ci_low"]) == pytest.approx(result["per_question"][0]["ci_low"], rel=1e-5)
    report = tmp_path / "score.html"
    made = runner.invoke(cli, ["study", "score", str(key_path), str(answers_dir), "--format", "html", "-o", str(report)])
    assert made.exit_code == 0, made.output
    text = report.read_text()
    assert 'id="paper"' in text and 'id="per-rater"' in text and "data:image/png;base64," in text
    assert "http://" not in text and "https://" not in text
    again = runner.invoke(cli, ["study", "score", str(key_path), str(answers_dir), "--format", "html", "-o", str(report)])
    assert again.exit_code == 1 and "exists" in again.output


def test_wilson_interval_and_confidence_level(study):
    from scipy.stats import norm

    key, key_path, answers_dir, planted = study
    row = score_study(key_path, sorted(answers_dir.glob("*.json")), ci_method="wilson",
                      confidence=0.9)["per_question"][1]
    k, n, z = row["wins"], row["n"], norm.ppf(0.95)
    p = k / n
    centre, half = (p + z * z / (2 * n)) / (1 + z * z / n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((centre - half, centre + half), abs=1e-9)


def write(path, document):
    path.write_text(json.dumps(document) if not isinstance(document, str) else document, encoding="utf-8")
    return path


def hostile_cases(key):
    good = answers_document(key, "ok", lambda trial, q, video: "left")

    def edited(change):
        document = json.loads(json.dumps(good))
        change(document)
        return document

    return {
        "not valid JSON": "{\"format\": ",
        "not UTF-8": None,
        "nested too deeply": "[" * 100000 + "]" * 100000,
        "is not a JSON number": json.dumps(good).replace('"watched": 1.0', '"watched": NaN', 1),
        "not a study answers file": {"format": "something else"},
        "another study": edited(lambda d: d.update(study_id="0123456789ab")),
        "not a rater code": edited(lambda d: d.update(rater="<script>")),
        "every trial is answered exactly once": edited(lambda d: d["trials"].pop()),
        "twice": edited(lambda d: d["trials"].__setitem__(1, d["trials"][0])),
        "is not in the study": edited(lambda d: d["trials"][0].update(trial="t99")),
        "is not one of trial": edited(lambda d: d["trials"][0].update(video="../../etc/passwd")),
        "does not answer": edited(lambda d: d["trials"][0]["answers"].pop("beat")),
        "a question the study does not ask": edited(lambda d: d["trials"][0]["answers"].update(extra="left")),
        "must be 'left' or 'right'": edited(lambda d: d["trials"][0]["answers"].update(beat="both")),
        "wrong type": edited(lambda d: d.update(trials={"t01": 1})),
        "must be a number in [0, 1]": edited(lambda d: d["trials"][0].update(watched=7)),
    }


def test_hostile_answers_files_are_one_line_errors(study, tmp_path):
    key, key_path, _, _ = study
    runner = CliRunner()
    for index, (message, document) in enumerate(hostile_cases(key).items()):
        path = tmp_path / f"bad{index}.json"
        if document is None:
            path.write_bytes(b'{"format": "\xff\xfe"}')
        else:
            write(path, document)
        with pytest.raises(AnswersError, match=message.replace("[", r"\[").replace("]", r"\]")):
            score_study(key_path, [path])
        run = runner.invoke(cli, ["study", "score", str(key_path), str(path)])
        assert run.exit_code == 1 and run.output.startswith("Error: ") and "Traceback" not in run.output, message
        assert len(run.output.strip().splitlines()) == 1, run.output


def test_special_big_and_duplicate_files(study, tmp_path):
    key, key_path, answers_dir, _ = study
    fifo = tmp_path / "answers.fifo"
    os.mkfifo(fifo)
    with pytest.raises(AnswersError, match="not a regular file"):
        score_study(key_path, [fifo])
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (2 << 20))
    with pytest.raises(AnswersError, match="limit"):
        score_study(key_path, [big])
    twice = [answers_dir / "r00.json", write(tmp_path / "copy.json", (answers_dir / "r00.json").read_text())]
    with pytest.raises(AnswersError, match="already answered"):
        score_study(key_path, twice)
    # --skip-invalid: counted and listed, the rest scored
    result = score_study(key_path, [*twice, big, answers_dir / "r01.json"], skip_invalid=True)
    assert result["summary"]["excluded: invalid file"] == 2 and result["summary"]["raters included"] == 2
    assert {row["file"] for row in result["invalid"]} == {str(twice[1]), str(big)}


def test_a_broken_key_is_refused(study, tmp_path):
    key, _, answers_dir, _ = study
    broken = json.loads(json.dumps(key))
    broken["trials"][0]["videos"][0]["left"] = "gt"
    path = write(tmp_path / "key.json", broken)
    with pytest.raises(AnswersError, match="shows"):
        score_study(path, [answers_dir / "r00.json"])
    with pytest.raises(AnswersError, match="not a study key"):
        score_study(write(tmp_path / "other.json", {"format": "x"}), [answers_dir / "r00.json"])


def test_an_order_the_seed_does_not_draw_is_flagged(study, tmp_path):
    key, key_path, _, _ = study
    document = answers_document(key, "sorted", lambda trial, q, video: side_of(video, "a") if trial["kind"] != "catch"
                                else side_of(video, "real"))
    document["trials"].sort(key=lambda r: r["trial"])
    result = score_study(key_path, [write(tmp_path / "sorted.json", document)])
    assert result["per_rater"][0]["follows_plan"] is False
    assert all(row["wins"] == row["n"] == 15 for row in result["per_question"])
