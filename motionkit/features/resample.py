"""Frame-rate conversion along the time axis.

Timestamp convention: frame ``i`` of a ``fps`` sequence sits at ``t = i / fps``
seconds, and the output covers the same time span as the input, so a clip of
``T`` frames resampled from ``src_fps`` to ``dst_fps`` has
``floor((T - 1) * dst_fps / src_fps) + 1`` frames.  With that rule, 20 -> 60 FPS
gives ``3 (T - 1) + 1`` frames whose every third frame *is* the input, and
60 -> 20 FPS linear interpolation equals the stride ``x[::3]``.

Linear interpolation is ``x[i] + (x[i + 1] - x[i]) * w``: exact on a constant
signal in every dtype (the ``x[i] (1 - w) + x[i + 1] w`` form adds float32
rounding noise of ~1e-8 m, which kinematic beats then count as motion).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Literal

import numpy as np

from .._array_api import asarray_like, namespace, take, valid_tensor
from ..exceptions import ParameterError
from ..util import valid_finite, valid_fps, valid_int

METHODS = ("auto", "linear", "stride", "linspace")
Method = Literal["auto", "linear", "stride", "linspace"]
#: Largest up- or down-sampling factor accepted (the ratio is also matched as a
#: fraction with a denominator of at most 1000).
MAX_FPS_RATIO = 1000.0


def _exact_ratio(src_fps: float, dst_fps: float) -> Fraction:
    # Frame rates such as 59.94 are compared as fractions with a small
    # tolerance, never truncated with int() (the HumanML3D 59.99 bug).
    return Fraction(src_fps / dst_fps).limit_denominator(1000)


def _valid_rates(src_fps, dst_fps) -> tuple[float, float]:
    src_fps = valid_fps(src_fps, name="src_fps")
    dst_fps = valid_fps(dst_fps, name="dst_fps")
    if not (1.0 / MAX_FPS_RATIO <= src_fps / dst_fps <= MAX_FPS_RATIO):
        raise ParameterError(
            f"src_fps / dst_fps must lie in [1/{MAX_FPS_RATIO:g}, {MAX_FPS_RATIO:g}], got {src_fps:g} -> "
            f"{dst_fps:g} FPS; expected frame rates of the same order (e.g. 60 -> 20)"
        )
    return src_fps, dst_fps


def resampled_length(n_frames: int, src_fps: float, dst_fps: float) -> int:
    """Number of frames :func:`resample` returns with ``method="linear"``."""
    # A count of input frames (resample refuses an empty input); int() of NaN or inf would
    # escape as ValueError / OverflowError.
    n_frames = valid_int(n_frames, name="n_frames", minimum=1)
    src_fps, dst_fps = _valid_rates(src_fps, dst_fps)
    ratio = _exact_ratio(src_fps, dst_fps)
    if abs(float(ratio) - src_fps / dst_fps) < 1e-9:
        return int((n_frames - 1) * ratio.denominator // ratio.numerator) + 1
    return int(np.floor((n_frames - 1) * dst_fps / src_fps + 1e-9)) + 1


def resample(x, src_fps: float, dst_fps: float, *, method: Method = "auto"):
    """Resample a sequence along axis 0 from ``src_fps`` to ``dst_fps``.

    Parameters
    ----------
    x : array_like or torch.Tensor, shape (T, ...)
        Samples in time order, e.g. joints ``(T, J, 3)`` or features ``(T, D)``.
        A tensor stays on its device, keeps its dtype and its gradient.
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
    np.ndarray or torch.Tensor, shape (T', ...)
        Same dtype as the input when it is floating point (float64 otherwise).
        Exact on constant signals.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.arange(5.0)
    >>> resample(x, 20, 60).shape
    (13,)
    >>> np.array_equal(resample(resample(x, 20, 60), 60, 20), x)
    True
    """
    src_fps, dst_fps = _valid_rates(src_fps, dst_fps)
    if method not in METHODS:
        raise ParameterError(f"method must be one of {METHODS}, got {method!r}")
    xp, is_numpy = namespace(x)
    if is_numpy:
        array = np.asarray(x)
        if array.ndim == 0 or array.shape[0] == 0:
            raise ParameterError(f"x must have at least one frame along axis 0, got shape {array.shape}")
        if array.dtype.kind not in "biuf":  # strings, objects, complex: not positions
            raise ParameterError(f"x must hold real numbers, got dtype {array.dtype}")
        if not np.issubdtype(array.dtype, np.floating):
            array = array.astype(np.float64)
        valid_finite(array, "x")
    else:
        array = valid_tensor(x, name="x", min_ndim=1, frame_axis=0)
    n_frames = array.shape[0]

    ratio = _exact_ratio(src_fps, dst_fps)
    integer_ratio = ratio.denominator == 1 and abs(float(ratio) - src_fps / dst_fps) < 1e-9
    if method == "stride" or (method == "auto" and integer_ratio and ratio >= 1):
        if not (integer_ratio and ratio >= 1):
            raise ParameterError(
                f"method='stride' needs an integer down-sampling ratio, got {src_fps:g} -> {dst_fps:g} FPS "
                f"(ratio {src_fps / dst_fps:.6g}); use method='linear'"
            )
        return xp.asarray(array[:: int(ratio)], copy=True)
    left, right, weight = _interpolation(n_frames, src_fps, dst_fps, ratio, method)
    weight = asarray_like(xp, weight.reshape((-1,) + (1,) * (array.ndim - 1)), array)
    before = take(xp, array, left, axis=0)
    # before + step * w: exact where the signal is constant (step == 0).
    return before + (take(xp, array, right, axis=0) - before) * weight


def _interpolation(n_frames: int, src_fps: float, dst_fps: float, ratio: Fraction, method: str):
    """Left and right input frames and the weight of the right one, for every output frame."""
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
    return left, right, positions - left
