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


@pytest.mark.parametrize("rows", ["overflow", "inf_minus_inf"])
def test_l1div_overflow_is_its_own_error_under_raising_errstate(rows):
    if rows == "overflow":
        huge = np.array([[1e308], [-1e308]])
    else:  # numpy's 8-way unrolled sum meets +inf and -inf partial sums: an invalid operation
        huge = np.zeros((16, 1))
        huge[[0, 8]], huge[[1, 9]] = 1e308, -1e308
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


def test_fgd_of_two_rank_one_sets_by_hand():
    from motionkit.metrics.fgd import fgd

    # Two rows each: means (1, 3) and (2, 1), |diff|^2 = 5; covariances (ddof 1) [[2, 4], [4, 8]] = u u^T
    # and [[2, 2], [2, 2]] = w w^T with u = (sqrt 2, sqrt 8), w = (sqrt 2, sqrt 2): traces 10 + 4, and
    # tr sqrt(S1 S2) = u.w = 6 (one non-zero eigenvalue, (u.w)^2).  5 + 14 - 2 * 6 = 7.
    pred = np.array([[0.0, 1.0], [2.0, 5.0]])
    gt = np.array([[1.0, 0.0], [3.0, 2.0]])
    assert fgd(pred, gt, eps=0.0) == pytest.approx(7.0, abs=1e-12)


@pytest.mark.parametrize(("pred", "gt", "options", "message"), [
    (np.zeros((1, 3)), np.zeros((5, 3)), {}, "pred must have at least 2 rows and 1 column, got shape (1, 3)"),
    (np.zeros((5, 3)), np.zeros((1, 3)), {}, "gt must have at least 2 rows and 1 column, got shape (1, 3)"),
    (np.zeros((5, 3)), np.zeros((5, 3)), {"eps": "x"}, "eps must be a number >= 0, got 'x'"),
    (np.zeros((5, 3)), np.zeros((5, 3)), {"eps": -1.0}, "eps must be a number >= 0, got -1.0"),
    (np.array([[1e200, 0.0], [-1e200, 1.0]]), np.zeros((5, 2)), {},
     "pred features are too large for a covariance (largest |value| 1e+200); normalise them first (normalize_by)"),
])
def test_fgd_refusals(pred, gt, options, message):
    from motionkit.metrics.fgd import fgd

    with np.errstate(all="raise"):
        with pytest.raises(ParameterError) as error:
            fgd(pred, gt, **options)
    assert str(error.value) == message


def test_fgd_overflow_in_the_distance_is_its_own_error():
    from motionkit.metrics.fgd import fgd

    # Finite means and covariances (the rows are equal: covariance 0), but |mu1 - mu2|^2 = 1e400.
    with np.errstate(all="raise"):
        with pytest.raises(ParameterError) as error:
            fgd(np.full((2, 1), 1e200), np.zeros((2, 1)), eps=0.0)
    assert str(error.value) == ("fgd (features too large for a covariance) overflowed to a non-finite value; the "
                                "inputs are too large (or the frame rate too high) for float arithmetic")
