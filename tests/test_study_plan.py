"""The study's design: questions, trials, seeded sides and orders, and a page blind to the methods."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from motionkit import ParameterError
from motionkit.study import StudyClip, parse_questions, plan_study, rater_plan
from motionkit.study.page import study_page
from motionkit.study.rater_order import fnv1a_32, mulberry32

from study_helpers import QUESTIONS


def clips(count=6, gt=False):
    return [StudyClip(f"clipid{i}", Path(f"methodalpha/c{i}.npy"), Path(f"methodbeta/c{i}.npy"),
                      Path(f"truth/c{i}.npy") if gt else None, text=f"a person dances {i}") for i in range(count)]


def test_import_is_light():
    # the CLI group imports it for every command: no matplotlib, scipy or pandas until they are used
    code = "import sys, motionkit.study; print([m for m in ('matplotlib', 'scipy', 'pandas') if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_questions_builtin_custom_and_refused():
    assert [q.label for q in parse_questions("beat,text,quality")] == ["Beat alignment", "Text match", "Motion quality"]
    custom = parse_questions("quality, style=Which dance has more style?")
    assert custom[1].name == "style" and custom[1].text == "Which dance has more style?"
    for bad in ("", "speed", "beat,beat", "Bad Name=x", "ok="):
        with pytest.raises(ParameterError):
            parse_questions(bad)


def test_trials_kinds_names_and_copies():
    plan = plan_study(clips(6), QUESTIONS, seed=11, repeats=2, catches=1, show_text=True)
    kinds = [t.kind for t in plan.trials]
    assert sorted(kinds) == ["catch"] + ["pair"] * 6 + ["repeat"] * 2
    assert [t.trial for t in plan.trials] == [f"t{i:02d}" for i in range(1, 10)]
    names = [v.name for t in plan.trials for v in t.videos]
    assert len(set(names)) == len(names) == 18
    by_id = {t.trial: t for t in plan.trials}
    for trial in plan.trials:
        sides = {(v.left, v.right) for v in trial.videos}
        if trial.kind == "catch":
            assert sides == {("real", "frozen"), ("frozen", "real")} and trial.real in ("a", "b")
        else:
            assert sides == {("a", "b"), ("b", "a")}
        if trial.kind == "repeat":
            original = by_id[trial.repeat_of]
            assert original.kind == "pair" and original.clip == trial.clip
            # the copies show what their originals show, under other names
            originals = {v.name: (v.left, v.right) for v in original.videos}
            assert {v.copy_of: (v.left, v.right) for v in trial.videos} == originals
    # with a ground truth, the attention check shows it
    with_gt = plan_study(clips(6, gt=True), QUESTIONS, seed=11, catches=2)
    assert [t.real for t in with_gt.trials if t.kind == "catch"] == ["gt", "gt"]


def test_sides_and_page_order_are_random_not_fixed():
    plan = plan_study(clips(40), QUESTIONS, seed=5, repeats=0, catches=0)
    first_is_a = [t.videos[0].left == "a" for t in plan.trials]
    assert 10 < sum(first_is_a) < 30  # neither always first nor always second
    assert [t.clip for t in plan.trials] != sorted(t.clip for t in plan.trials)


def test_seed_reproduces_and_changes_the_plan():
    one = plan_study(clips(), QUESTIONS, seed=1)
    assert plan_study(clips(), QUESTIONS, seed=1) == one
    other = plan_study(clips(), QUESTIONS, seed=2)
    assert other.study_id != one.study_id and other.page_trials() != one.page_trials()


def test_page_is_the_same_when_the_methods_are_swapped():
    # Blinding by construction: the page depends on the seed, the clips and the texts, not on
    # which method is a; swapping the folders only swaps the roles in the key.
    plan = plan_study(clips(), QUESTIONS, seed=9, show_text=True)
    swapped_clips = [replace(c, a=c.b, b=c.a) for c in clips()]
    swapped = plan_study(swapped_clips, QUESTIONS, seed=9, show_text=True)
    assert study_page(plan) == study_page(swapped)
    assert plan.study_id == swapped.study_id
    page = study_page(plan)
    for secret in ("methodalpha", "methodbeta", "truth", "clipid", '"kind"', '"pair"', '"repeat"', '"left"'):
        assert secret not in page


def test_page_escapes_texts():
    evil = [replace(c, text="</script><img src=x onerror=alert(1)>") for c in clips(2)]
    page = study_page(plan_study(evil, QUESTIONS, seed=1, show_text=True, repeats=0, catches=0))
    assert "</script><img" not in page and "<img src=x" not in page


def test_refusals():
    with pytest.raises(ParameterError, match="no clip"):
        plan_study([], QUESTIONS, seed=1)
    with pytest.raises(ParameterError, match="repeated"):
        plan_study(clips(2), QUESTIONS, seed=1, repeats=3)
    with pytest.raises(ParameterError, match="attention"):
        plan_study(clips(2), QUESTIONS, seed=1, catches=3)
    with pytest.raises(ParameterError, match="seed"):
        plan_study(clips(2), QUESTIONS, seed=-1)


def test_rater_order_generator_matches_javascript_values():
    # Values printed by Node.js running the page's own fnv1a / mulberry32 functions.
    assert fnv1a_32("a") == 0xE40C292C
    draw = mulberry32(0xDEADBEEF)
    values = [draw() for _ in range(1000)]
    assert values[0] == 0.9413696140982211 and values[999] == 0.8495431183837354
    assert sum(values) == pytest.approx(503.3842775190715, abs=1e-12)


def test_rater_plan_is_a_seeded_permutation():
    trials = list(range(12))
    plan = rater_plan("abc123", "rater-1", trials)
    assert sorted(k for k, _ in plan) == trials and {p for _, p in plan} == {0, 1}
    assert rater_plan("abc123", "rater-1", trials) == plan
    assert rater_plan("abc123", "rater-2", trials) != plan
    with pytest.raises(ParameterError, match="rater code"):
        rater_plan("abc123", "no spaces", trials)
