"""HumanML3D caption files: ``texts/{id}.txt``, one caption per line.

A line is ``caption#tok/POS tok/POS ...#start#end``: the free text, its
space-separated ``word/POS`` tokens, and the span in seconds that the caption
describes (``0.0#0.0`` means the whole clip).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..exceptions import ParameterError

#: Largest caption file read (a HumanML3D caption file is under 2 kB).
MAX_CAPTION_BYTES = 1 << 20


@dataclass(frozen=True)
class Caption:
    """One caption of a clip.

    Attributes
    ----------
    text : str
        The free-text caption (may be empty for clips without text).
    tokens : tuple of str
        ``word/POS`` tokens as written in the file (empty when absent).
    start_s, end_s : float
        Span of the clip the caption describes, in seconds.  Both are 0.0 when
        the caption describes the whole clip.
    """

    text: str
    tokens: tuple = field(default_factory=tuple)
    start_s: float = 0.0
    end_s: float = 0.0

    @property
    def whole_clip(self) -> bool:
        """True when the caption describes the whole clip (span ``0#0``)."""
        return self.start_s == 0.0 and self.end_s == 0.0

    def frame_span(self, n_frames: int, *, fps: float = 20.0) -> tuple[int, int]:
        """Frames ``[begin, end)`` of an ``n_frames`` clip that the caption describes.

        Follows text-to-motion's ``motion[int(start*fps):int(end*fps)]``,
        clipped to the clip.
        """
        if self.whole_clip:
            return 0, int(n_frames)
        begin = min(max(int(self.start_s * fps), 0), int(n_frames))
        end = min(max(int(self.end_s * fps), begin), int(n_frames))
        return begin, end


def parse_caption_line(line: str, *, source: str = "caption line") -> Caption:
    """Parse one HumanML3D caption line.

    Parameters
    ----------
    line : str
        ``caption#tok/POS tok/POS#start#end``.  A line with only the caption
        (no ``#``) is accepted as a whole-clip caption without tokens.
    source : str
        Where the line comes from, for error messages.

    Returns
    -------
    Caption

    Raises
    ------
    motionkit.ParameterError
        When the span fields are not numbers, or the line has 2-3 fields.
    """
    stripped = line.strip()
    parts = stripped.split("#")
    if len(parts) == 1:
        return Caption(text=parts[0].strip())
    if len(parts) != 4:
        raise ParameterError(
            f"{source}: expected 'caption#tok/POS ...#start#end' (4 '#'-separated fields), "
            f"got {len(parts)} fields in {stripped!r}"
        )
    text, token_field, start_field, end_field = parts
    try:
        start_s = float(start_field) if start_field.strip() else 0.0
        end_s = float(end_field) if end_field.strip() else 0.0
    except ValueError:
        raise ParameterError(
            f"{source}: the span fields must be seconds, got {start_field!r} and {end_field!r}"
        ) from None
    # HumanML3D writes NaN spans for a few captions; text-to-motion treats them as whole-clip.
    if math.isnan(start_s) or math.isnan(end_s):
        start_s = end_s = 0.0
    if end_s < start_s:
        raise ParameterError(f"{source}: span end {end_s} s is before its start {start_s} s")
    return Caption(
        text=text.strip(),
        tokens=tuple(token_field.split()),
        start_s=start_s,
        end_s=end_s,
    )


def read_captions(path) -> list[Caption]:
    """Read every non-empty line of a ``texts/{id}.txt`` file.

    Parameters
    ----------
    path : str or pathlib.Path
        The caption file.

    Returns
    -------
    list of Caption
        In file order; blank lines are skipped.

    Raises
    ------
    motionkit.ParameterError
        A line that does not parse, or a file that is not a regular UTF-8 text
        file of at most 1 MiB (:func:`motionkit.io.read_text_file`).
    OSError
        The file cannot be opened.
    """
    from ..io import read_text_file

    path = Path(path)
    text = read_text_file(path, max_bytes=MAX_CAPTION_BYTES)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")  # what open() in text mode splits
    return [parse_caption_line(line, source=f"{path}:{number}")
            for number, line in enumerate(lines, start=1) if line.strip()]
