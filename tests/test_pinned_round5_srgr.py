"""Pins for the round-5 mutation survivors of ``motionkit.metrics.srgr``.

Every expected value is worked out by hand from the documented formula
``rate = sum_t sum_j [d_tj < threshold] w_t / 0.165 / (T J)`` (BEAT's semantic
weights, EMAGE's 0.165 scale), on joints placed at exact binary distances, or
comes from the validators' documented messages; none is computed by the
function under test.
"""

import os
import re

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.metrics.srgr import srgr, srgr_rate

OVERFLOW = "overflowed to a non-finite value; the inputs are too large (or the frame rate too high) for float arithmetic"
#: Largest weight whose rate w / 0.165 of a 1-frame, 1-joint clip is finite (~1.70e308).
BIG = 2.8e307

# mutmut calls every function through a trampoline, one stack frame deeper: the warning then
# points into mutmut, and the stacklevel mutants are listed as equivalent (docs/mutation_testing.md).
UNDER_MUTMUT = bool(os.environ.get("MUTANT_UNDER_TEST"))


def _at(x, frames=1):
    """(frames, 1, 3) positions at (x, 0, 0)."""
    positions = np.zeros((frames, 1, 3))
    positions[:, 0, 0] = x
    return positions


def _refused(message, function, *args, **kwargs):
    with pytest.raises(ParameterError, match="^" + re.escape(message) + "$"):
        function(*args, **kwargs)


# ---- srgr_rate: the formula ---------------------------------------------------------------------

def test_a_single_position_is_scored():
    assert srgr_rate(_at(0.0), _at(0.0)) == 1.0
    assert srgr_rate(_at(1.0), _at(0.0)) == 0.0


def test_threshold_is_strict_at_an_exact_tie_for_both_distances():
    gt = np.zeros((2, 1, 3))
    pred = np.array([[[0.5, 0.0, 0.0]], [[0.25, 0.25, 0.0]]])  # L2 0.5 / ~0.354, L1 0.5 / 0.5
    assert srgr_rate(pred, gt, threshold=0.5) == 0.5
    assert srgr_rate(pred, gt, threshold=0.5, distance="l1") == 0.0
    assert srgr_rate(pred, gt, threshold=0.5000001, distance="l1") == 1.0


def test_two_dimensional_weights_are_flattened():
    # one frame recalled (weight 0.33), one missed: 0.33 / 0.165 / 2 = 1
    pred, gt = np.stack([_at(0.0)[0], _at(1.0)[0]]), np.zeros((2, 1, 3))
    assert srgr_rate(pred, gt, semantic=np.array([[0.33], [0.7]])) == pytest.approx(1.0, abs=1e-15)


def test_zero_mean_weight_warns_with_the_callers_filename_and_returns_nan():
    with pytest.warns(RuntimeWarning) as caught:
        value = srgr_rate(np.zeros((2, 1, 3)), np.zeros((2, 1, 3)), semantic=[0.0, 0.0], scale="weights")
    assert np.isnan(value)
    assert [str(w.message) for w in caught] == ["SRGR undefined: the clip's mean semantic weight is not > 0; NaN"]
    assert caught[0].category is RuntimeWarning
    assert caught[0].filename == __file__ or UNDER_MUTMUT


# ---- srgr_rate: refusals name their argument ----------------------------------------------------

def test_option_refusals():
    pos = np.zeros((2, 1, 3))
    _refused("distance must be one of ('l2', 'l1'), got 'x'", srgr_rate, pos, pos, distance="x")
    _refused("scale must be one of ('reference', 'weights'), got 'x'", srgr_rate, pos, pos, scale="x")
    _refused("threshold must be a positive number, got 0.0", srgr_rate, pos, pos, threshold=0.0)


