"""Closed-form values and edge cases of the dance / text-to-motion metrics (issue 16)."""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.metrics import beat_align_score

SIGMA = 3.0


def _gauss(distance) -> np.ndarray:
    return np.exp(-np.square(np.asarray(distance, dtype=float)) / (2 * SIGMA**2))


# --- beat alignment score ------------------------------------------------------------------------

def test_bas_bailando_averages_over_music_beats_nearest_motion_beat():
    # Unsorted motion beats; music beats before the first, between, and after the last one.
    music = [0, 4, 17, 29, 40]
    motion = [30, 5, 18]
    expected = _gauss([5, 1, 1, 1, 10]).mean()
    assert beat_align_score(music, motion, sigma=SIGMA) == pytest.approx(expected, rel=1e-12)


def test_bas_fact_averages_over_motion_beats_nearest_music_beat():
    music = [0, 4, 17, 29, 40]
    motion = [30, 5, 18, 50]
    expected = _gauss([1, 1, 1, 10]).mean()
    assert beat_align_score(music, motion, sigma=SIGMA, variant="fact") == pytest.approx(expected, rel=1e-12)


def test_bas_uses_sigma_in_frames_and_fractional_beats():
    # d = 2.5 frames, sigma 2: exp(-6.25 / 8).
    assert beat_align_score([10.0], [12.5], sigma=2) == pytest.approx(np.exp(-6.25 / 8), rel=1e-12)
    assert beat_align_score([10], [12], sigma=1) == pytest.approx(np.exp(-2.0), rel=1e-12)


def test_bas_one_hot_tracks_equal_their_indices():
    music = np.zeros(50, dtype=bool)
    music[[3, 20, 41]] = True
    motion = np.zeros(50, dtype=bool)
    motion[[4, 26]] = True
    expected = _gauss([1, 6, 15]).mean()
    assert beat_align_score(music, motion, sigma=SIGMA) == pytest.approx(expected, rel=1e-12)


def test_bas_empty_sets():
    assert beat_align_score([], [3, 4], variant="fact") == 0.0
    assert beat_align_score([3, 4], [], variant="fact") == 0.0
    assert beat_align_score([3, 4], []) == 0.0
    with pytest.warns(RuntimeWarning, match="no music beats"):
        assert np.isnan(beat_align_score([], [3, 4]))


@pytest.mark.parametrize(
    ("args", "options", "message"),
    [
        (([1, 2], [1]), {"variant": "edge"}, r"\bvariant\b.*'edge'"),
        (([1, 2], [1]), {"sigma": 0}, r"\bsigma\b.*\b0\b"),
        (([1, 2], [1]), {"sigma": float("inf")}, r"\bsigma\b.*inf"),
        (([1, 2], [1]), {"sigma": "wide"}, r"\bsigma\b.*'wide'"),
        ((np.zeros((2, 3), dtype=bool), [1]), {}, r"\bmusic_beats\b.*one-hot.*\(2, 3\)"),
        (([1, 2], np.zeros((2, 2))), {}, r"\bmotion_beats\b.*\(2, 2\)"),
        (([1, 2], ["a"]), {}, r"\bmotion_beats\b"),
        (([1, np.nan], [1]), {}, r"\bmusic_beats\b.*NaN"),
    ],
)
def test_bas_bad_input_is_named(args, options, message):
    with pytest.raises(ParameterError, match=message):
        beat_align_score(*args, **options)


# --- PFC ------------------------------------------------------------------------------------------

def _pfc_clip(up: int) -> np.ndarray:
    """Four frames at 10 FPS whose PFC is worked out by hand (see the test)."""
    first, second = [axis for axis in range(3) if axis != up]
    joints = np.zeros((4, 12, 3))
    # Root: horizontal accelerations 1 and 2 m/s^2; a downward acceleration (clamped away).
    joints[:, 0, first] = [0, 0, 0.01, 0.04]
    joints[:, 0, up] = [0, 0, -0.01, -0.04]
    # Horizontal steps of frames 1->2 and 2->3: left ankle (0.2, 0.3), left toe (0.1, 0.4),
    # right ankle (0.3, 0), right toe (0.4, 0.2); vertical foot motion does not count.
    joints[:, 7, first] = [0, 0, 0.2, 0.5]
    joints[:, 10, second] = [0, 0, 0.1, 0.5]
    joints[:, 8, second] = [0, 0, 0.3, 0.3]
    joints[:, 11, first] = [0, 0, 0.4, 0.6]
    joints[:, [7, 8, 10, 11], up] = [[0.0] * 4, [0.5] * 4, [0.0] * 4, [1.0] * 4]
    return joints


@pytest.mark.parametrize(("up_axis", "up"), [("x", 0), ("y", 1), ("z", 2)])
def test_pfc_closed_form(up_axis, up):
    from motionkit.metrics import pfc

    # Per frame: min(left) * min(right) * |a| / max |a| = (0.1 * 0.3 * 0.5, 0.3 * 0 * 1);
    # mean 0.0075, times 10^4.
    assert pfc(_pfc_clip(up), fps=10, up_axis=up_axis) == pytest.approx(75.0, rel=1e-9)


def test_pfc_accelerations_are_per_second_squared():
    from motionkit.metrics import pfc

    # At 20 FPS the same positions have 4x the accelerations; only their ratio enters.
    assert pfc(_pfc_clip(1), fps=20, up_axis="y") == pytest.approx(75.0, rel=1e-9)


def test_pfc_upward_root_acceleration_counts():
    from motionkit.metrics import pfc

    joints = _pfc_clip(1)
    # Upward root acceleration 3 m/s^2 on the second frame: |a| = (1, sqrt(4 + 9)).
    joints[:, 0, 1] = [0, 0, 0, 0.03]
    value = pfc(joints, fps=10, up_axis="y")
    assert value == pytest.approx(1e4 * (0.1 * 0.3 * 1 / np.sqrt(13)) / 2, rel=1e-9)


def test_pfc_without_root_acceleration_is_nan_with_a_warning():
    from motionkit.metrics import pfc

    joints = _pfc_clip(1)
    joints[:, 0] = 0.0
    with pytest.warns(RuntimeWarning, match="never accelerates"):
        assert np.isnan(pfc(joints, fps=30, up_axis="y"))


@pytest.mark.parametrize(
    ("joints", "options", "message"),
    [
        (np.zeros((4, 12, 3)), {"fps": 30, "up_axis": "w"}, r"\bup_axis\b.*'w'"),
        (np.zeros((4, 11, 3)), {"fps": 30, "up_axis": "y"}, r"\b12\b"),
        (np.zeros((2, 12, 3)), {"fps": 30, "up_axis": "y"}, r"\b3\b"),
        (np.zeros((4, 12, 3)), {"fps": 0, "up_axis": "y"}, r"\bfps\b"),
    ],
)
def test_pfc_bad_input_is_refused(joints, options, message):
    from motionkit.metrics import pfc

    with pytest.raises(ParameterError, match=message):
        pfc(joints, **options)
