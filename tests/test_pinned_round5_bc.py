"""Pins for the round-5 mutation survivors of ``motionkit.metrics.beat_consistency``.

Every expected value comes from a closed form (a joint moving at a constant
speed), scipy's ``argrelextrema`` on an array built here, or the validators'
documented messages; none is computed by the function under test.
"""

import math
import os
import re

import numpy as np
import pytest
from scipy.signal import argrelextrema

from motionkit import ParameterError
from motionkit.metrics.beat_consistency import beat_consistency, motion_speed, speech_motion_beats

# mutmut calls every function through a trampoline, one stack frame deeper: the warning then
# points into mutmut, and the stacklevel mutants are listed as equivalent (docs/mutation_testing.md).
UNDER_MUTMUT = bool(os.environ.get("MUTANT_UNDER_TEST"))


def _line(x):
    """(T, 1, 3) positions moving along x through ``x``."""
    x = np.asarray(x, dtype=np.float64)
    return np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)[:, None, :]


def _refused(message, function, *args, **kwargs):
    with pytest.raises(ParameterError, match="^" + re.escape(message) + "$"):
        function(*args, **kwargs)


# Forward speeds 5 4 3 2 3 4 5 (fps 1): one minimum, of speed exactly 2, at frame 3.
STEPS = np.array([5.0, 4.0, 3.0, 2.0, 3.0, 4.0, 5.0])
VALLEY = _line(np.concatenate([[0.0], np.cumsum(STEPS)]))


# ---- motion_speed -------------------------------------------------------------------------------

def test_default_fps_is_30_central_and_forward():
    positions = _line(0.5 * np.arange(6))  # 0.5 per frame
    assert np.allclose(motion_speed(positions), 15.0, rtol=0, atol=1e-12)
    assert np.allclose(motion_speed(positions, velocity="forward"), 15.0, rtol=0, atol=1e-12)
    forward = motion_speed(positions, fps=10.0, velocity="forward")
    assert forward.shape == (5, 1) and np.allclose(forward, 5.0, rtol=0, atol=1e-12)


def test_speeds_are_float64_for_float32_and_int_input():
    assert motion_speed(_line(np.arange(4)).astype(np.float32)).dtype == np.float64
    assert motion_speed(_line(np.arange(4)).astype(np.int64)).dtype == np.float64


def test_two_frames_are_enough_one_is_refused():
    two = motion_speed(_line([0.0, 2.0]), fps=1.0)
    assert np.array_equal(two, [[2.0], [2.0]])
    _refused("positions must have at least 2 frames, got shape (1, 1, 3)", motion_speed, _line([0.0]))


def test_motion_speed_refusals_name_their_argument():
    _refused("velocity must be one of ('central', 'forward'), got 'x'", motion_speed, VALLEY, velocity="x")
    _refused("positions must have shape (T, J, 3), got (4, 2)", motion_speed, np.zeros((4, 2)))


@pytest.mark.skipif(np.finfo(np.longdouble).max <= np.finfo(np.float64).max, reason="longdouble is float64 here")
def test_longdouble_positions_that_overflow_float64_are_named():
    positions = np.full((2, 1, 3), np.longdouble("1e400"))
    with np.errstate(over="ignore"):
        _refused("positions contains NaN or inf values (6 entries, first at index (0, 0, 0)); expected finite numbers",
                 motion_speed, positions)


# ---- speech_motion_beats ------------------------------------------------------------------------

def test_threshold_is_strict_at_an_exact_tie():
    common = dict(fps=1.0, speed_scale=1.0, joints=(0,), order=1, velocity="forward")
    assert speech_motion_beats(VALLEY, threshold=2.0, **common)[0].tolist() == []
    assert speech_motion_beats(VALLEY, threshold=1.999, **common)[0].tolist() == [3]


def test_fps_and_velocity_reach_the_speed():
    # Forward speeds at fps 1 are 5 4 3 2 ...: the minimum (2) passes 1.5 only at fps 1, its
    # central-difference speed is 2.5 at frame 3 and 2.5 at frame 4 (no strict minimum).
    common = dict(speed_scale=1.0, joints=(0,), order=1)
    assert speech_motion_beats(VALLEY, fps=1.0, threshold=1.5, velocity="forward", **common)[0].tolist() == [3]
    assert speech_motion_beats(VALLEY, fps=0.5, threshold=1.5, velocity="forward", **common)[0].tolist() == []
    central = np.gradient(np.concatenate([[0.0], np.cumsum(STEPS)]))
    expected = argrelextrema(central, np.less, order=1)[0]
    assert speech_motion_beats(VALLEY, fps=1.0, threshold=1.5, **common)[0].tolist() == expected.tolist()
    assert expected.tolist() != [3]


def test_default_start_is_zero_and_beats_are_int64():
    beats = speech_motion_beats(VALLEY, fps=1.0, speed_scale=1.0, joints=(0,), order=1, velocity="forward",
                                threshold=1.0)
    assert beats[0].tolist() == [3] and beats[0].dtype == np.int64
    explicit = speech_motion_beats(VALLEY, fps=1.0, speed_scale=1.0, joints=(0,), order=1, velocity="forward",
                                   threshold=1.0, start=0)
    assert explicit[0].tolist() == [3]
    empty = speech_motion_beats(VALLEY, fps=1.0, speed_scale=1.0, joints=(0,), order=1, stop=0)
    assert len(empty) == 1 and empty[0].size == 0 and empty[0].dtype == np.int64


