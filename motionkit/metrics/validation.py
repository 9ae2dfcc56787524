"""Input checks shared by the metrics: real numeric arrays only, and finite results."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..features.bounds import finite_result

__all__ = ["real_array", "finite_result", "clip_list"]


def real_array(value, name: str, *, allow_bool: bool = False) -> np.ndarray:
    """``value`` as a float64 array if it holds real numbers, else :class:`motionkit.ParameterError`.

    Object, string, date, complex (and, unless ``allow_bool``, boolean) arrays
    and ragged lists are refused with a message naming ``name``; NaN / inf are
    left to the caller.
    """
    try:
        array = np.asarray(value)
    except (ValueError, TypeError) as error:  # ragged nested lists
        raise ParameterError(f"{name} must be a numeric array, got {type(value).__name__} ({error})") from None
    kinds = "biuf" if allow_bool else "iuf"
    if array.dtype.kind not in kinds:
        raise ParameterError(f"{name} must be an array of real numbers, got dtype {array.dtype}")
    return array.astype(np.float64)


def clip_list(value, name: str) -> list:
    """``value`` (a sequence of per-clip arrays) as a list, else :class:`motionkit.ParameterError`."""
    if isinstance(value, (str, bytes)) or (isinstance(value, np.ndarray) and value.ndim == 0):
        raise ParameterError(f"{name} must be a sequence of per-clip arrays, got {type(value).__name__}")
    try:
        return list(value)
    except TypeError:
        raise ParameterError(f"{name} must be a sequence of per-clip arrays, got {type(value).__name__}") from None
