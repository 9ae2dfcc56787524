"""Shared helpers of the study tests: plans without rendering, simulated raters' answers files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from motionkit.study import StudyClip, parse_questions, plan_study, rater_plan
from motionkit.study.make import study_key

QUESTIONS = parse_questions("beat,text,quality")


def planned_key(folder: Path, *, pairs: int = 15, seed: int = 3, repeats: int = 1, catches: int = 1, names=None):
    """A plan of ``pairs`` clips and its key.json (videos are empty placeholder files: no rendering)."""
    clips = [StudyClip(f"clip{i:02d}", Path(f"a/clip{i:02d}.npy"), Path(f"b/clip{i:02d}.npy"), text=f"text {i}")
             for i in range(pairs)]
    plan = plan_study(clips, QUESTIONS, seed=seed, repeats=repeats, catches=catches, show_text=True)
    videos = folder / "videos"
    videos.mkdir(parents=True, exist_ok=True)
    for trial in plan.trials:
        for video in trial.videos:
            (videos / video.name).write_bytes(b"")
    key = study_key(plan, names or {"a": "MCM", "b": "TM2D", "gt": None}, videos)
    path = folder / "key.json"
    path.write_text(json.dumps(key), encoding="utf-8")
    return plan, key, path


def answers_document(key: dict, rater: str, choose) -> dict:
    """What the page would save for ``rater``: the trials in the rater's seeded order, each shown with
    the video the rater's code draws, and ``choose(trial, question, video) -> "left" | "right"``."""
    trials = key["trials"]
    records = []
    for position, (index, pick) in enumerate(rater_plan(key["study_id"], rater, trials), start=1):
        trial = trials[index]
        video = trial["videos"][pick]
        answers = {q["name"]: choose(trial, q["name"], video) for q in key["questions"]}
        records.append({"trial": trial["trial"], "shown_as": position, "video": video["file"], "answers": answers,
                        "watched": 1.0, "seconds_on_trial": 9.5})
    return {"format": "motionkit-study-answers", "version": 1, "study_id": key["study_id"], "rater": rater,
            "started_utc": "2026-01-01T00:00:00Z", "finished_utc": "2026-01-01T00:10:00Z", "trials": records}


def side_of(video: dict, role: str) -> str:
    """The side (``"left"``/``"right"``) on which ``video`` shows ``role``."""
    return "left" if video["left"] == role else "right"


def simulated_rater(key: dict, rater: str, preference: dict, rng: np.random.Generator, *, attentive: bool = True,
                    consistent: bool = True) -> tuple:
    """A rater who prefers method a on question q with probability ``preference[q]``.

    Returns the answers document and the planted choices ``{(trial, question): role}`` of the pairs
    (drawn here, independently of the code under test). Attention checks: the real motion when
    ``attentive``, else the frozen one. Repeats: the same method as the original when ``consistent``.
    """
    planted = {}
    for trial in key["trials"]:
        if trial["kind"] == "pair":
            for q in key["questions"]:
                planted[trial["trial"], q["name"]] = "a" if rng.random() < preference[q["name"]] else "b"

    def choose(trial, question, video):
        if trial["kind"] == "catch":
            return side_of(video, "real" if attentive else "frozen")
        if trial["kind"] == "repeat":
            original = planted[trial["repeat_of"], question]
            return side_of(video, original if consistent else ("b" if original == "a" else "a"))
        return side_of(video, planted[trial["trial"], question])

    return answers_document(key, rater, choose), planted
