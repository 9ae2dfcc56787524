"""Motions longer than the model's window: overlapping windows in-painted at every step.

Stanford-TML/EDGE samples long dances as a batch of overlapping windows and,
after every denoising step, copies the noisy frames of each window's tail into
the head of the next one, so that the overlap is one shared trajectory through
the whole reverse process and the windows agree on it at the end.  This module
does the same on the window axis of a ``(B, W, T, F)`` batch:

- window ``i`` starts at ``starts[i] = i * (window - overlap)``; the last one is
  moved back to end exactly at the requested length (its overlap with the one
  before may then be larger);
- :func:`inpaint_overlaps` is the ``constrain`` hook of
  :meth:`mcm.diffusion.GaussianDiffusion.ddim_sample` / ``ddpm_sample``
  (applied to the initial noise and after every step);
- :func:`stitch` lays the windows out on the output timeline.

Cost: every step evaluates the network once on all ``W`` windows (one batch),
so a motion costs ``steps x W`` window evaluations (times 2-3 with guidance)
instead of ``steps``; ``W = ceil((N - overlap) / (window - overlap))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class WindowPlan:
    """Where the windows of one long motion sit.

    Attributes
    ----------
    frames : int
        Length of the motion (frames).
    window : int
        Frames per window.
    starts : tuple of int
        First output frame of each window (increasing, first 0, last
        ``frames - window``).
    """

    frames: int
    window: int
    starts: tuple

    @property
    def count(self) -> int:
        return len(self.starts)

    def overlap_before(self, index: int) -> int:
        """Frames window ``index`` shares with window ``index - 1``."""
        return self.starts[index - 1] + self.window - self.starts[index]


def plan_windows(frames: int, window: int, overlap: int) -> WindowPlan:
    """Windows of ``window`` frames, ``overlap`` shared, covering ``frames`` exactly.

    A motion no longer than ``window`` is one window of its own length.

    Raises
    ------
    ValueError
        ``frames`` or ``window`` below 1, or ``overlap`` outside ``[0, window)``.
    """
    frames, window, overlap = int(frames), int(window), int(overlap)
    if frames < 1 or window < 1:
        raise ValueError(f"frames and window must be >= 1, got frames={frames}, window={window}")
    if not 0 <= overlap < window:
        raise ValueError(f"overlap must be in [0, window={window}), got {overlap}")
    if frames <= window:
        return WindowPlan(frames, frames, (0,))
    hop = window - overlap
    count = math.ceil((frames - overlap) / hop)
    starts = [index * hop for index in range(count)]
    starts[-1] = frames - window
    return WindowPlan(frames, window, tuple(starts))


BLENDS = ("copy", "linear")


def inpaint_overlaps(x: torch.Tensor, plan: WindowPlan, batch: int, blend: str = "copy") -> torch.Tensor:
    """Copy each window's overlapping tail into the next window's head.

    Parameters
    ----------
    x : (batch * W, window, F) tensor
        Window-major within each item: row ``b * W + i`` is window ``i`` of item ``b``.
    plan : WindowPlan
    batch : int
    blend : {"copy", "linear"}
        ``"copy"`` (EDGE): the head becomes the previous tail.  ``"linear"``:
        the head becomes ``w_k prev + (1 - w_k) own`` with ``w_k = 1 - (k + 1) / (O + 1)``
        over the overlap's ``O`` frames, so the imposed context fades out instead
        of ending at a hard edge (an extension; EDGE does not do it).

    Returns
    -------
    tensor, same shape (a new tensor; windows are processed in order, so with
    ``"copy"`` a frame shared by three windows ends equal in all of them).
    """
    if blend not in BLENDS:
        raise ValueError(f"blend must be one of {BLENDS}, got {blend!r}")
    if plan.count == 1:
        return x
    view = x.reshape(batch, plan.count, plan.window, *x.shape[2:]).clone()
    for index in range(1, plan.count):
        shared = plan.overlap_before(index)
        previous = view[:, index - 1, plan.window - shared :]
        if blend == "copy":
            view[:, index, :shared] = previous
        else:
            weight = 1.0 - torch.arange(1, shared + 1, dtype=x.dtype, device=x.device) / (shared + 1)
            weight = weight.view(1, shared, *([1] * (x.dim() - 2)))
            view[:, index, :shared] = weight * previous + (1.0 - weight) * view[:, index, :shared]
    return view.reshape(x.shape)


def stitch(x: torch.Tensor, plan: WindowPlan, batch: int) -> torch.Tensor:
    """Lay ``(batch * W, window, F)`` windows out as ``(batch, frames, F)``."""
    view = x.reshape(batch, plan.count, plan.window, *x.shape[2:])
    out = x.new_zeros((batch, plan.frames, *x.shape[2:]))
    for index, start in enumerate(plan.starts):
        out[:, start : start + plan.window] = view[:, index]
    return out


def window_rows(rows: np.ndarray, plan: WindowPlan) -> np.ndarray:
    """Per-window slices of frame-aligned rows ``(frames, A)`` -> ``(W, window, A)``."""
    return np.stack([rows[start : start + plan.window] for start in plan.starts])
