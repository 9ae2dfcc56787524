"""What each rater sees: the trial order and the side of each pair, seeded by the rater's code.

The study page draws them in JavaScript when a rater types their code; this
module is the same recipe in Python, so ``study score`` (and a test, against
the page running in a real browser) can say what every rater was shown:

- seed: 32-bit FNV-1a of ``study_id + "\\n" + rater`` (ASCII; a rater code is
  ``[A-Za-z0-9_.-]{1,64}``, see :data:`RATER_PATTERN`);
- generator: mulberry32 (32-bit state, floats in [0, 1) with 32 random bits);
- order: Fisher-Yates shuffle of the page's trial list (``j = floor(u (i + 1))``
  for ``i = n - 1 .. 1``);
- then one draw per trial, in the page's list order: ``u < 0.5`` shows the
  trial's first video, else its second.

Which of a trial's two videos has which method on the left is only in the key
(the page lists them in a random order chosen when the study is made), so
knowing the seed tells a rater nothing about the methods.
"""

from __future__ import annotations

import re

from ..exceptions import ParameterError

__all__ = ["RATER_PATTERN", "fnv1a_32", "mulberry32", "rater_plan", "valid_rater"]

#: A rater code: what the page accepts and what an answers file may carry.
RATER_PATTERN = re.compile(r"[A-Za-z0-9_.-]{1,64}\Z")
_MASK = 0xFFFFFFFF


def valid_rater(code) -> str:
    """``code`` if it is a rater code (1-64 of ``A-Z a-z 0-9 _ . -``), else :class:`ParameterError`."""
    if not isinstance(code, str) or not RATER_PATTERN.match(code):
        raise ParameterError(f"a rater code is 1-64 of the characters A-Z a-z 0-9 _ . -, got {code!r}")
    return code


def fnv1a_32(text: str) -> int:
    """32-bit FNV-1a hash of an ASCII string.

    >>> hex(fnv1a_32("a"))
    '0xe40c292c'
    """
    value = 0x811C9DC5
    for byte in text.encode("ascii"):
        value = ((value ^ byte) * 0x01000193) & _MASK
    return value


def _imul(a: int, b: int) -> int:
    """JavaScript's ``Math.imul``: the low 32 bits of the product (kept unsigned here)."""
    return (a * b) & _MASK


def mulberry32(seed: int):
    """A mulberry32 generator: a function returning floats in [0, 1), like the page's ``rng()``.

    >>> draw = mulberry32(1)
    >>> [round(draw(), 6) for _ in range(3)]
    [0.627074, 0.002736, 0.527447]
    """
    state = seed & _MASK

    def draw() -> float:
        nonlocal state
        state = (state + 0x6D2B79F5) & _MASK
        t = _imul(state ^ (state >> 15), 1 | state)
        t = ((t + _imul(t ^ (t >> 7), 61 | t)) & _MASK) ^ t
        return ((t ^ (t >> 14)) & _MASK) / 4294967296.0

    return draw


def rater_plan(study_id: str, rater: str, video_lists) -> list[tuple[int, int]]:
    """The trials as a rater sees them: ``[(index in the page's list, video 0 or 1), ...]`` in order.

    Parameters
    ----------
    study_id : str
        The study's id (ASCII).
    rater : str
        The rater's code (:func:`valid_rater`).
    video_lists : sequence
        One entry per trial of the page, in the page's order (only the count is used).
    """
    draw = mulberry32(fnv1a_32(f"{study_id}\n{valid_rater(rater)}"))
    count = len(video_lists)
    order = list(range(count))
    for i in range(count - 1, 0, -1):
        j = int(draw() * (i + 1))
        order[i], order[j] = order[j], order[i]
    picks = [0 if draw() < 0.5 else 1 for _ in range(count)]
    return [(k, picks[k]) for k in order]
