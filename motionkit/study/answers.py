"""Reading a study's key and its raters' answers files, trusting nothing in them.

An answers file comes back from a rater's browser, so it is hostile input
(``docs/threat_model.md``): it is read through :func:`motionkit.io.read_regular_file`
(regular files only, at most :data:`MAX_ANSWERS_BYTES`), decoded as strict UTF-8
JSON (no ``NaN`` / ``Infinity``, bounded nesting), and every field is checked
against the key: the format and version, a study id equal to the key's, a rater
code (:data:`motionkit.study.rater_order.RATER_PATTERN`), every trial of the
key answered exactly once, with one of that trial's two videos and ``"left"`` or
``"right"`` for each of the key's questions.  Anything else is an
:class:`AnswersError` naming the file and what is wrong, in one line.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..exceptions import ParameterError
from ..io import read_regular_file
from .plan import KEY_FORMAT
from .rater_order import RATER_PATTERN, rater_plan

__all__ = ["AnswersError", "StudyKey", "KeyTrial", "RaterAnswers", "read_key", "read_answers", "read_json",
           "ANSWERS_FORMAT", "MAX_ANSWERS_BYTES", "MAX_KEY_BYTES"]

ANSWERS_FORMAT = "motionkit-study-answers"
#: Largest answers file read (a study of 1000 trials writes about 200 kB).
MAX_ANSWERS_BYTES = 1 << 20
#: Largest key read.
MAX_KEY_BYTES = 64 << 20
SIDES = ("left", "right")
_ROLES = {"pair": ("a", "b"), "repeat": ("a", "b"), "catch": ("real", "frozen")}


class AnswersError(ParameterError):
    """A key or answers file is unreadable or does not fit the study (the message names the file)."""


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def read_json(path, *, max_bytes: int):
    """The JSON value of a regular file of at most ``max_bytes`` bytes (strict UTF-8, no NaN)."""
    try:
        raw = read_regular_file(path, max_bytes)
    except ParameterError as error:
        raise AnswersError(str(error)) from None
    except OSError as error:
        raise AnswersError(f"{path}: cannot read ({error.strerror or error})") from None
    try:
        return json.loads(raw.decode("utf-8"), parse_constant=_refuse_constant)
    except UnicodeDecodeError as error:
        raise AnswersError(f"{path}: not UTF-8 text ({error.reason} at byte {error.start})") from None
    except RecursionError:
        raise AnswersError(f"{path}: JSON nested too deeply") from None
    except ValueError as error:
        raise AnswersError(f"{path}: not valid JSON ({error})") from None


def _field(mapping, name: str, kinds, where: str):
    if not isinstance(mapping, dict):
        raise AnswersError(f"{where}: expected a JSON object, got {type(mapping).__name__}")
    if name not in mapping:
        raise AnswersError(f"{where}: missing field {name!r}")
    value = mapping[name]
    if not isinstance(value, kinds):
        raise AnswersError(f"{where}: field {name!r} has the wrong type ({type(value).__name__})")
    return value


@dataclass(frozen=True)
class KeyTrial:
    """One trial of the key: its kind, clip, the trial it repeats, and per video file (left, right) roles."""

    trial: str
    kind: str
    clip: str
    repeat_of: Optional[str]
    sides: dict


@dataclass(frozen=True)
class StudyKey:
    """The parts of ``key.json`` that scoring needs."""

    path: Path
    study_id: str
    names: dict
    questions: tuple
    trials: dict
    page_order: tuple


def _key_trial(entry, where: str) -> KeyTrial:
    kind = _field(entry, "kind", str, where)
    if kind not in _ROLES:
        raise AnswersError(f"{where}: unknown trial kind {kind!r}")
    videos = _field(entry, "videos", list, where)
    if len(videos) != 2:
        raise AnswersError(f"{where}: a trial has two videos, got {len(videos)}")
    sides = {}
    for video in videos:
        left, right = _field(video, "left", str, where), _field(video, "right", str, where)
        if {left, right} != set(_ROLES[kind]):
            raise AnswersError(f"{where}: a {kind} video shows {_ROLES[kind]}, got {left!r} and {right!r}")
        sides[_field(video, "file", str, where)] = (left, right)
    if len(sides) != 2:
        raise AnswersError(f"{where}: the two videos of a trial have the same file")
    repeat_of = entry.get("repeat_of") if isinstance(entry, dict) else None
    if kind == "repeat" and not isinstance(repeat_of, str):
        raise AnswersError(f"{where}: a repeat trial names the trial it repeats")
    return KeyTrial(_field(entry, "trial", str, where), kind, _field(entry, "clip", str, where),
                    repeat_of if kind == "repeat" else None, sides)


def read_key(path) -> StudyKey:
    """Read and check a ``key.json`` written by ``study make``."""
    path = Path(path)
    data = read_json(path, max_bytes=MAX_KEY_BYTES)
    where = str(path)
    if not isinstance(data, dict) or data.get("format") != KEY_FORMAT:
        raise AnswersError(f"{where}: not a study key written by motionkit study make")
    if data.get("version") != 1:
        raise AnswersError(f"{where}: key version {data.get('version')!r}; this motionkit reads version 1")
    study_id = _field(data, "study_id", str, where)
    names = _field(data, "methods", dict, where)
    questions = tuple((_field(q, "name", str, where), _field(q, "label", str, where))
                      for q in _field(data, "questions", list, where))
    entries = _field(data, "trials", list, where)
    trials = [_key_trial(entry, f"{where}: trial {i + 1}") for i, entry in enumerate(entries)]
    by_id = {t.trial: t for t in trials}
    if len(by_id) != len(trials) or not trials or not questions:
        raise AnswersError(f"{where}: trial ids must be unique, and there must be trials and questions")
    for trial in trials:
        if trial.kind == "repeat" and (trial.repeat_of not in by_id or by_id[trial.repeat_of].kind != "pair"):
            raise AnswersError(f"{where}: trial {trial.trial} repeats {trial.repeat_of!r}, which is not a pair")
    return StudyKey(path, study_id, {str(k): v for k, v in names.items()}, questions, by_id,
                    tuple(t.trial for t in trials))


@dataclass(frozen=True)
class RaterAnswers:
    """One rater's checked answers, in the key's terms.

    Attributes
    ----------
    rater : str
    path : Path
    roles : dict
        trial id -> {question: role chosen} (``"a"``/``"b"``, or ``"real"``/``"frozen"`` on a catch trial).
    sides : dict
        trial id -> {question: ``"left"`` or ``"right"``} as clicked.
    watched : dict
        trial id -> fraction of the video played (None when the file does not say).
    seconds : dict
        trial id -> seconds spent on the trial's screen (None when the file does not say).
    follows_plan : bool
        The videos shown are the ones the rater's code draws (:func:`rater_plan`).
    """

    rater: str
    path: Path
    roles: dict
    sides: dict
    watched: dict
    seconds: dict
    follows_plan: bool


def _fraction(entry: dict, name: str, where: str, upper: float):
    value = entry.get(name)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= upper:
        raise AnswersError(f"{where}: {name!r} must be a number in [0, {upper:g}], got {value!r}")
    return float(value)


def _answer(entry, key: StudyKey, where: str):
    trial_id = _field(entry, "trial", str, where)
    if trial_id not in key.trials:
        raise AnswersError(f"{where}: trial {trial_id[:40]!r} is not in the study")
    trial = key.trials[trial_id]
    video = _field(entry, "video", str, where)
    if video not in trial.sides:
        raise AnswersError(f"{where}: video {video[:80]!r} is not one of trial {trial_id}'s videos")
    given = _field(entry, "answers", dict, where)
    names = [name for name, _ in key.questions]
    if set(given) != set(names):
        missing = sorted(set(names) - set(given))
        raise AnswersError(f"{where}: trial {trial_id} " + (f"does not answer {missing[0]!r}" if missing else
                           f"answers a question the study does not ask ({sorted(set(given) - set(names))[0][:40]!r})"))
    for name in names:
        if given[name] not in SIDES:
            raise AnswersError(f"{where}: trial {trial_id}, {name!r}: the answer must be 'left' or 'right'")
    roles = {name: trial.sides[video][SIDES.index(given[name])] for name in names}
    return trial_id, video, roles, dict(given), _fraction(entry, "watched", where, 1.0), \
        _fraction(entry, "seconds_on_trial", where, math.inf)


def read_answers(path, key: StudyKey) -> RaterAnswers:
    """Read one rater's answers file and check it against ``key`` (see the module docstring)."""
    path = Path(path)
    data = read_json(path, max_bytes=MAX_ANSWERS_BYTES)
    where = str(path)
    if not isinstance(data, dict) or data.get("format") != ANSWERS_FORMAT:
        raise AnswersError(f"{where}: not a study answers file (format {ANSWERS_FORMAT!r})")
    if data.get("version") != 1:
        raise AnswersError(f"{where}: answers version {data.get('version')!r}; this motionkit reads version 1")
    study_id = _field(data, "study_id", str, where)
    if study_id != key.study_id:
        raise AnswersError(f"{where}: answers for study {study_id[:40]!r}, not {key.study_id!r} (another study?)")
    rater = _field(data, "rater", str, where)
    if not RATER_PATTERN.match(rater):
        raise AnswersError(f"{where}: {rater[:40]!r} is not a rater code (1-64 of A-Z a-z 0-9 _ . -)")
    entries = _field(data, "trials", list, where)
    parsed = [_answer(entry, key, f"{where}: answer {i + 1}") for i, entry in enumerate(entries[: len(key.trials) + 1])]
    ids = [p[0] for p in parsed]
    if len(entries) != len(key.trials) or set(ids) != set(key.trials):
        repeated = sorted({i for i in ids if ids.count(i) > 1})
        detail = f"answers trial {repeated[0]} twice" if repeated else f"answers {len(entries)} of {len(key.trials)} trials"
        raise AnswersError(f"{where}: {detail}; every trial is answered exactly once")
    expected = [(key.page_order[k], pick) for k, pick in rater_plan(key.study_id, rater, key.page_order)]
    shown = [(p[0], list(key.trials[p[0]].sides).index(p[1])) for p in parsed]
    return RaterAnswers(rater, path, {p[0]: p[2] for p in parsed}, {p[0]: p[3] for p in parsed},
                        {p[0]: p[4] for p in parsed}, {p[0]: p[5] for p in parsed}, shown == expected)
