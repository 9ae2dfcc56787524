"""L1 diversity (L1div) of generated co-speech motion.

Reference: PantoMatrix ``emage_evaltools/mertic.py::L1div`` (EMAGE), the same
quantity as BEAT 2022 ``utils/metric.py::L1div``: for every clip, the absolute
deviation of each coordinate from the clip's mean pose, summed over the
coordinates and the frames of all clips, divided by the number of frames:

    ``L1div = sum_i sum_t sum_d |x_itd - mean_t(x_i)_d| / sum_i T_i``

(so it grows with the number of coordinates: 55 joints x 3 for BEAT2).  The
mean pose is each clip's own (``center="clip"``, reference); ``center="set"``
uses one mean pose over every frame of every clip, which also counts the
differences *between* clips.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_choice, valid_finite
from .validation import clip_list, finite_result, real_array

__all__ = ["l1_diversity", "L1DIV_CENTERS"]

L1DIV_CENTERS = ("clip", "set")


def _frames(clip, index: int) -> np.ndarray:
    array = real_array(clip, f"clips[{index}]")
    if array.ndim < 2 or array.shape[0] < 1:
        raise ParameterError(f"clips[{index}] must have shape (T, D) or (T, J, 3) with T >= 1, got {array.shape}")
    array = array.reshape(array.shape[0], -1)
    valid_finite(array, f"clips[{index}]")
    return array


def l1_diversity(clips, *, center: Literal["clip", "set"] = "clip") -> float:
    """L1div of a set of motions.

    Parameters
    ----------
    clips : sequence of array_like, each (T_i, D) or (T_i, J, 3)
        Joint positions (metres) of each generated clip; all with the same ``D``.
    center : {"clip", "set"}
        Deviation from each clip's mean pose (reference) or from the mean pose
        of all frames of all clips.

    Returns
    -------
    float
        Summed absolute deviation per frame.

    >>> l1_diversity([np.array([[0.0, 0.0], [2.0, 4.0]])])
    3.0
    """
    valid_choice(center, L1DIV_CENTERS, name="center")
    arrays = [_frames(clip, index) for index, clip in enumerate(clip_list(clips, "clips"))]
    if not arrays:
        raise ParameterError("l1_diversity needs at least one clip")
    if len({array.shape[1] for array in arrays}) > 1:
        raise ParameterError(f"every clip must have the same coordinates, got {sorted({a.shape[1] for a in arrays})}")
    frames = sum(len(array) for array in arrays)
    with np.errstate(over="ignore", invalid="ignore"):
        if center == "set":
            mean = np.concatenate(arrays).mean(axis=0)
            total = sum(float(np.sum(np.abs(array - mean))) for array in arrays)
        else:
            total = sum(float(np.sum(np.abs(array - array.mean(axis=0)))) for array in arrays)
    return float(finite_result(total / frames, "l1_diversity (positions too large)"))
