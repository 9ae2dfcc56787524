"""Semantic-relevant gesture recall (SRGR), BEAT (ECCV 2022).

Reference: PantoMatrix ``emage_evaltools/mertic.py::SRGR`` (EMAGE's form of
BEAT 2022 ``utils/metric.py::SRGR``).  Per clip, a joint is recalled in a frame
when its distance to the ground truth is below ``threshold``; every frame is
weighted by its semantic relevance score ``w_t`` (BEAT's ``sem`` labels) and
the clip's rate is

    ``rate = sum_t sum_j [d_tj < threshold] w_t / 0.165 / (T J)``

(0.165: "SRGR == 0.165 when all success, scale range to [0, 1]", the mean
weight of BEAT's data).  Without semantic weights every ``w_t / 0.165`` is 1
(plain recall).  The set's SRGR is the frame-weighted mean of the clip rates.

Quirks (defaults) and the options that remove them:

- the fixed 0.165 scale (``scale="weights"`` divides by the clip's own mean
  weight instead, so SRGR lies in [0, 1] and is 1 for a perfect motion);
- EMAGE's Euclidean distance; BEAT 2022 used the L1 distance
  ``sum |x - y|`` over the 3 coordinates (``distance="l1"``).
"""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_choice, valid_finite, valid_joints, valid_positive
from .validation import clip_list, finite_result, real_array

__all__ = ["srgr_rate", "srgr", "SRGR_SEMANTIC_SCALE", "SRGR_THRESHOLD"]

#: BEAT's mean semantic weight: the reference divides the weights by it.
SRGR_SEMANTIC_SCALE = 0.165
#: Distance below which a joint counts as recalled (metres, SMPL-X; EMAGE's default).
SRGR_THRESHOLD = 0.1
DISTANCES = ("l2", "l1")


def srgr_rate(pred, gt, *, semantic=None, threshold: float = SRGR_THRESHOLD,
              distance: Literal["l2", "l1"] = "l2", scale="reference") -> float:
    """SRGR of one clip.

    Parameters
    ----------
    pred, gt : array_like, shape (T, J, 3)
        Generated and ground-truth joint positions (metres), same shape.
    semantic : array_like, shape (T,), optional
        Per-frame semantic relevance (BEAT ``sem`` scores); ``None``: plain recall.
    threshold : float
        Recall distance (0.1 m).
    distance : {"l2", "l1"}
        Euclidean (EMAGE) or summed absolute (BEAT 2022) joint distance.
    scale : "reference" or "weights"
        Divide the weights by 0.165 (reference) or by their mean over the clip.

    Returns
    -------
    float

    >>> srgr_rate(np.zeros((2, 1, 3)), np.zeros((2, 1, 3)), semantic=[0.33, 0.0])
    1.0
    """
    valid_choice(distance, DISTANCES, name="distance")
    valid_choice(scale, ("reference", "weights"), name="scale")
    threshold = valid_positive(threshold, name="threshold")
    pred = valid_joints(pred, name="pred").astype(np.float64)
    gt = valid_joints(gt, name="gt").astype(np.float64)
    if pred.shape != gt.shape:
        raise ParameterError(f"pred and gt must have the same shape, got {pred.shape} and {gt.shape}")
    for name, value in (("pred", pred), ("gt", gt)):
        valid_finite(value, name)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflowing distance is simply not < threshold
        difference = pred - gt
        dist = np.linalg.norm(difference, axis=2) if distance == "l2" else np.sum(np.abs(difference), axis=2)
    success = np.where(dist < threshold, 1.0, 0.0)
    if semantic is not None:
        weights = real_array(semantic, "semantic").reshape(-1)
        if weights.shape != (len(pred),):
            raise ParameterError(f"semantic must have one weight per frame ({len(pred)}), got {weights.shape}")
        valid_finite(weights, "semantic")
        with np.errstate(over="ignore", invalid="ignore"):
            divisor = SRGR_SEMANTIC_SCALE if scale == "reference" else float(np.mean(weights))
            if not divisor > 0:
                warnings.warn("SRGR undefined: the clip's mean semantic weight is not > 0; NaN", RuntimeWarning,
                              stacklevel=2)
                return float("nan")
            success *= (weights * (1 / divisor))[:, None]
    if success.size == 0:
        raise ParameterError(f"pred and gt hold no joint positions (shape {pred.shape})")
    return float(finite_result(np.sum(success) / success.size, "srgr_rate (semantic weights too large)"))


def srgr(preds, gts, *, semantics=None, **options) -> float:
    """SRGR of a set of clips: the mean of :func:`srgr_rate` weighted by the clips' frames.

    Parameters
    ----------
    preds, gts : sequences of array_like, each (T_i, J, 3)
    semantics : sequence of array_like (T_i,), optional
    **options
        ``threshold``, ``distance``, ``scale`` of :func:`srgr_rate`.
    """
    preds, gts = clip_list(preds, "preds"), clip_list(gts, "gts")
    semantics = [None] * len(preds) if semantics is None else clip_list(semantics, "semantics")
    if not preds or len(gts) != len(preds) or len(semantics) != len(preds):
        raise ParameterError(f"srgr needs as many gt clips and weights as clips, got {len(preds)} clips, "
                             f"{len(gts)} gt, {len(semantics)} weights")
    rates = [srgr_rate(pred, gt, semantic=weights, **options) for pred, gt, weights in zip(preds, gts, semantics)]
    frames = np.array([len(np.asarray(pred)) for pred in preds], dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        return float(finite_result(np.sum(np.asarray(rates) * frames) / np.sum(frames), "srgr"))
