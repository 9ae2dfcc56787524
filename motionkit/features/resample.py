"""Frame-rate conversion along the time axis.

Timestamp convention: frame ``i`` of a ``fps`` sequence sits at ``t = i / fps``
seconds, and the output covers the same time span as the input, so a clip of
``T`` frames resampled from ``src_fps`` to ``dst_fps`` has
``floor((T - 1) * dst_fps / src_fps) + 1`` frames.  With that rule, 20 -> 60 FPS
gives ``3 (T - 1) + 1`` frames whose every third frame *is* the input, and
60 -> 20 FPS linear interpolation equals the stride ``x[::3]``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_finite, valid_fps

METHODS = ("auto", "linear", "stride", "linspace")


def _exact_ratio(src_fps: float, dst_fps: float) -> Fraction:
    # Frame rates such as 59.94 are compared as fractions with a small
    # tolerance, never truncated with int() (the HumanML3D 59.99 bug).
    return Fraction(src_fps / dst_fps).limit_denominator(1000)


def resampled_length(n_frames: int, src_fps: float, dst_fps: float) -> int:
    """Number of frames :func:`resample` returns with ``method="linear"``."""
    ratio = _exact_ratio(src_fps, dst_fps)
    if abs(float(ratio) - src_fps / dst_fps) < 1e-9:
        return int((n_frames - 1) * ratio.denominator // ratio.numerator) + 1
    return int(np.floor((n_frames - 1) * dst_fps / src_fps + 1e-9)) + 1


def resample(x, src_fps: float, dst_fps: float, *, method: str = "auto") -> np.ndarray:
    """Resample a sequence along axis 0 from ``src_fps`` to ``dst_fps``.

    Parameters
    ----------
    x : array_like, shape (T, ...)
        Samples in time order, e.g. joints ``(T, J, 3)`` or features ``(T, D)``.
    src_fps, dst_fps : float
        Frame rates (frames per second) of the input and of the output.
    method : {"auto", "linear", "stride", "linspace"}
        ``"linear"``: time-aligned linear interpolation (see the module
        docstring for the timestamps and the output length).
        ``"stride"``: keep every ``src_fps / dst_fps``-th frame; only for an
        integer down-sampling ratio (HumanML3D's and AIST++ converters' 60 -> 20).
        ``"auto"``: ``"stride"`` when the ratio is an integer >= 1, else
        ``"linear"`` (for an integer ratio both give the same frames).
        ``"linspace"``: MCM's ``upsample_motion``: ``round(T * dst / src)``
        frames linearly interpolated at ``np.linspace(0, T - 1, ...)``.  This
        stretches time slightly and exists only to reproduce MCM's numbers.

    Returns
    -------
    np.ndarray, shape (T', ...)
        Same dtype as the input when it is floating point (float64 otherwise).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.arange(5.0)
    >>> resample(x, 20, 60).shape
    (13,)
    >>> np.array_equal(resample(resample(x, 20, 60), 60, 20), x)
    True
    """
    src_fps = valid_fps(src_fps, name="src_fps")
    dst_fps = valid_fps(dst_fps, name="dst_fps")
    if method not in METHODS:
        raise ParameterError(f"method must be one of {METHODS}, got {method!r}")
    array = np.asarray(x)
    if array.ndim == 0 or array.shape[0] == 0:
        raise ParameterError(f"x must have at least one frame along axis 0, got shape {array.shape}")
    if not np.issubdtype(array.dtype, np.floating):
        array = array.astype(np.float64)
    valid_finite(array, "x")
    n_frames = array.shape[0]

    ratio = _exact_ratio(src_fps, dst_fps)
    integer_ratio = ratio.denominator == 1 and abs(float(ratio) - src_fps / dst_fps) < 1e-9
    if method == "stride" or (method == "auto" and integer_ratio and ratio >= 1):
        if not (integer_ratio and ratio >= 1):
            raise ParameterError(
                f"method='stride' needs an integer down-sampling ratio, got {src_fps:g} -> {dst_fps:g} FPS "
                f"(ratio {src_fps / dst_fps:.6g}); use method='linear'"
            )
        return array[:: int(ratio)].copy()

    if method == "linspace":
        n_out = max(int(round(n_frames * dst_fps / src_fps)), 1)
        positions = np.linspace(0.0, n_frames - 1, n_out)
    else:
        n_out = resampled_length(n_frames, src_fps, dst_fps)
        if abs(float(ratio) - src_fps / dst_fps) < 1e-9:
            # Exact rational positions, so that output frames that coincide
            # with input frames copy them bit for bit.
            positions = np.arange(n_out) * ratio.numerator / ratio.denominator
        else:
            positions = np.arange(n_out) * (src_fps / dst_fps)
    positions = np.minimum(positions, n_frames - 1)
    left = np.floor(positions).astype(np.int64)
    right = np.minimum(left + 1, n_frames - 1)
    weight = (positions - left).astype(array.dtype).reshape((-1,) + (1,) * (array.ndim - 1))
    out = array[left] * (1 - weight) + array[right] * weight
    return out.astype(array.dtype, copy=False)
