"""Pins for the round-5 mutation survivors of ``motionkit.metrics.face``.

Every expected value is a closed form worked out by hand on a few numbers built
here, or the validators' documented messages in full; none is computed by the
function under test.
"""

import re

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.metrics.face import FaceTotals, face_lvd, face_mse


def _refused(message, function, *args, **kwargs):
    with pytest.raises(ParameterError, match="^" + re.escape(message) + "$"):
        function(*args, **kwargs)


OVERFLOW = ("{} overflowed to a non-finite value; the inputs are too large (or the frame rate too high) "
            "for float arithmetic")


# ---- face_mse / face_lvd: the clip lists -------------------------------------------------------

def test_clip_list_refusals_name_preds_and_gts():
    clip = [np.zeros((2, 3))]
    _refused("preds must be a sequence of per-clip arrays, got str", face_mse, "ab", clip)
    _refused("gts must be a sequence of per-clip arrays, got str", face_mse, clip, "ab")
    _refused("preds must be a sequence of per-clip arrays, got int", face_lvd, 3, clip)
    _refused("gts must be a sequence of per-clip arrays, got int", face_lvd, clip, 3)


def test_no_clips_and_unmatched_clip_counts_are_refused():
    _refused("face metrics need matching pred and gt clips, got 0 and 0", face_mse, [], [])
    _refused("face metrics need matching pred and gt clips, got 0 and 0", face_lvd, [], [])
    # One pred clip, two gt clips: zip() would silently score one pair.
    _refused("face metrics need matching pred and gt clips, got 1 and 2", face_mse,
             [np.zeros((2, 1))], [np.zeros((2, 1)), np.ones((2, 1))])


# ---- FaceTotals.add: shapes and names ----------------------------------------------------------

def test_block_value_refusals_name_pred_and_gt():
    text, numbers = np.array([["a"]]), np.zeros((1, 1))
    _refused("pred must be an array of real numbers, got dtype <U1", FaceTotals().add, text, numbers)
    _refused("gt must be an array of real numbers, got dtype <U1", FaceTotals().add, numbers, text)
    nan = np.array([[0.0, 1.0], [2.0, np.nan]])
    _refused("pred contains NaN or inf values (1 entries, first at index (1, 1)); expected finite numbers",
             FaceTotals().add, nan, np.zeros((2, 2)))
    _refused("gt contains NaN or inf values (1 entries, first at index (1, 1)); expected finite numbers",
             FaceTotals().add, np.zeros((2, 2)), nan)


@pytest.mark.parametrize("pred_shape, gt_shape", [
    ((3,), (3,)),        # one axis only: not (n, C)
    ((0, 2), (0, 2)),    # no frames
    ((2, 3), (2, 4)),    # 2-D, different widths
    ((2, 3), (3, 3)),    # 2-D, different lengths
])
def test_block_shape_refusals(pred_shape, gt_shape):
    _refused(f"pred and gt blocks must have the same shape (n >= 1, C), got {pred_shape} and {gt_shape}",
             FaceTotals().add, np.zeros(pred_shape), np.zeros(gt_shape))


def test_vertex_blocks_are_flattened_per_frame():
    # (2, 2, 3): C = 6 per frame; pred - gt = 1 on one coordinate of frame 1 only.
    pred, gt = np.zeros((2, 2, 3)), np.zeros((2, 2, 3))
    pred[1, 1, 2] = 1.0
    assert face_mse([pred], [gt]) == 1.0 / 12  # 1 / (T C) = 1 / (2 * 6)
    assert face_lvd([pred], [gt]) == 1.0 / 12
    assert face_lvd([pred], [gt], per_difference=True) == 1.0 / 6


def test_coordinates_refusals():
    _refused("coordinates (2) must be at least the block's 3", FaceTotals().add,
             np.zeros((2, 3)), np.zeros((2, 3)), coordinates=2)
    totals = FaceTotals()
    totals.add(np.zeros((2, 3)), np.zeros((2, 3)))
    _refused("every clip must have 3 coordinates, got 4", totals.add, np.zeros((2, 4)), np.zeros((2, 4)))


def test_a_first_block_cannot_continue():
    _refused("continues=True needs a previous block of the same clip", FaceTotals().add,
             np.zeros((2, 1)), np.zeros((2, 1)), continues=True)


def test_merge_refuses_other_coordinates():
    three, four = FaceTotals(), FaceTotals()
    three.add(np.zeros((2, 3)), np.zeros((2, 3)))
    four.add(np.zeros((2, 4)), np.zeros((2, 4)))
    _refused("every clip must have 3 coordinates, got 4", three.merge, four)


# ---- mse / lvd: empty totals, zero coordinates, overflow ---------------------------------------

def test_empty_totals_are_refused():
    _refused("no frames (or no coordinates) were added", FaceTotals().mse)
    _refused("LVD needs clips of at least 2 frames (and at least one coordinate)", FaceTotals().lvd)


def test_frames_without_coordinates_are_refused():
    # Two frames of zero coordinates: frames = 2 but coordinates = 0, so "no coordinates" alone refuses.
    totals = FaceTotals()
    totals.add(np.zeros((2, 0)), np.zeros((2, 0)))
    assert totals.frames == 2 and totals.coordinates == 0
    _refused("no frames (or no coordinates) were added", totals.mse)
    _refused("LVD needs clips of at least 2 frames (and at least one coordinate)", totals.lvd)


def test_overflow_is_named_and_quiet_under_raise():
    # (1e308 - (-1e308))^2 overflows; the frame differences -2e308 overflow to -inf and
    # -inf - (-inf) is invalid (NaN): both are ignored in add() and named by mse() / lvd().
    huge = np.array([[1e308], [-1e308]])
    with np.errstate(all="raise"):
        totals = FaceTotals()
        totals.add(huge, -huge)
        _refused(OVERFLOW.format("face_mse (values too large)"), totals.mse)
        motion = FaceTotals()
        motion.add(huge, huge)  # squared error 0; motion |(-inf) - (-inf)| = NaN
        assert motion.mse() == 0.0
        _refused(OVERFLOW.format("face_lvd (values too large)"), motion.lvd)
        _refused(OVERFLOW.format("face_lvd (values too large)"), motion.lvd, per_difference=True)