def test_no_scored_joints_is_an_empty_list():
    # One joint in the motion: "no joint" must not be read as joint 1 (or as a max() of nothing).
    assert speech_motion_beats(VALLEY, joints=()) == []
    assert speech_motion_beats(VALLEY, joints=[]) == []


def test_last_joint_is_scored_one_past_is_refused():
    assert len(speech_motion_beats(VALLEY, joints=(0,))) == 1
    _refused("joint 1 is scored but the motion has 1 joints", speech_motion_beats, VALLEY, joints=(1,))


def test_speech_motion_beats_refusals_name_their_argument():
    _refused("joint index must be an integer >= 0, got -1", speech_motion_beats, VALLEY, joints=(-1,))
    _refused("start must be an integer >= 0, got -1", speech_motion_beats, VALLEY, joints=(0,), start=-1)
    _refused("stop must be an integer >= 0, got -1", speech_motion_beats, VALLEY, joints=(0,), stop=-1)
    _refused("order must be an integer >= 1, got 0", speech_motion_beats, VALLEY, joints=(0,), order=0)


def test_speed_scale_refusals():
    _refused("speed scale must be a number or one value per joint, got shape (1, 1)",
             speech_motion_beats, VALLEY, joints=(0,), speed_scale=[[1.0]])
    _refused("speed scale contains NaN or inf values (1 entries, first at index (0,)); expected finite numbers",
             speech_motion_beats, VALLEY, joints=(0,), speed_scale=[np.nan])
    _refused("speed scales must be > 0", speech_motion_beats, VALLEY, joints=(0,), speed_scale=0.0)
    _refused("speed scales must be > 0", speech_motion_beats, VALLEY, joints=(0,), speed_scale=[-1.0])


def test_a_speed_scale_beyond_int64_is_a_number():
    # 10**20 does not fit int64 (numpy would make it an object array): taken as the float 1e20,
    # every normalised speed is ~1e-19, so no beat passes the 0.10 threshold.
    common = dict(fps=1.0, joints=(0,), order=1, velocity="forward")
    assert speech_motion_beats(VALLEY, speed_scale=10**20, **common)[0].tolist() == []
    assert speech_motion_beats(VALLEY, speed_scale=1, **common)[0].tolist() == [3]


def test_motionless_clip_divides_zero_by_zero_quietly():
    still = np.zeros((20, 1, 3))
    with np.errstate(all="raise"):
        beats = speech_motion_beats(still, joints=(0,))
    assert len(beats) == 1 and beats[0].size == 0


# ---- beat_consistency ---------------------------------------------------------------------------

def _warns_here(message):
    return pytest.warns(RuntimeWarning, match="^" + re.escape(message) + "$")


def test_no_onsets_warns_at_the_caller_and_is_nan():
    message = "beat consistency undefined (no speech onsets: the reference divides by zero); NaN"
    with _warns_here(message) as record:
        value = beat_consistency([], [[30]])
    assert math.isnan(value)
    assert [w.filename for w in record] == [__file__] or UNDER_MUTMUT


def test_no_joint_with_beats_warns_at_the_caller_and_is_nan():
    message = "beat consistency undefined (no scored joint has a motion beat); NaN"
    with _warns_here(message) as record:
        value = beat_consistency([1.0], [[], []], empty="skip")
    assert math.isnan(value)
    assert [w.filename for w in record] == [__file__] or UNDER_MUTMUT


def test_two_dimensional_onsets_and_beats_are_flattened():
    # onsets 1 s and 3 s, beats at 1 s and 2 s: d = 0 and 1 s -> (1 + exp(-1 / 0.18)) / 2
    expected = (1.0 + math.exp(-1.0 / (2 * 0.3**2))) / 2
    assert beat_consistency([[1.0], [3.0]], [[[30], [60]]]) == pytest.approx(expected, rel=1e-12)
    assert beat_consistency([1.0, 3.0], [[[30], [60]]]) == pytest.approx(expected, rel=1e-12)


def test_beat_consistency_refusals_name_their_argument():
    _refused("empty must be one of ('zero', 'skip'), got 'x'", beat_consistency, [1.0], [[30]], empty="x")
    _refused("sigma must be a positive number, got 0", beat_consistency, [1.0], [[30]], sigma=0)
    _refused("onsets must be an array of real numbers, got dtype <U1", beat_consistency, ["a"], [[30]])
    _refused("motion_beats[0] must be an array of real numbers, got dtype <U1", beat_consistency, [1.0], [["a"]])
    _refused("motion_beats must be a sequence of per-clip arrays, got str", beat_consistency, [1.0], "ab")
    _refused("motion_beats[1] contains NaN or inf values (1 entries, first at index (0,)); expected finite numbers",
             beat_consistency, [1.0], [[30], [np.nan]])


def test_huge_distances_overflow_quietly_to_a_miss():
    # (1e200 s)^2 overflows to inf: exp(-inf) = 0, one joint of two hits exactly -> 0.5.
    with np.errstate(all="raise"):
        assert beat_consistency([1e200], [[0], [30 * 1e200]]) == 0.5


def test_an_exact_hit_with_a_vanishing_sigma_is_nan_not_an_error():
    # sigma = 1e-200: 2 sigma^2 underflows to 0, and d = 0 gives 0 / 0 (invalid) -> NaN, raised by nobody.
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        value = beat_consistency([1.0], [[30]], sigma=1e-200)
    assert math.isnan(value)
