"""Overflow guards, floating-point error handling and messages of the metrics (issue 16, round 3).

The metrics silence numpy's overflow / invalid warnings where huge (finite)
inputs overflow, and raise a ParameterError naming the metric instead.  The
tests below give inputs that do raise those floating-point conditions, with
numpy's default handling (warn) and warnings turned into errors, so a metric
that leaked a RuntimeWarning fails them.  Which conditions an input raises is
plain IEEE arithmetic, stated at each input:

- ``1.7e308 + 1.7e308`` overflows; numpy sums a contiguous run of >= 8 values
  in 8 interleaved partial sums, so ``[a, -a, 0 x 6, a, -a, 0 x 6]`` with
  ``a = 1.7e308`` overflows to ``+inf`` in one partial sum and ``-inf`` in the
  next, and adding them is an invalid operation (NaN);
- ``(1e200)^2`` overflows; ``1.5e308 - (-1.5e308)`` overflows.

Messages are matched in full (``^...$``).
"""

from __future__ import annotations

import contextlib
import warnings

import numpy as np
import pytest

from motionkit import ParameterError

BIG = 1.7e308
#: Overflows in numpy's summation to +inf and -inf, then NaN (see the module docstring).
OPPOSITE_OVERFLOWS = np.array([BIG, -BIG, 0, 0, 0, 0, 0, 0, BIG, -BIG, 0, 0, 0, 0, 0, 0])
OVERFLOWED = (r" overflowed to a non-finite value; the inputs are too large \(or the frame rate too high\) "
              r"for float arithmetic$")


