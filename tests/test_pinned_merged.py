"""Pins for code the merges of this round added (mutation survivors of the re-run on the merged code).

Expectations come from closed forms or from scipy/numpy written out here, never from the
function under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from motionkit import ParameterError
from motionkit.features import kinematic_beats, resample, split_hml263


# --- split_hml263 -------------------------------------------------------------------------------

def test_split_hml263_takes_one_clip_or_a_batch_and_refuses_the_rest():
    clip = np.arange(5 * 263, dtype=np.float64).reshape(5, 263)
    groups = split_hml263(clip)  # (T, 263): one clip is a valid input
    assert groups["root_rot_velocity"].shape == (5,) and groups["foot_contacts"].shape == (5, 4)
    np.testing.assert_array_equal(groups["root_height"], clip[:, 3])
    assert split_hml263(clip[None])["ric_positions"].shape == (1, 5, 21, 3)
    with pytest.raises(ParameterError, match=r"^features must have shape \(\.\.\., T, 263\), got \(263,\)$"):
        split_hml263(np.zeros(263))
    with pytest.raises(ParameterError, match=r"^features must be an array of shape \(\.\.\., T, 263\) \("):
        split_hml263([[0.0] * 263, [0.0] * 262])  # ragged


# --- resample -----------------------------------------------------------------------------------

def test_resample_rate_ratio_bounds_are_inclusive():
    x = np.arange(4001.0)[:, None]
    # A ratio of exactly 1000 (or 1/1000) is allowed: the stride keeps every 1000th frame.
    np.testing.assert_array_equal(resample(x, 1000.0, 1.0), x[::1000])
    assert resample(x[:3], 1.0, 1000.0).shape == (2001, 1)
    for src, dst in ((1000.5, 1.0), (1.0, 1000.5)):
        with pytest.raises(ParameterError, match=r"^src_fps / dst_fps must lie in \[1/1000, 1000\], got "):
            resample(x, src, dst)


def test_resample_refuses_non_real_dtypes_with_their_name():
    with pytest.raises(ParameterError, match=r"^x must hold real numbers, got dtype complex128$"):
        resample(np.ones((4, 3), dtype=complex), 60, 20)
    with pytest.raises(ParameterError, match=r"^x must hold real numbers, got dtype <U1$"):
        resample(np.array([["a"], ["b"]]), 60, 20)


def test_resample_stride_returns_a_copy_not_a_view():
    x = np.arange(12.0).reshape(6, 2)
    out = resample(x, 60, 20)
    out[:] = -1.0
    np.testing.assert_array_equal(x, np.arange(12.0).reshape(6, 2))


def test_resample_torch_tensor_frames_on_axis_0():
    torch = pytest.importorskip("torch")
    x = torch.arange(12.0, dtype=torch.float64).reshape(6, 2)
    out = resample(x, 60, 20)
    assert isinstance(out, torch.Tensor)
    np.testing.assert_array_equal(out.numpy(), np.arange(12.0).reshape(6, 2)[::3])
    out[:] = -1.0  # a copy, as for numpy
    assert float(x.min()) == 0.0
    with pytest.raises(ParameterError, match=r"\bx\b"):
        resample(torch.zeros(()), 60, 20)  # no frame axis


# --- kinematic_beats: the frozen-pose guard --------------------------------------------------------

def _borderline_motion(range_m_per_s: float, fps: float = 60.0) -> np.ndarray:
    """An oscillating 2-joint clip whose smoothed mean-speed curve (Bailando's) spans ``range_m_per_s``
    at ``fps``, scaled with the curve computed here by numpy + scipy."""
    t = np.arange(300)
    base = np.zeros((300, 2, 3))
    base[:, :, 0] = np.sin(2 * np.pi * t / 40.0)[:, None] * np.array([1.0, 0.5])
    speed = gaussian_filter(np.linalg.norm(np.diff(base, axis=0), axis=2).mean(axis=1), 5.0)
    return base * (range_m_per_s / (np.ptp(speed) * fps))


def test_frozen_pose_guard_threshold_and_default_frame_rate():
    below, above = _borderline_motion(0.0099), _borderline_motion(0.0101)
    assert kinematic_beats(below).size == 0  # under 0.01 m/s at the default 60 FPS: no beats
    assert kinematic_beats(above).size > 0
    assert kinematic_beats(below, fps=61).size > 0  # the same curve at 61 FPS moves faster
    assert kinematic_beats(below, min_speed_range=0).size > 0  # 0 turns the guard off
    exact = _borderline_motion(0.01)
    assert kinematic_beats(exact, min_speed_range=0.0099).size > 0


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf"), "fast"])
def test_frozen_pose_guard_refuses_bad_thresholds(bad):
    with pytest.raises(ParameterError, match=r"^min_speed_range must be a non-negative speed in m/s, got "):
        kinematic_beats(_borderline_motion(0.02), min_speed_range=bad)
