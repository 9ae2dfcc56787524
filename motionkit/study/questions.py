"""The questions a study asks: a name (the column of the score) and the wording raters read.

``beat``, ``text`` and ``quality`` are the three aspects of the MCM paper's user
study (beat alignment, text match, motion quality).  Any other question is
``name=wording`` (``name`` matching ``[a-z][a-z0-9_]{0,31}``).  Every question
is a forced choice between the left and the right motion.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..exceptions import ParameterError

__all__ = ["Question", "BUILTIN_QUESTIONS", "parse_questions"]


@dataclass(frozen=True)
class Question:
    """One forced-choice question.

    Attributes
    ----------
    name : str
        Identifier (answers files and score columns).
    label : str
        Short name of the aspect in the score's table (the paper's column).
    text : str
        What the rater reads.
    needs : str
        Input the question needs to make sense (``"music"``, ``"text"`` or ``""``).
    """

    name: str
    label: str
    text: str
    needs: str = ""


BUILTIN_QUESTIONS = {
    "beat": Question("beat", "Beat alignment", "Which dance is better in time with the music?", "music"),
    "text": Question("text", "Text match", "Which motion matches the text better?", "text"),
    "quality": Question("quality", "Motion quality", "Which motion looks more natural and realistic?"),
}
_NAME = re.compile(r"[a-z][a-z0-9_]{0,31}\Z")


def _one(spec: str) -> Question:
    name, sep, wording = spec.partition("=")
    name, wording = name.strip(), wording.strip()
    if not sep:
        if name not in BUILTIN_QUESTIONS:
            raise ParameterError(
                f"unknown question {name!r}: use one of {', '.join(BUILTIN_QUESTIONS)} or NAME=WORDING"
            )
        return BUILTIN_QUESTIONS[name]
    if not _NAME.match(name):
        raise ParameterError(f"question name {name!r}: 1-32 of a-z 0-9 _, starting with a letter")
    if not wording or len(wording) > 500:
        raise ParameterError(f"question {name!r}: the wording must be 1-500 characters")
    builtin = BUILTIN_QUESTIONS.get(name)
    return Question(name, builtin.label if builtin else name, wording, builtin.needs if builtin else "")


def parse_questions(spec: str) -> tuple[Question, ...]:
    """Questions from a comma-separated list (``"beat,text,quality"``, ``"quality,style=Which ...?"``).

    >>> [q.name for q in parse_questions("beat, quality")]
    ['beat', 'quality']
    >>> parse_questions("style=Which dance is more stylish?")[0].text
    'Which dance is more stylish?'
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ParameterError("give at least one question (e.g. beat,text,quality)")
    questions = tuple(_one(part) for part in spec.split(",") if part.strip())
    names = [q.name for q in questions]
    if len(set(names)) != len(names):
        raise ParameterError(f"a question is asked twice: {', '.join(names)}")
    return questions
