"""Resampling at frame-rate ratios that are not small fractions (issue 16).

29.97 -> 20, 29.97 -> 60 and 23.976 -> 20 need denominators above 1000, so
they take the floating-point ratio path of :func:`motionkit.features.resample`.
The expectation is an independent interpolation by time: ``np.interp`` on the
exact time stamps ``i / src_fps`` and ``k / dst_fps``.
"""

from __future__ import annotations

import numpy as np
import pytest

from motionkit.features import resample, resampled_length

INEXACT_RATES = [(29.97, 20.0), (29.97, 60.0), (23.976, 20.0)]


def _expected_by_time(signal: np.ndarray, src_fps: float, dst_fps: float) -> np.ndarray:
    t_in = np.arange(len(signal)) / src_fps
    # Every output time stamp within the input's time span (a tiny slack for
    # a last stamp that lands on the end).
    n_out = int(np.floor(t_in[-1] * dst_fps + 1e-9)) + 1
    t_out = np.arange(n_out) / dst_fps
    flat = signal.reshape(len(signal), -1)
    out = np.stack([np.interp(t_out, t_in, flat[:, c]) for c in range(flat.shape[1])], axis=1)
    return out.reshape((n_out,) + signal.shape[1:])


@pytest.mark.parametrize(("src_fps", "dst_fps"), INEXACT_RATES)
def test_inexact_ratio_interpolates_at_exact_time_stamps(src_fps, dst_fps, rng):
    n_frames = 97
    t = np.arange(n_frames) / src_fps
    # A smooth curve plus noise, three channels per "joint".
    signal = np.stack([np.sin(2.3 * t), np.cos(0.7 * t) * t, t**2], axis=-1)[:, None, :]
    signal = signal + rng.normal(scale=0.1, size=(n_frames, 4, 3))
    expected = _expected_by_time(signal, src_fps, dst_fps)
    out = resample(signal, src_fps, dst_fps)
    assert out.shape == expected.shape
    assert resampled_length(n_frames, src_fps, dst_fps) == len(expected)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-10)


@pytest.mark.parametrize(("src_fps", "dst_fps"), INEXACT_RATES)
def test_inexact_ratio_keeps_float32_and_first_frame(src_fps, dst_fps, rng):
    signal = rng.normal(size=(50, 6)).astype(np.float32)
    out = resample(signal, src_fps, dst_fps)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out[0], signal[0])
    np.testing.assert_allclose(out, _expected_by_time(signal.astype(np.float64), src_fps, dst_fps), atol=1e-6)
