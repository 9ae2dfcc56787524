"""Frame-rate conversion: lengths, exactness, and the stride / interpolation rules."""

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import resample, resampled_length


def test_20_60_20_returns_the_20fps_samples(rng):
    joints_20fps = rng.normal(size=(41, 22, 3)).astype(np.float32)
    joints_60fps = resample(joints_20fps, 20, 60)
    assert joints_60fps.shape == (121, 22, 3) and joints_60fps.dtype == np.float32
    np.testing.assert_array_equal(joints_60fps[::3], joints_20fps)
    np.testing.assert_array_equal(resample(joints_60fps, 60, 20), joints_20fps)
    np.testing.assert_array_equal(resample(joints_60fps, 60, 20, method="linear"), joints_20fps)


def test_upsampling_is_linear_in_time():
    t_20 = np.arange(11) / 20.0
    signal = 3.0 * t_20 - 1.0
    up = resample(signal, 20, 60)
    np.testing.assert_allclose(up, 3.0 * (np.arange(len(up)) / 60.0) - 1.0, atol=1e-12)


def test_30_to_20_interpolates_at_one_and_a_half_frame_steps():
    x = np.arange(31.0) ** 2  # frame i at t = i / 30
    y = resample(x, 30, 20)
    assert len(y) == resampled_length(31, 30, 20) == 21
    positions = np.arange(21) * 1.5
    np.testing.assert_allclose(y, np.interp(positions, np.arange(31), x))
    with pytest.raises(ParameterError, match="integer"):
        resample(x, 30, 20, method="stride")


def test_stride_is_the_reference_60_to_20():
    x = np.arange(100.0)
    np.testing.assert_array_equal(resample(x, 60, 20, method="stride"), x[::3])
    np.testing.assert_array_equal(resample(x, 60, 20), x[::3])


def test_ntsc_rates_are_not_truncated():
    # 59.94 -> 20 is not an integer ratio (HumanML3D's int(fps / 20) bug).
    x = np.arange(600.0)
    y = resample(x, 59.94, 20)
    np.testing.assert_allclose(y, np.arange(len(y)) * 59.94 / 20, atol=1e-9)


def test_linspace_reproduces_mcm_upsampling():
    x = np.arange(10.0)
    y = resample(x, 20, 60, method="linspace")
    np.testing.assert_allclose(y, np.linspace(0, 9, 30))


@pytest.mark.parametrize(
    "args, message",
    [((np.zeros(0), 20, 60), "at least one frame"), ((np.zeros(4), 0, 60), "positive"),
     ((np.array([1.0, np.nan]), 20, 60), "NaN"), ((np.zeros(4), 20, 60), None)],
)
def test_bad_input(args, message):
    if message is None:
        resample(*args, method="linear")
        with pytest.raises(ParameterError, match="method"):
            resample(*args, method="cubic")
    else:
        with pytest.raises(ParameterError, match=message):
            resample(*args)


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64])
@pytest.mark.parametrize("rates", [(20, 60), (30, 20), (20, 30), (24, 60), (59.94, 20), (20, 7)])
def test_constant_signal_stays_bitwise_constant(dtype, rates):
    # Issue 10 #4: x0 (1 - w) + x1 w added ~3.6e-8 m of float32 jitter to a
    # frozen pose at 20 -> 60 FPS, which kinematic beats counted as motion.
    pose = np.random.default_rng(3).normal(size=(22, 3)).astype(dtype)
    frozen = np.broadcast_to(pose, (41, 22, 3))
    out = resample(frozen, *rates, method="linear")
    assert out.dtype == dtype and len(out) == resampled_length(41, *rates)
    np.testing.assert_array_equal(out, np.broadcast_to(pose, out.shape))
    assert out.tobytes() == np.ascontiguousarray(np.broadcast_to(pose, out.shape)).tobytes()


@pytest.mark.parametrize("rates", [(1e-300, 20), (20, 1e-300), (20, 20001), (20001, 20)])
def test_frame_rate_ratio_out_of_range(rates):
    with pytest.raises(ParameterError, match=r"src_fps / dst_fps must lie in \[1/1000, 1000\]"):
        resample(np.zeros((4, 3)), *rates)
    with pytest.raises(ParameterError, match="src_fps / dst_fps"):
        resampled_length(4, *rates)


@pytest.mark.parametrize("n_frames", [float("nan"), float("inf"), 4.0, 0, -3, True])
def test_resampled_length_takes_a_frame_count(n_frames):
    # NaN and inf once escaped as ValueError / OverflowError from int() (hypothesis 6.70 found NaN).
    with pytest.raises(ParameterError, match=r"^n_frames must be an integer >= 1, got "):
        resampled_length(n_frames, 20, 60)
    assert resampled_length(np.int64(4), 20, 60) == 10
