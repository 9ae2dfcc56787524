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


def test_ratio_close_to_an_integer_is_interpolated_not_strided():
    # 40.008 / 20 = 2.0004 rounds to the fraction 2/1 with denominators <= 1000,
    # yet it is not an integer ratio: frame k sits at input position 2.0004 k.
    ramp = np.arange(200.0)
    out = resample(ramp, 40.008, 20)
    positions = np.arange(len(out)) * (40.008 / 20)
    np.testing.assert_allclose(out, positions, rtol=0, atol=1e-9)


def test_inexact_ratio_lengths_match_exact_rational_count():
    # 29.97 -> 20: output frame k exists while k / 20 <= (n - 1) / 29.97,
    # i.e. k <= (n - 1) * 2000 / 2997, counted here in exact rationals;
    # n - 1 = 2997 m puts the last frame exactly on the end.
    from fractions import Fraction

    for n_frames in [2, 3, 500, 999, 1000, 2998, 5995, 8992, 29971, 299701]:
        expected = (n_frames - 1) * Fraction(2000, 2997) // 1 + 1
        assert resampled_length(n_frames, 29.97, 20) == expected, n_frames
    # 23.976 -> 20: k <= (n - 1) * 20000 / 23976.
    for n_frames in [1201, 1400, 2202]:
        assert resampled_length(n_frames, 23.976, 20) == (n_frames - 1) * Fraction(20000, 23976) // 1 + 1


def test_integer_input_is_interpolated_in_float64():
    # The 30 -> 20 frame k sits at input position 1.5 k.
    ints = np.arange(0, 40, 2, dtype=np.int32)  # value 2 i at frame i
    out = resample(ints, 30, 20)
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, 3.0 * np.arange(len(out)))


def test_stride_at_ratio_one_returns_the_input():
    x = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(resample(x, 20, 20, method="stride"), x)


def test_linspace_keeps_at_least_one_frame():
    # round(1 * 20 / 60) = 0 frames, clamped to one.
    np.testing.assert_array_equal(resample(np.ones((1, 3)), 60, 20, method="linspace"), np.ones((1, 3)))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.zeros(3), 0, 20), r"\bsrc_fps\b.*\b0\b"),
        ((np.zeros(3), 20, -1), r"\bdst_fps\b.*-1\b"),
        ((np.array([0.0, np.nan]), 20, 60), r"^x\b.*NaN"),
    ],
)
def test_bad_input_messages_name_the_argument(args, message):
    from motionkit import ParameterError

    with pytest.raises(ParameterError, match=message):
        resample(*args)


def test_stride_error_states_the_ratio():
    from motionkit import ParameterError

    with pytest.raises(ParameterError, match=r"\b1\.5\b.*method='linear'"):
        resample(np.zeros(5), 30, 20, method="stride")
