"""Pins of the co-speech metrics' survivors (issue 24's metrics; issue 25): L1div's ``center="set"``
option worked out by hand, its (T, J, 3) and one-frame inputs, and every refusal's message."""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.metrics.l1div import l1_diversity


def test_l1div_set_centre_by_hand():
    first = np.array([[0.0, 10.0], [2.0, 10.0]])
    second = np.array([[4.0, 20.0], [6.0, 20.0]])
    # Each clip's own mean pose (reference): |0-1|+|2-1| + |4-5|+|6-5| = 4 over 4 frames.
    assert l1_diversity([first, second]) == 1.0
    # One mean pose (3, 15) over all frames: (3+1+1+3) + (5+5+5+5) = 28 over 4 frames.
    assert l1_diversity([first, second], center="set") == 7.0


def test_l1div_of_joint_arrays_and_single_frames():
    clip = np.arange(12.0).reshape(2, 2, 3)  # (T, J, 3): the two frames differ by 6 at each of 6 coords
    assert l1_diversity([clip]) == 6 * 3.0 * 2 / 2
    assert l1_diversity([np.array([[1.0, 2.0]])]) == 0.0  # one frame: its own mean


def test_l1div_overflow_is_its_own_error_under_raising_errstate():
    huge = np.array([[1e308], [-1e308]])
    with np.errstate(all="raise"):
        for center in ("clip", "set"):
            with pytest.raises(ParameterError) as error:
                l1_diversity([huge], center=center)
            assert str(error.value) == ("l1_diversity (positions too large) overflowed to a non-finite value; the "
                                        "inputs are too large (or the frame rate too high) for float arithmetic")


@pytest.mark.parametrize(("clips", "options", "message"), [
    ([np.zeros((2, 2))], {"center": "mean"}, "center must be one of ('clip', 'set'), got 'mean'"),
    ([np.zeros((2, 2)), np.array([["a", "b"]])], {}, "clips[1] must be an array of real numbers, got dtype <U1"),
    ([], {}, "l1_diversity needs at least one clip"),
    ("abc", {}, "clips must be a sequence of per-clip arrays, got str"),
    ([np.zeros((1, 2)), np.zeros((0, 2))], {}, "clips[1] must have shape (T, D) or (T, J, 3) with T >= 1, got (0, 2)"),
    ([np.zeros(3)], {}, "clips[0] must have shape (T, D) or (T, J, 3) with T >= 1, got (3,)"),
    ([np.zeros((2, 0))], {}, None),
    ([np.array([[0.0, 1.0]]), np.array([[np.nan, 0.0]])], {},
     "clips[1] contains NaN or inf values (1 entries, first at index (0, 0)); expected finite numbers"),
])
def test_l1div_refusals(clips, options, message):
    if message is None:  # no coordinates: T >= 1 frames of nothing deviate by nothing
        assert l1_diversity(clips, **options) == 0.0
        return
    with pytest.raises(ParameterError) as error:
        l1_diversity(clips, **options)
    assert str(error.value) == message
