"""``study score``: win rates with binomial intervals, sign tests, rater consistency and exclusions.

Per question, over the included raters' first showings of every pair (the
repeats and the attention checks are not counted):

- **win rate** of method ``a``: ``k / n``, ``k`` judgements for ``a`` out of ``n``
  (the MCM paper's table: MCM's win rate against TM2D per aspect);
- its **95 % interval**: ``scipy.stats.binomtest(k, n).proportion_ci`` (Clopper-Pearson
  ``"exact"`` by default, or ``"wilson"``);
- a two-sided **sign test** of "no preference" (``binomtest(k, n, 0.5)``, the
  exact sign test over judgements), and the same test over raters (each rater's
  majority, ties dropped), which does not treat one rater's judgements as
  independent.

Raters: one who picks the frozen motion on any question of an attention-check
trial fails the check and is excluded; **consistency** is the share of the
repeated pairs' questions answered for the same method on both showings
(excluded below ``min_consistency``, if given).  Invalid answers files are an
error, or, with ``skip_invalid``, excluded and counted.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np

from .. import __version__
from ..util import valid_choice
from .answers import AnswersError, read_answers, read_key

__all__ = ["score_study", "CI_METHODS", "win_rate"]

CI_METHODS = ("exact", "wilson")


def win_rate(wins: int, total: int, *, confidence: float = 0.95, method: str = "exact") -> dict:
    """Win rate ``wins / total`` with its binomial interval and the two-sided sign test p-value.

    >>> row = win_rate(15, 20)
    >>> round(row["win_rate"], 2), round(row["ci_low"], 4), round(row["ci_high"], 4), round(row["p_sign"], 4)
    (0.75, 0.509, 0.9134, 0.0414)
    """
    from scipy.stats import binomtest

    if total == 0:
        return {"n": 0, "wins": 0, "win_rate": math.nan, "ci_low": math.nan, "ci_high": math.nan, "p_sign": math.nan}
    test = binomtest(int(wins), int(total), 0.5, alternative="two-sided")
    interval = test.proportion_ci(confidence_level=confidence, method=method)
    return {"n": int(total), "wins": int(wins), "win_rate": wins / total, "ci_low": float(interval.low),
            "ci_high": float(interval.high), "p_sign": float(test.pvalue)}


def _load(key, paths, skip_invalid: bool):
    raters, invalid, seen = [], [], {}
    for path in map(Path, paths):
        try:
            answers = read_answers(path, key)
            if answers.rater in seen:
                raise AnswersError(f"{path}: rater {answers.rater!r} already answered in {seen[answers.rater]}")
        except AnswersError as error:
            if not skip_invalid:
                raise
            invalid.append({"file": str(path), "error": str(error)})
            continue
        seen[answers.rater] = path
        raters.append(answers)
    return raters, invalid


def _rater_row(key, answers, questions, min_consistency) -> dict:
    catch = [t for t in key.trials.values() if t.kind == "catch"]
    failed = [t.trial for t in catch if "frozen" in answers.roles[t.trial].values()]
    agree = [answers.roles[t.trial][q] == answers.roles[t.repeat_of][q]
             for t in key.trials.values() if t.kind == "repeat" for q in questions]
    consistency = float(np.mean(agree)) if agree else math.nan
    sides = [side for trial in answers.sides.values() for side in trial.values()]
    watched = [w for w in answers.watched.values() if w is not None]
    seconds = [s for s in answers.seconds.values() if s is not None]
    reason = ""
    if failed:
        reason = "attention check"
    elif min_consistency is not None and agree and consistency < min_consistency:
        reason = "consistency"
    return {"rater": answers.rater, "file": str(answers.path), "included": not reason, "excluded_for": reason,
            "attention_passed": f"{len(catch) - len(failed)}/{len(catch)}", "consistency": consistency,
            "left_share": sides.count("left") / len(sides), "min_watched": min(watched) if watched else math.nan,
            "median_seconds": float(np.median(seconds)) if seconds else math.nan,
            "follows_plan": answers.follows_plan}


def _question_rows(key, included, questions, labels, confidence, method) -> list:
    pairs = [t.trial for t in key.trials.values() if t.kind == "pair"]
    rows = []
    for question in questions:
        votes = np.array([[r.roles[t][question] == "a" for t in pairs] for r in included], dtype=bool).reshape(-1, len(pairs))
        row = {"question": question, "aspect": labels[question],
               **win_rate(int(votes.sum()), votes.size, confidence=confidence, method=method)}
        per_rater = votes.sum(axis=1) - (~votes).sum(axis=1)  # > 0: the rater prefers a
        raters_a, raters_b = int((per_rater > 0).sum()), int((per_rater < 0).sum())
        by_rater = win_rate(raters_a, raters_a + raters_b, confidence=confidence, method=method)
        row.update({"raters_a": raters_a, "raters_b": raters_b, "raters_tied": int((per_rater == 0).sum()),
                    "p_sign_raters": by_rater["p_sign"]})
        rows.append(row)
    return rows


def _clip_rows(key, included, questions) -> list:
    rows = []
    for trial in (t for t in key.trials.values() if t.kind == "pair"):
        row = {"clip": trial.clip, "trial": trial.trial, "n": len(included)}
        for question in questions:
            wins = sum(r.roles[trial.trial][question] == "a" for r in included)
            row[f"{question}_win_rate"] = wins / len(included) if included else math.nan
        rows.append(row)
    return sorted(rows, key=lambda r: r["clip"])


def score_study(key_path, answers_paths, *, confidence: float = 0.95, ci_method: str = "exact",
                min_consistency: Optional[float] = None, skip_invalid: bool = False) -> dict:
    """Score a study: the result dict of ``study score`` (``summary``, ``per_question``, ``per_rater``,
    ``per_clip``, ``invalid``, ``info``; see the module docstring).

    Parameters
    ----------
    key_path : path
        The study's ``key.json``.
    answers_paths : sequence of path
        One answers file per rater.
    confidence : float
        Level of the intervals, in (0, 1).
    ci_method : {"exact", "wilson"}
        Clopper-Pearson or Wilson score interval.
    min_consistency : float, optional
        Exclude raters whose consistency on the repeated pairs is below this share.
    skip_invalid : bool
        Count invalid answers files as excluded instead of failing.
    """
    from ..exceptions import ParameterError

    valid_choice(ci_method, CI_METHODS, name="ci_method")
    if not (isinstance(confidence, float) and 0 < confidence < 1):
        raise ParameterError(f"confidence must be a number in (0, 1), got {confidence!r}")
    if min_consistency is not None and not 0 <= min_consistency <= 1:
        raise ParameterError(f"min_consistency must be in [0, 1], got {min_consistency!r}")
    key = read_key(key_path)
    raters, invalid = _load(key, answers_paths, skip_invalid)
    questions = [name for name, _ in key.questions]
    labels = dict(key.questions)
    rows = [_rater_row(key, r, questions, min_consistency) for r in raters]
    included = [r for r, row in zip(raters, rows) if row["included"]]
    consistency = [row["consistency"] for row in rows if row["included"] and not math.isnan(row["consistency"])]
    summary = {
        "answers files": len(raters) + len(invalid), "raters included": len(included),
        "excluded: attention check": sum(row["excluded_for"] == "attention check" for row in rows),
        "excluded: consistency": sum(row["excluded_for"] == "consistency" for row in rows),
        "excluded: invalid file": len(invalid),
        "pairs": sum(t.kind == "pair" for t in key.trials.values()),
        "mean consistency (included)": float(np.mean(consistency)) if consistency else math.nan,
    }
    info = {"study_id": key.study_id, "method_a": str(key.names.get("a")), "method_b": str(key.names.get("b")),
            "win_rate": "share of judgements preferring method a (first showings of the pairs, included raters)",
            "interval": f"{confidence:.0%} {'Clopper-Pearson' if ci_method == 'exact' else 'Wilson score'} "
                        "(scipy.stats.binomtest(k, n).proportion_ci)",
            "sign_test": "two-sided exact binomial test of p = 0.5, over judgements and over raters' majorities",
            "exclusion": "chose the frozen motion on an attention check"
                         + (f"; consistency below {min_consistency:g}" if min_consistency is not None else ""),
            "confidence": confidence, "ci_method": ci_method, "motionkit": __version__}
    return {"summary": summary, "per_question": _question_rows(key, included, questions, labels, confidence, ci_method),
            "per_rater": rows, "per_clip": _clip_rows(key, included, questions), "invalid": invalid, "info": info}
