"""The design of a blinded study: which clips are compared, the trials, the video names, the key.

Everything random here comes from one ``numpy.random.default_rng(seed)``, drawn
in an order that depends only on the clip ids and the options, never on which
method is ``a`` and which is ``b``: making the study again with the two
methods swapped and the same seed gives the same page (the same trial list,
texts and video names), and only the key says the other method is on the left.

Trials
------
- ``pair``: clip ``c`` of method ``a`` beside clip ``c`` of method ``b``; two
  videos, one with ``a`` on the left and one with ``b`` on the left (listed in
  a random order; the page shows each rater one of them).
- ``repeat``: a pair shown a second time (copies of its two videos under new
  names, so the page does not tell which trial repeats which); a rater's
  answers on the two showings measure their consistency.
- ``catch``: a real motion beside the same motion frozen on its first pose
  (the ground truth when ``--gt`` is given, else the clip of a method chosen at
  random); every question has an obvious answer, the moving one.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from ..exceptions import ParameterError
from .questions import Question

__all__ = ["StudyClip", "StudyVideo", "StudyTrial", "StudyPlan", "plan_study", "KEY_FORMAT", "PAGE_FORMAT"]

KEY_FORMAT = "motionkit-study-key"
PAGE_FORMAT = "motionkit-study-page"
VIDEO_FOLDER = "videos"


@dataclass(frozen=True)
class StudyClip:
    """One clip id present in both methods (``gt``: the ground truth file, if any)."""

    clip: str
    a: Path
    b: Path
    gt: Optional[Path] = None
    music: Optional[Path] = None
    text: str = ""


@dataclass(frozen=True)
class StudyVideo:
    """One video file: what is drawn on each side (``"a"``, ``"b"``, ``"real"`` or ``"frozen"``).

    ``copy_of``: the name of the video whose bytes this one repeats (a repeated pair), else None.
    """

    name: str
    left: str
    right: str
    copy_of: Optional[str] = None

    @property
    def file(self) -> str:
        """Path of the video relative to the page (``videos/NAME.mp4``)."""
        return f"{VIDEO_FOLDER}/{self.name}"


@dataclass(frozen=True)
class StudyTrial:
    """One screen of the page: a clip, its two alternative videos (mirror sides), the kind."""

    trial: str
    kind: str
    clip: str
    text: str
    videos: tuple
    repeat_of: Optional[str] = None
    real: Optional[str] = None


@dataclass(frozen=True)
class StudyPlan:
    """Everything ``study make`` decides before rendering."""

    study_id: str
    seed: int
    questions: tuple
    clips: dict
    trials: tuple
    options: dict = field(default_factory=dict)

    def page_trials(self) -> list:
        """The trials as the page lists them: id, text, two video paths (no method, no kind)."""
        return [{"trial": t.trial, "text": t.text, "videos": [v.file for v in t.videos]} for t in self.trials]


def _video_names(rng: np.random.Generator, count: int) -> list:
    names: list = []
    while len(names) < count:  # 40 random bits each; a repeat is drawn again
        name = f"{int(rng.integers(0, 2**40)):010x}.mp4"
        if name not in names:
            names.append(name)
    return names


def _study_id(seed: int, clips, questions, counts: tuple, show_text: bool) -> str:
    """12 hex digits from what the page shows and the seed (not from which method is which)."""
    described = {"seed": seed, "clips": [[c.clip, c.text] for c in clips], "counts": list(counts),
                 "questions": [[q.name, q.text] for q in questions], "show_text": show_text}
    return hashlib.sha256(json.dumps(described, sort_keys=True).encode("utf-8")).hexdigest()[:12]


def _pair_videos(names, rng, copy_of=None) -> tuple:
    straight = StudyVideo(names[0], "a", "b", copy_of[0] if copy_of else None)
    swapped = StudyVideo(names[1], "b", "a", copy_of[1] if copy_of else None)
    return (straight, swapped) if rng.random() < 0.5 else (swapped, straight)


def _catch_sources(clips, catches: int, rng, has_gt: bool) -> list:
    eligible = [c for c in clips if c.gt is not None] if has_gt else list(clips)
    if catches > len(eligible):
        where = " with a ground-truth file" if has_gt else ""
        raise ParameterError(f"{catches} attention-check pairs need {catches} clips{where}; found {len(eligible)}")
    chosen = [eligible[i] for i in sorted(rng.choice(len(eligible), catches, replace=False))]
    return [(c, "gt" if has_gt else ("a" if rng.random() < 0.5 else "b")) for c in chosen]


def _draft_trials(clips, repeats: int, catches: int, rng, has_gt: bool) -> list:
    """(kind, clip, real source, index of the repeated pair) per trial, in the order of drawing."""
    if repeats > len(clips):
        raise ParameterError(f"{repeats} repeated pairs need {repeats} clips; found {len(clips)}")
    drafts = [("pair", c, None, None) for c in clips]
    repeated = sorted(rng.choice(len(clips), repeats, replace=False)) if repeats else []
    drafts += [("repeat", clips[i], None, i) for i in repeated]
    drafts += [("catch", c, real, None) for c, real in _catch_sources(clips, catches, rng, has_gt)]
    return drafts


def plan_study(clips, questions, *, seed: int, repeats: int = 1, catches: int = 1, show_text: bool = False,
               options: Optional[dict] = None) -> StudyPlan:
    """Decide the trials, their page order, the video names and the sides of a study.

    Parameters
    ----------
    clips : sequence of StudyClip
        The compared clips (sorted by id here).
    questions : sequence of Question
        Asked on every trial.
    seed : int
        Seed of every draw (recorded in the key).
    repeats, catches : int
        Pairs shown twice; attention-check trials (real against frozen motion).
    show_text : bool
        Whether the page shows each clip's text.

    Returns
    -------
    StudyPlan
    """
    clips = sorted(clips, key=lambda c: c.clip)
    if not clips:
        raise ParameterError("no clip to compare")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise ParameterError(f"seed must be an integer in [0, 2**63), got {seed!r}")
    questions = tuple(questions)
    if not questions or not all(isinstance(q, Question) for q in questions):
        raise ParameterError("questions must be a non-empty sequence of Question")
    rng = np.random.default_rng(int(seed))
    drafts = _draft_trials(clips, repeats, catches, rng, any(c.gt is not None for c in clips))
    order = rng.permutation(len(drafts))
    names = iter(_video_names(rng, 2 * len(drafts)))
    ids = {int(d): f"t{rank + 1:02d}" for rank, d in enumerate(order)}
    videos: dict = {}
    for index, (kind, clip, real, original) in enumerate(drafts):
        pair = (next(names), next(names))
        if kind == "catch":
            first, second = StudyVideo(pair[0], "real", "frozen"), StudyVideo(pair[1], "frozen", "real")
            videos[index] = (first, second) if rng.random() < 0.5 else (second, first)
        elif kind == "repeat":
            source = {v.left: v.name for v in videos[original]}
            videos[index] = _pair_videos(pair, rng, copy_of=(source["a"], source["b"]))
        else:
            videos[index] = _pair_videos(pair, rng)
    trials = tuple(
        StudyTrial(ids[int(d)], drafts[d][0], drafts[d][1].clip, drafts[d][1].text if show_text else "",
                   videos[int(d)], ids[drafts[d][3]] if drafts[d][3] is not None else None, drafts[d][2])
        for d in order
    )
    study_id = _study_id(int(seed), clips, questions, (repeats, catches), show_text)
    return StudyPlan(study_id, int(seed), questions, {c.clip: c for c in clips}, trials, dict(options or {}))
