"""A small reader of Praat ``.TextGrid`` files (long and short text formats).

Both formats carry the same sequence of values -- quoted strings, numbers and
the ``<exists>`` flag -- and differ only in the ``key =`` labels and
``item [n]:`` headers of the long format, so the reader tokenises the file,
drops labels and headers, and walks the value stream.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import MotionkitError

__all__ = ["Interval", "Tier", "read_textgrid", "parse_textgrid", "transcript"]

_TOKEN = re.compile(
    r'"(?P<string>(?:[^"]|"")*)"'  # a string; "" is an escaped quote
    r"|(?P<flag><exists>|<absent>)"
    r"|\[[^\]\n]*\]"  # item [1]:  intervals [3]:  (headers, ignored)
    r"|(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
    r"|[A-Za-z_][A-Za-z0-9_?]*"  # labels such as xmin, intervals, size (ignored)
    r"|[=:!]"
    r"|\s+",
)


@dataclass(frozen=True)
class Interval:
    """One labelled interval (seconds)."""

    xmin: float
    xmax: float
    text: str


@dataclass(frozen=True)
class Tier:
    """An interval tier (``IntervalTier``) or point tier (``TextTier``, intervals with xmin == xmax)."""

    name: str
    kind: str
    intervals: tuple


class TextGridError(MotionkitError, ValueError):
    """The file is not a TextGrid this reader understands."""


def _values(text: str) -> list:
    values = []
    position = 0
    for match in _TOKEN.finditer(text):
        if match.start() != position:
            raise TextGridError(f"unexpected text at offset {position}: {text[position:position + 20]!r}")
        position = match.end()
        if match.group("string") is not None:
            values.append(match.group("string").replace('""', '"'))
        elif match.group("number") is not None:
            values.append(float(match.group("number")))
        elif match.group("flag") is not None:
            values.append(match.group("flag"))
    if position != len(text):
        raise TextGridError(f"unexpected text at offset {position}: {text[position:position + 20]!r}")
    return values


def parse_textgrid(text: str) -> list:
    """Tiers of a TextGrid given as text.

    Returns
    -------
    list of Tier
    """
    text = text.lstrip("\ufeff")
    values = _values(text)
    try:
        if values[:2] != ["ooTextFile", "TextGrid"]:
            raise TextGridError("not a TextGrid (expected 'File type = \"ooTextFile\"', 'Object class = \"TextGrid\"')")
        cursor = 4  # file type, object class, xmin, xmax
        if values[cursor] == "<absent>":
            return []
        cursor += 1  # <exists>
        num_tiers = int(values[cursor])
        cursor += 1
        tiers = []
        for _ in range(num_tiers):
            kind, name = values[cursor], values[cursor + 1]
            num_items = int(values[cursor + 4])
            cursor += 5
            items = []
            for _ in range(num_items):
                if kind == "IntervalTier":
                    xmin, xmax, label = values[cursor : cursor + 3]
                    cursor += 3
                else:  # TextTier: a time and a mark
                    xmin, label = values[cursor : cursor + 2]
                    xmax = xmin
                    cursor += 2
                if not isinstance(label, str) or isinstance(xmin, str) or isinstance(xmax, str):
                    raise TextGridError(f"malformed item in tier {name!r}")
                items.append(Interval(float(xmin), float(xmax), label))
            tiers.append(Tier(name=name, kind=kind, intervals=tuple(items)))
        return tiers
    except (IndexError, TypeError, ValueError) as error:
        if isinstance(error, TextGridError):
            raise
        raise TextGridError(f"truncated or malformed TextGrid ({error})") from error


def read_textgrid(path) -> list:
    """Tiers of a ``.TextGrid`` file (UTF-8 or UTF-16 with BOM, as Praat writes)."""
    from ..io import read_text_bytes

    raw = read_text_bytes(path)  # a regular file of at most 64 MiB: a FIFO cannot hang it
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        text = raw.decode("utf-16")
    else:
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
    try:
        return parse_textgrid(text)
    except TextGridError as error:
        raise TextGridError(f"{path}: {error}") from None


#: Interval labels that mark silence or noise rather than words.
SILENCE_LABELS = frozenset({"", "sil", "sp", "spn", "<sil>", "<sp>", "<unk>", "#"})


def transcript(tiers, *, tier_name: str = "words", start: float | None = None, end: float | None = None) -> str:
    """The words of a word tier joined by spaces (silences dropped).

    Parameters
    ----------
    tiers : list of Tier
    tier_name : str
        Tier to read (case-insensitive); the first interval tier when absent.
    start, end : float, optional
        Keep words whose midpoint lies in ``[start, end)`` seconds.
    """
    chosen = next((tier for tier in tiers if tier.name.lower() == tier_name.lower()), None)
    if chosen is None:
        chosen = next((tier for tier in tiers if tier.kind == "IntervalTier"), None)
    if chosen is None:
        raise TextGridError(f"no interval tier (tiers: {[tier.name for tier in tiers]})")
    words = []
    for interval in chosen.intervals:
        label = interval.text.strip()
        if label.lower() in SILENCE_LABELS:
            continue
        middle = 0.5 * (interval.xmin + interval.xmax)
        if (start is not None and middle < start) or (end is not None and middle >= end):
            continue
        words.append(label)
    return " ".join(words)