def test_position_refusals():
    pos, bad = np.zeros((2, 1, 3)), np.zeros((2, 1, 3))
    bad[1, 0, 2] = np.nan
    finite = "contains NaN or inf values (1 entries, first at index (1, 0, 2)); expected finite numbers"
    _refused("pred " + finite, srgr_rate, bad, pos)
    _refused("gt " + finite, srgr_rate, pos, bad)
    _refused("pred must have shape (T, J, 3), got (4, 2)", srgr_rate, np.zeros((4, 2)), pos)
    _refused("gt must have shape (T, J, 3), got (4, 2)", srgr_rate, pos, np.zeros((4, 2)))


def test_semantic_refusals():
    pos = np.zeros((2, 1, 3))
    _refused("semantic must be an array of real numbers, got dtype <U1", srgr_rate, pos, pos, semantic=["a", "b"])
    _refused("semantic contains NaN or inf values (1 entries, first at index (1,)); expected finite numbers",
             srgr_rate, pos, pos, semantic=[0.2, np.inf])


# ---- srgr_rate: quiet overflow under a raising errstate -----------------------------------------

def test_overflowing_distance_is_simply_not_recalled():
    with np.errstate(all="raise"):
        assert srgr_rate(_at([1e308, 0.0], 2), _at([-1e308, 0.0], 2)) == 0.5
        assert srgr_rate(_at([1e308, 0.0], 2), _at([-1e308, 0.0], 2), distance="l1") == 0.5


def test_overflowing_weights_are_refused_not_raised():
    message = "srgr_rate (semantic weights too large) " + OVERFLOW
    pred, gt = _at([0.0, 1.0], 2), np.zeros((2, 1, 3))
    with np.errstate(all="raise"):
        # 1e308 / 0.165 overflows to inf (over); the missed frame's 0 * inf is NaN (invalid)
        _refused(message, srgr_rate, pred, gt, semantic=[1e308, 1e308])
        _refused(message, srgr_rate, pred, _at([0.0, 0.0], 2), semantic=[1e308, 0.1])


# ---- srgr: the set ------------------------------------------------------------------------------

def test_options_reach_every_clip_and_clips_are_frame_weighted():
    # clip 1 (1 frame) at 0.3 m: recalled only with threshold 0.5; clip 2 (3 frames) at 0: always
    preds, gts = [_at(0.3), _at(0.0, 3)], [_at(0.0), _at(0.0, 3)]
    assert srgr(preds, gts, threshold=0.5) == 1.0
    assert srgr(preds, gts) == 0.75


def test_set_refusals_name_their_argument():
    pos = [np.zeros((2, 1, 3))]
    _refused("preds must be a sequence of per-clip arrays, got str", srgr, "x", pos)
    _refused("gts must be a sequence of per-clip arrays, got str", srgr, pos, "x")
    _refused("semantics must be a sequence of per-clip arrays, got str", srgr, pos, pos, semantics="x")


def test_set_count_mismatches():
    pos = np.zeros((2, 1, 3))
    _refused("srgr needs as many gt clips and weights as clips, got 2 clips, 1 gt, 2 weights", srgr, [pos, pos], [pos])
    _refused("srgr needs as many gt clips and weights as clips, got 0 clips, 0 gt, 0 weights", srgr, [], [])
    _refused("srgr needs as many gt clips and weights as clips, got 1 clips, 1 gt, 2 weights",
             srgr, [pos], [pos], semantics=[[1, 1], [1, 1]])


def test_set_overflow_is_refused_not_raised():
    # each 1-frame clip scores +-BIG / 0.165 (~ +-1.70e308), finite alone
    one, message = _at(0.0), "srgr " + OVERFLOW
    with np.errstate(all="raise"):
        _refused(message, srgr, [one, one], [one, one], semantics=[[BIG], [BIG]])  # sum overflows (over)
        # numpy's 8-way pairwise sum adds (+inf) + (-inf): NaN (invalid)
        weights = [[BIG], [BIG], [-BIG], [-BIG], [0.0], [0.0], [0.0], [0.0]]
        _refused(message, srgr, [one] * 8, [one] * 8, semantics=weights)
