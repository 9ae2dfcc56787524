"""Training slices: the clips every model repository's loader keeps.

Every text loader of the HumanML3D family drops clips of 200 feature rows or
more (``if len(motion) < min_motion_len or len(motion) >= 200: continue`` in
T2M-GPT, momask-codes, motion-diffusion-model and text-to-motion), and the VQ
loaders of T2M-GPT / momask drop clips shorter than their 64-frame window.  A
whole AIST++ dance (7-48 s) or BEAT2 speech (minutes) is therefore never
seen.  A converter writes, next to each whole sequence ``{id}``, slices
``{id}_slice{k}`` of ``window_s`` seconds every ``stride_s`` seconds, each
converted like a clip of its own (the 263 features of the cut 20-FPS joints:
it starts at the origin facing +z, as every HumanML3D clip does), with the
audio rows of the same frames and the captions of the same span.

The split lists ``train.txt`` / ``val.txt`` / ``test.txt`` then list slices
(what the model repositories read) and ``full_{split}.txt`` the whole
sequences (what ``motionkit eval`` and ``mcm eval aist`` score).

Presets (:data:`SLICE_PRESETS`):

- ``default``: 10-s windows every 5 s, plus one window ending at the last frame
  (no frame is left out); 200 joint frames = 199 feature rows at 20 FPS;
- ``mcm``: MCM's ``aist/crop_into_pieces.py`` -- 10-s windows every 1 s, the
  tail that does not fill a window dropped;
- ``none``: no slices (the split lists list whole sequences, as before).

In every preset a sequence shorter than the window is one slice of its whole
length (MCM: ``_slice0``), and a slice must have at least
:data:`MIN_SLICE_ROWS` feature rows (the VQ window).

>>> slice_ranges(240, 12.0, SLICE_PRESETS["default"])
[(0, 200), (40, 240)]
>>> slice_ranges(240, 12.0, SLICE_PRESETS["mcm"])
[(0, 200), (20, 220), (40, 240)]
>>> slice_ranges(150, 7.5, SLICE_PRESETS["default"])
[(0, 150)]
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

from ..exceptions import ParameterError
from ..folder_layout import HML_FPS

__all__ = ["SliceSpec", "SLICE_PRESETS", "MIN_SLICE_ROWS", "MAX_SLICE_ROWS", "slice_ranges", "slice_name",
           "slice_spec"]

#: Fewest feature rows of a slice: the 64-frame window of T2M-GPT's and momask's VQ loaders
#: (their text loaders keep 40 and more).
MIN_SLICE_ROWS = 64
#: Every text loader drops ``len(motion) >= 200``.
MAX_SLICE_ROWS = 199


@dataclass(frozen=True)
class SliceSpec:
    """How a whole sequence is cut into training slices.

    Attributes
    ----------
    window_s : float
        Slice length in seconds (joint frames = ``window_s * 20``; feature rows one fewer).
    stride_s : float
        Seconds between slice starts.
    tail : {"end", "drop"}
        ``end``: one more window ending at the last frame when the regular ones
        do not reach it; ``drop``: leave that tail out (MCM).
    name : str
        Preset name recorded in the manifest.
    """

    window_s: float = 10.0
    stride_s: float = 5.0
    tail: Literal["end", "drop"] = "end"
    name: str = "default"

    def __post_init__(self):
        width = self.window_s * HML_FPS
        if not (math.isfinite(width) and MIN_SLICE_ROWS + 1 <= round(width) <= MAX_SLICE_ROWS + 1):
            raise ParameterError(
                f"the slice window must be {(MIN_SLICE_ROWS + 1) / HML_FPS:g} to {(MAX_SLICE_ROWS + 1) / HML_FPS:g} s "
                f"({MIN_SLICE_ROWS}-{MAX_SLICE_ROWS} feature rows at 20 FPS, what every loader keeps), "
                f"got {self.window_s!r}")
        if not (math.isfinite(self.stride_s) and round(self.stride_s * HML_FPS) >= 1):
            raise ParameterError(f"the slice stride must be at least {1 / HML_FPS:g} s, got {self.stride_s!r}")
        if self.tail not in ("end", "drop"):
            raise ParameterError(f"slice tail must be 'end' or 'drop', got {self.tail!r}")

    def manifest(self) -> dict:
        return {**asdict(self), "frames": int(round(self.window_s * HML_FPS)),
                "min_rows": MIN_SLICE_ROWS, "names": "{id}_slice{k}"}


#: ``--slices`` choices (``none`` = no slicing).
SLICE_PRESETS = {
    "default": SliceSpec(),
    "mcm": SliceSpec(window_s=10.0, stride_s=1.0, tail="drop", name="mcm"),
    "none": None,
}


def slice_spec(preset: str = "default", *, window_s: float | None = None,
               stride_s: float | None = None) -> SliceSpec | None:
    """The :class:`SliceSpec` of ``--slices PRESET [--slice-window S] [--slice-stride S]``."""
    if preset not in SLICE_PRESETS:
        raise ParameterError(f"slices must be one of {', '.join(SLICE_PRESETS)}, got {preset!r}")
    spec = SLICE_PRESETS[preset]
    if spec is None:
        if window_s is not None or stride_s is not None:
            raise ParameterError("--slice-window / --slice-stride need slices (not --slices none)")
        return None
    if window_s is None and stride_s is None:
        return spec
    return SliceSpec(window_s=spec.window_s if window_s is None else float(window_s),
                     stride_s=spec.stride_s if stride_s is None else float(stride_s), tail=spec.tail,
                     name=f"{spec.name} (custom)")


def slice_name(sequence_id: str, k: int) -> str:
    """Output id of slice ``k`` of a sequence (MCM's ``{name}_slice{k}``)."""
    return f"{sequence_id}_slice{k}"


def slice_ranges(num_frames: int, duration_s: float, spec: SliceSpec, fps: float = HML_FPS) -> list:
    """Joint-frame ranges ``[start, end)`` (at ``fps``) of the slices of one sequence.

    Parameters
    ----------
    num_frames : int
        Joint frames of the sequence at ``fps`` (its features have one row fewer).
    duration_s : float
        Duration of the source (source frames / source FPS): a window must fit
        in it, as MCM tests ``start + window <= len`` at the source's 60 FPS.
    spec : SliceSpec

    Returns
    -------
    list of (int, int)
        Empty when the sequence has fewer than ``MIN_SLICE_ROWS + 1`` frames.
    """
    width = int(round(spec.window_s * fps))
    step = int(round(spec.stride_s * fps))
    length = duration_s * fps + 1e-6  # source span in target frames
    if width > min(length, num_frames):  # shorter than one window: one slice of the whole
        return [(0, num_frames)] if num_frames - 1 >= MIN_SLICE_ROWS else []
    ranges = [(start, start + width) for start in range(0, num_frames - width + 1, step)
              if start + width <= length]
    if spec.tail == "end" and ranges[-1][1] < num_frames:
        ranges.append((num_frames - width, num_frames))
    return ranges