@contextlib.contextmanager
def _strict():
    """numpy's default floating-point error handling (warn), every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(over="warn", invalid="warn", divide="warn"):
            yield


def _overflows(what: str) -> str:
    return "^" + what + OVERFLOWED


# --- diversity ------------------------------------------------------------------------------------

DIVERSITY = r"diversity \(features too large for a Euclidean distance\)"


def test_diversity_of_all_pairs_overflowing_raises_its_error():
    from motionkit.metrics import diversity

    # Every pair distance is >= 1e200, whose square overflows: +inf.
    with _strict(), pytest.raises(ParameterError, match=_overflows(DIVERSITY)):
        diversity([[1e200], [-1e200], [0.0]])


def test_diversity_of_sampled_pairs_overflowing_raises_its_error_without_warnings():
    from motionkit.metrics import diversity

    feats = [[1.5e308], [-1.5e308]]
    # The reference's draws for RandomState(0): two different rows in each pair, whose difference overflows.
    state = np.random.RandomState(0)
    first, second = state.choice(2, 2, replace=False), state.choice(2, 2, replace=False)
    assert np.all(first != second)
    with _strict(), pytest.raises(ParameterError, match=_overflows(DIVERSITY)):
        diversity(feats, n_pairs=2, rng=np.random.RandomState(0))


# --- FID, Fréchet distance, normalize_by --------------------------------------------------------------

SMALL = np.array([[0.0, 1.0], [1.0, -3.0], [2.0, 2.0]])  # largest |value| 3
#: Mean 0 (finite) in the first column, but its squared deviations (1e400) overflow the covariance.
HUGE_SPREAD = np.array([[1e200, 0.0], [-1e200, 1.0], [0.0, 2.0]])


@pytest.mark.parametrize(("pred", "gt", "name"), [(np.zeros((1, 3)), np.zeros((4, 3)), "pred"),
                                                   (np.zeros((4, 3)), np.zeros((1, 3)), "gt")])
def test_fid_needs_two_samples_per_set(pred, gt, name):
    from motionkit.metrics import fid

    with pytest.raises(ParameterError, match=rf"^{name} must have at least 2 rows and 1 column, got shape \(1, 3\)$"):
        fid(pred, gt)


@pytest.mark.parametrize(("pred", "gt", "name"), [(HUGE_SPREAD, SMALL, "pred"), (SMALL, HUGE_SPREAD, "gt")])
def test_fid_names_the_set_whose_covariance_overflows_and_its_largest_value(pred, gt, name):
    from motionkit.metrics import fid

    message = (rf"^{name} features are too large for a covariance \(largest \|value\| 1e\+200\); "
               r"normalise them first \(normalize_by\)$")
    with _strict(), pytest.raises(ParameterError, match=message):
        fid(pred, gt)


def test_fid_of_a_mean_that_sums_to_nan_raises_without_warnings():
    from motionkit.metrics import fid

    message = (r"^pred features are too large for a covariance \(largest \|value\| 1\.7e\+308\); "
               r"normalise them first \(normalize_by\)$")
    with _strict(), pytest.raises(ParameterError, match=message):
        fid(OPPOSITE_OVERFLOWS[:, None], np.arange(4.0)[:, None])


@pytest.mark.parametrize("position", range(4))
def test_frechet_distance_names_a_non_numeric_argument(position):
    from motionkit.metrics import frechet_distance

    args = [[0.0], [[1.0]], [0.0], [[1.0]]]
    args[position] = np.array(["x"]) if position % 2 == 0 else np.array([["x"]])
    name = ("mu1", "sigma1", "mu2", "sigma2")[position]
    with pytest.raises(ParameterError, match=rf"^{name} must be an array of real numbers, got dtype <U1$"):
        frechet_distance(*args)


def test_frechet_distance_of_zero_dimensions_is_refused():
    from motionkit.metrics import frechet_distance

    with pytest.raises(ParameterError, match=r"^means must have at least one dimension, got length 0$"):
        frechet_distance(np.zeros(0), np.zeros((0, 0)), np.zeros(0), np.zeros((0, 0)))


def test_frechet_distance_overflow_raises_its_error_without_warnings():
    from motionkit.metrics import frechet_distance

    # tr(S1) + tr(S2) = 1e308 + 1e308 overflows to inf; 2 tr((S1 S2)^1/2) = 2e308 is inf as well,
    # and inf - inf is an invalid operation (NaN).
    with _strict(), pytest.raises(ParameterError, match=_overflows("frechet_distance")):
        frechet_distance([0.0], [[1e308]], [0.0], [[1e308]])


@pytest.mark.parametrize(("eps", "shown"), [("small", "'small'"), (np.inf, "inf"), (0, "0.0"), (-1e-10, "-1e-10")])
def test_normalize_by_refuses_eps_that_is_not_a_small_positive_number(eps, shown):
    from motionkit.metrics import normalize_by

    with pytest.raises(ParameterError, match=rf"^eps must be a small positive number, got {shown}$"):
        normalize_by(SMALL, SMALL, eps=eps)


NORMALIZE = r"normalize_by \(features too large for their spread\)"


@pytest.mark.parametrize(
    ("gt", "pred"),
    [
        # gt's mean overflows to +inf / -inf and then NaN (overflow and invalid in the statistics).
        (OPPOSITE_OVERFLOWS[:, None], np.zeros((1, 1))),
        # gt spreads over 2e-100: (1e300 - mean) / (std + 1e-10) = 1e310 overflows in the division.
        (np.array([[0.0], [2e-100]]), np.array([[1e300]])),
        # gt's std overflows to inf; pred - mean = -1.7e308 - 3.3e307 overflows to -inf; -inf / inf is NaN.
        (np.array([[BIG], [-BIG], [1e308]]), np.array([[-BIG]])),
    ],
    ids=["nan-mean", "huge-ratio", "inf-over-inf"],
)
def test_normalize_by_overflow_raises_its_error_without_warnings(gt, pred):
    from motionkit.metrics import normalize_by

    with _strict(), pytest.raises(ParameterError, match=_overflows(NORMALIZE)):
        normalize_by(gt, pred)


# --- text-to-motion metrics ---------------------------------------------------------------------------

@pytest.mark.parametrize("side", ["a", "b"])
def test_distance_matrix_names_a_non_numeric_side(side):
    from motionkit.metrics.t2m import euclidean_distance_matrix

    strings, numbers = np.array([["x"]]), np.zeros((1, 1))
    args = (strings, numbers) if side == "a" else (numbers, strings)
    with pytest.raises(ParameterError, match=rf"^embeddings_{side} must be an array of real numbers, got dtype <U1$"):
        euclidean_distance_matrix(*args)


def test_matching_score_overflow_raises_its_error_without_warnings():
    from motionkit.metrics.t2m import matching_score

    # 1.5e308 - (-1.5e308) overflows.
    with _strict(), pytest.raises(ParameterError,
                                  match=_overflows(r"matching_score \(embeddings too large for a distance\)")):
        matching_score([[1.5e308, 0.0]], [[-1.5e308, 0.0]])


MULTIMODALITY = r"multimodality \(embeddings too large for a distance\)"


def test_multimodality_of_all_pairs_overflowing_raises_its_error():
    from motionkit.metrics.t2m import multimodality

    # |e|^2 = 1e400 overflows (numpy warns here: this path does not silence it).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ParameterError, match=_overflows(MULTIMODALITY)):
            multimodality(np.array([[[1e200, 0.0], [-1e200, 0.0]]]))


def test_multimodality_of_sampled_pairs_overflowing_raises_its_error_without_warnings():
    from motionkit.metrics.t2m import multimodality

    emb = np.array([[[BIG], [-BIG], [BIG]]])
    # The reference's draws for RandomState(0) pair generation 1 (-BIG) with 0 (BIG): BIG - (-BIG) overflows.
    state = np.random.RandomState(0)
    first, second = state.choice(3, 2, replace=False), state.choice(3, 2, replace=False)
    assert {(1, 0), (0, 1), (1, 2), (2, 1)} & set(zip(first.tolist(), second.tolist()))
    with _strict(), pytest.raises(ParameterError, match=_overflows(MULTIMODALITY)):
        multimodality(emb, n_pairs=2, rng=np.random.RandomState(0))


def test_replication_statistics_of_boolean_hits():
    from motionkit.metrics.t2m import replication_statistics

    # Hit / miss per replication: mean 3/4, population std sqrt(3/16), n = 4.
    mean, ci95 = replication_statistics([True, False, True, True])
    assert mean == 0.75
    assert ci95 == pytest.approx(1.96 * np.sqrt(3.0 / 16.0) / 2.0, rel=1e-12)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        (["a", "b"], r"^values must be an array of real numbers, got dtype <U1$"),
        ([1.0, np.nan], r"^replicated values contains NaN or inf values \(1 entries, first at index \(1,\)\); "
                        r"expected finite numbers$"),
    ],
)
def test_replication_statistics_messages(values, message):
    from motionkit.metrics.t2m import replication_statistics

    with pytest.raises(ParameterError, match=message):
        replication_statistics(values)


@pytest.mark.parametrize(
    ("values", "what"),
    [
        ([1e308, 1e308], "mean"),  # the sum overflows
        (OPPOSITE_OVERFLOWS, "mean"),  # the sum overflows both ways, then NaN
        ([BIG, -BIG], "spread"),  # mean 0, but the squared deviations overflow
    ],
)
def test_replication_statistics_overflow_raises_its_error_without_warnings(values, what):
    from motionkit.metrics.t2m import replication_statistics

    with _strict(), pytest.raises(ParameterError,
                                  match=_overflows(rf"replication_statistics \(values too large for a {what}\)")):
        replication_statistics(values)


# --- PFC, speed range, BAS ----------------------------------------------------------------------------

def test_pfc_root_acceleration_overflow_is_named():
    from motionkit.metrics import pfc

    joints = np.random.default_rng(3).normal(size=(6, 12, 3))
    # At 1e300 FPS the root acceleration (displacement x fps^2) overflows; numpy warns on the way.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ParameterError, match=_overflows("pfc root acceleration")):
            pfc(joints, fps=1e300, up_axis="y")


def test_speed_range_overflow_is_named():
    from motionkit.features.stillness import speed_range

    # Joint speeds 173.2, 0, 173.2 m per frame: a range of 173.2 m/frame, times 1e307 FPS, overflows.
    joints = np.zeros((4, 2, 3))
    joints[1:3] = 100.0
    with _strict(), pytest.raises(ParameterError, match=_overflows("speed_range")):
        speed_range(joints, fps=1e307, sigma=0)


def test_bas_of_far_beats_underflows_to_zero_even_when_the_caller_raises_on_underflow():
    from motionkit.metrics import beat_align_score
    from motionkit.metrics.bas import beat_alignment_pairs

    # exp(-1000^2 / 18) underflows; the score is 0, not a FloatingPointError under the caller's settings.
    with np.errstate(all="raise"):
        assert beat_align_score([0], [1000]) == 0.0
        queries, nearest, scores = beat_alignment_pairs([0], [1000])
    assert (queries.tolist(), nearest.tolist(), scores.tolist()) == ([0.0], [1000.0], [0.0])


def test_beat_alignment_pairs_default_sigma_is_three_frames():
    from motionkit.metrics.bas import beat_alignment_pairs

    # d = 3 frames at sigma 3: exp(-9 / 18).
    _, _, scores = beat_alignment_pairs([10.0], [13.0])
    assert scores.tolist() == [pytest.approx(np.exp(-0.5), rel=1e-15)]
