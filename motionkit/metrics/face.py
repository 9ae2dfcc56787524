"""Face metrics of co-speech motion: vertex MSE and lip vertex difference (LVD).

Reference: PantoMatrix ``emage_evaltools/mertic.py::MSEFace`` and ``LVDFace``
(EMAGE), on the SMPL-X vertices of the face-only body (jaw pose and
expressions posed, everything else zero; :func:`motionkit.body.face_vertices`)
flattened to ``(T, C)``:

- ``face_mse = sum (p - g)^2 / sum_i T_i C``;
- ``face_lvd = sum |(p[t+1] - p[t]) - (g[t+1] - g[t])| / sum_i T_i C``.

LVD divides by ``T C`` although a clip has ``T - 1`` frame differences (the
reference's counter); ``per_difference=True`` divides by ``(T - 1) C``.
:class:`FaceTotals` accumulates both over clips given a block of frames at a
time (a BEAT2 clip's vertices do not fit in memory at once).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_finite
from .validation import clip_list, finite_result, real_array

__all__ = ["face_mse", "face_lvd", "FaceTotals"]


class FaceTotals:
    """Running sums of the face metrics over clips, each given in one or more blocks of frames.

    >>> totals = FaceTotals()
    >>> totals.add(np.array([[0.0], [2.0]]), np.zeros((2, 1)))
    >>> totals.add(np.array([[4.0]]), np.zeros((1, 1)), continues=True)
    >>> totals.mse(), totals.lvd(), totals.lvd(per_difference=True)
    (6.666666666666667, 1.3333333333333333, 2.0)
    """

    def __init__(self):
        self.squared = self.motion = 0.0
        self.frames = self.differences = 0
        self.coordinates = None
        self._last = None

    def add(self, pred, gt, *, continues: bool = False, coordinates: int | None = None) -> None:
        """Add a block ``(n, C)`` (or ``(n, V, 3)``) of one clip; ``continues``: it follows the previous block.

        ``coordinates``: the per-frame coordinates the block stands for when it
        holds only some of them (default: its own ``C``); the others are taken
        as equal in ``pred`` and ``gt`` (zero error, zero motion difference).
        """
        pred, gt = real_array(pred, "pred"), real_array(gt, "gt")
        if pred.shape != gt.shape or pred.ndim < 2 or len(pred) == 0:
            raise ParameterError(f"pred and gt blocks must have the same shape (n >= 1, C), got {pred.shape} "
                                 f"and {gt.shape}")
        pred, gt = pred.reshape(len(pred), -1), gt.reshape(len(gt), -1)
        valid_finite(pred, "pred")
        valid_finite(gt, "gt")
        width = pred.shape[1] if coordinates is None else int(coordinates)
        if width < pred.shape[1]:
            raise ParameterError(f"coordinates ({width}) must be at least the block's {pred.shape[1]}")
        if self.coordinates not in (None, width):
            raise ParameterError(f"every clip must have {self.coordinates} coordinates, got {width}")
        if continues and self._last is None:
            raise ParameterError("continues=True needs a previous block of the same clip")
        self.coordinates = width
        with np.errstate(over="ignore", invalid="ignore"):  # overflow: caught by mse() / lvd()
            self.squared += float(np.sum(np.square(pred - gt)))
            if continues:
                pred, gt = np.concatenate([self._last[0], pred]), np.concatenate([self._last[1], gt])
            self.motion += float(np.sum(np.abs(np.diff(pred, axis=0) - np.diff(gt, axis=0))))
        self.differences += len(pred) - 1
        self.frames += len(pred) - (1 if continues else 0)
        self._last = (pred[-1:], gt[-1:])

    def merge(self, other: "FaceTotals") -> None:
        """Add the sums of another clip (or set of clips)."""
        if other.coordinates is None:
            return
        if self.coordinates not in (None, other.coordinates):
            raise ParameterError(f"every clip must have {self.coordinates} coordinates, got {other.coordinates}")
        self.coordinates = other.coordinates
        self.squared += other.squared
        self.motion += other.motion
        self.frames += other.frames
        self.differences += other.differences

    def mse(self) -> float:
        """Mean squared vertex error over every coordinate of every frame."""
        if not self.frames or not self.coordinates:
            raise ParameterError("no frames (or no coordinates) were added")
        return float(finite_result(self.squared / (self.frames * self.coordinates), "face_mse (values too large)"))

    def lvd(self, *, per_difference: bool = False) -> float:
        """Summed ``|dp - dg|`` over ``T C`` (reference) or over the ``(T - 1) C`` differences."""
        count = self.differences if per_difference else self.frames
        if not count or not self.coordinates:
            raise ParameterError("LVD needs clips of at least 2 frames (and at least one coordinate)")
        return float(finite_result(self.motion / (count * self.coordinates), "face_lvd (values too large)"))


def _totals(preds, gts) -> FaceTotals:
    preds, gts = clip_list(preds, "preds"), clip_list(gts, "gts")
    if not preds or len(preds) != len(gts):
        raise ParameterError(f"face metrics need matching pred and gt clips, got {len(preds)} and {len(gts)}")
    totals = FaceTotals()
    for pred, gt in zip(preds, gts):
        totals.add(pred, gt)
    return totals


def face_mse(preds, gts) -> float:
    """Mean squared vertex error over all coordinates of all frames of all clips.

    Parameters
    ----------
    preds, gts : sequences of array_like, each (T_i, C) or (T_i, V, 3)

    >>> face_mse([np.ones((2, 3))], [np.zeros((2, 3))])
    1.0
    """
    return _totals(preds, gts).mse()


def face_lvd(preds, gts, *, per_difference: bool = False) -> float:
    """Mean absolute difference of the frame-to-frame vertex motion.

    Parameters
    ----------
    preds, gts : sequences of array_like, each (T_i, C) or (T_i, V, 3), T_i >= 2
    per_difference : bool
        Divide by the ``(T - 1) C`` differences instead of the reference's ``T C``.

    >>> face_lvd([np.array([[0.0], [2.0]])], [np.zeros((2, 1))])
    1.0
    """
    return _totals(preds, gts).lvd(per_difference=per_difference)
