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
    with pytest.warns(RuntimeWarning, match=r"^no music beats: the Bailando beat alignment score is undefined \(NaN\)$"):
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
    with pytest.warns(RuntimeWarning, match=r"^the root never accelerates: PFC is undefined \(NaN\)$"):
        assert np.isnan(pfc(joints, fps=30, up_axis="y"))


def test_pfc_of_slow_motion_and_of_three_frames():
    from motionkit.metrics import pfc

    # All positions / 100: accelerations below 1 m/s^2, foot steps / 100 each:
    # the normalised acceleration is unchanged, the product of steps is 10^-4 of it.
    assert pfc(_pfc_clip(1) / 100.0, fps=10, up_axis="y") == pytest.approx(75.0e-4, rel=1e-9)
    # Three frames: one acceleration (the first of the clip above), one foot product.
    assert pfc(_pfc_clip(1)[:3], fps=10, up_axis="y") == pytest.approx(1e4 * 0.1 * 0.3 * 1.0, rel=1e-9)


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


# --- Fréchet distance, FID, z-scoring, diversity ---------------------------------------------------

def test_frechet_distance_of_diagonal_gaussians_is_closed_form():
    # Commuting (diagonal) covariances: tr((S1 S2)^1/2) = sum sqrt(s1 s2), so
    # FD = |mu1 - mu2|^2 + sum (sqrt(s1) - sqrt(s2))^2.
    from motionkit.metrics import frechet_distance

    mu1, mu2 = np.array([0.0, 1.0, -2.0]), np.array([1.0, 1.0, 0.5])
    s1, s2 = np.array([1.0, 4.0, 0.25]), np.array([9.0, 1.0, 0.0])
    expected = np.sum((mu1 - mu2) ** 2) + np.sum((np.sqrt(s1) - np.sqrt(s2)) ** 2)
    assert frechet_distance(mu1, np.diag(s1), mu2, np.diag(s2)) == pytest.approx(expected, rel=1e-12)
    # Scalars are one-dimensional Gaussians.
    assert frechet_distance(0.0, 4.0, 3.0, 1.0) == pytest.approx(9.0 + 1.0, rel=1e-12)


def test_fid_equals_scipy_sqrtm_on_full_rank_sets(rng):
    import scipy.linalg

    from motionkit.metrics import fid

    a = rng.normal(size=(60, 4)) @ rng.normal(size=(4, 4))
    b = rng.normal(loc=0.3, size=(50, 4)) @ rng.normal(size=(4, 4))
    mu1, mu2 = a.mean(0), b.mean(0)
    s1, s2 = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    expected = np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2 * scipy.linalg.sqrtm(s1 @ s2).real)
    assert fid(a, b) == pytest.approx(expected, rel=1e-9)
    assert fid(a, a) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.zeros(2), np.eye(2), np.zeros(3), np.eye(3)), r"means must be vectors of the same length.*\(2,\).*\(3,\)"),
        ((np.zeros((2, 2)), np.eye(2), np.zeros((2, 2)), np.eye(2)), r"means must be vectors"),
        ((np.zeros(2), np.eye(3), np.zeros(2), np.eye(2)), r"covariances must have shape \(2, 2\), got \(3, 3\) and \(2, 2\)"),
        ((np.zeros(2), np.eye(2), np.zeros(2), np.ones((2, 3))), r"covariances must have shape \(2, 2\)"),
        ((np.array([0, np.nan]), np.eye(2), np.zeros(2), np.eye(2)), r"^mu1\b.*NaN"),
        ((np.zeros(2), np.eye(2), np.array([np.inf, 0]), np.eye(2)), r"^mu2\b.*NaN"),
        ((np.zeros(2), np.full((2, 2), np.nan), np.zeros(2), np.eye(2)), r"^sigma1\b.*NaN"),
        ((np.zeros(2), np.eye(2), np.zeros(2), np.full((2, 2), np.inf)), r"^sigma2\b.*NaN"),
    ],
)
def test_frechet_distance_bad_input_is_named(args, message):
    from motionkit.metrics import frechet_distance

    with pytest.raises(ParameterError, match=message):
        frechet_distance(*args)


def test_fid_and_normalize_by_refuse_mismatched_dimensions():
    from motionkit.metrics import fid, normalize_by

    with pytest.raises(ParameterError, match=r"same feature dimension, got 3 and 2"):
        fid(np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(ParameterError, match=r"same feature dimension, got 2 and 3"):
        normalize_by(np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(ParameterError, match=r"\bpred\b"):
        fid(np.zeros((1, 3)), np.zeros((4, 3)))
    with pytest.raises(ParameterError, match=r"\bgt\b"):
        fid(np.zeros((4, 3)), np.zeros((1, 3)))


def test_normalize_by_uses_population_std_of_gt():
    from motionkit.metrics import normalize_by

    gt = np.array([[0.0, 10.0], [2.0, 10.0], [4.0, 10.0]])  # column std sqrt(8/3), 0
    pred = np.array([[1.0, 10.0]])
    gt_n, pred_n = normalize_by(gt, pred, eps=0.5)
    std = np.sqrt(8.0 / 3.0)
    np.testing.assert_allclose(gt_n[:, 0], (gt[:, 0] - 2.0) / (std + 0.5), rtol=1e-12)
    np.testing.assert_allclose(pred_n, [[(1.0 - 2.0) / (std + 0.5), 0.0]], rtol=1e-12)
    # A prediction that differs from a constant gt column is blown up by 1 / eps, with a warning.
    with pytest.warns(RuntimeWarning, match=r"columns \[1\] are constant.*1/0\.5"):
        _, blown = normalize_by(gt, np.array([[1.0, 11.0]]), eps=0.5)
    assert blown[0, 1] == pytest.approx(1.0 / 0.5)
    # Default eps 1e-10.
    _, default = normalize_by(gt, np.array([[1.0, 10.0]]))
    assert default[0, 0] == pytest.approx(-1.0 / (std + 1e-10), rel=1e-12)


def test_diversity_all_pairs_and_sampled_pairs():
    from motionkit.metrics import diversity

    # A 3-4-5 triangle: pair distances 3, 4, 5.
    points = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    assert diversity(points) == pytest.approx(4.0, rel=1e-12)
    # Sampled protocol: two draws of k indices without replacement, first then second.
    feats = np.arange(12.0).reshape(6, 2) ** 2
    state = np.random.RandomState(3)
    first, second = state.choice(6, 4, replace=False), state.choice(6, 4, replace=False)
    expected = np.mean([np.linalg.norm(feats[i] - feats[j]) for i, j in zip(first, second)])
    assert diversity(feats, n_pairs=4, rng=np.random.RandomState(3)) == pytest.approx(expected, rel=1e-12)
    assert diversity(feats, n_pairs=6, rng=np.random.RandomState(3)) > 0


@pytest.mark.parametrize(
    ("n_pairs", "message"),
    [(0, r"between 1 and the number of samples \(3\), got 0"), (4, r"\(3\), got 4"),
     (2.0, r"None or an int, got 2\.0"), (True, r"None or an int, got True")],
)
def test_diversity_refuses_bad_pair_counts(n_pairs, message):
    from motionkit.metrics import diversity

    with pytest.raises(ParameterError, match=message):
        diversity(np.eye(3), n_pairs=n_pairs)


def test_diversity_of_two_samples_and_bad_sets():
    from motionkit.metrics import diversity

    assert diversity(np.array([[1.0, 1.0], [4.0, 5.0]])) == pytest.approx(5.0, rel=1e-12)
    with pytest.raises(ParameterError, match=r"^feats must have at least 2 rows"):
        diversity(np.zeros((1, 3)))
    with pytest.raises(ParameterError, match=r"^feats\b"):
        diversity(np.zeros(3))


# --- text-to-motion metrics -------------------------------------------------------------------

def _one_by_one(values):
    """A replication function returning the given values in turn (ignores its generator)."""
    remaining = iter(values)
    return lambda generator: next(remaining)


def test_distance_matrix_is_clamped_at_zero_for_identical_rows():
    from motionkit.metrics.t2m import euclidean_distance_matrix

    # |a|^2 + |b|^2 - 2 a.b rounds below zero for large identical rows; the distance is 0, not NaN.
    a = np.array([[1e8, 1.0, 3.0], [0.5, 0.25, 0.0]])
    d = euclidean_distance_matrix(a, a)
    assert np.all(np.isfinite(d)) and np.all(np.diag(d) == 0.0)
    assert d[1, 0] == pytest.approx(np.linalg.norm(a[1] - a[0]), rel=1e-12)
    with pytest.raises(ParameterError, match=r"expected two arrays \(\.\.\., N1, D\) and \(\.\.\., N2, D\), got \(3,\) and \(3, 2\)"):
        euclidean_distance_matrix(np.zeros(3), np.zeros((3, 2)))
    with pytest.raises(ParameterError, match=r"got \(3, 2\) and \(3, 4\)"):
        euclidean_distance_matrix(np.zeros((3, 2)), np.zeros((3, 4)))


def test_replication_statistics_closed_form():
    from motionkit.metrics.t2m import replicate, replication_statistics

    mean, ci = replication_statistics([1.0, 2.0, 3.0, 6.0])
    assert isinstance(mean, float) and mean == pytest.approx(3.0)
    assert ci == pytest.approx(1.96 * np.sqrt(3.5) / 2.0, rel=1e-12)  # population std sqrt(3.5), n = 4
    means, cis = replication_statistics(np.array([[0.0, 1.0], [2.0, 1.0]]))
    np.testing.assert_allclose(means, [1.0, 1.0])
    np.testing.assert_allclose(cis, [1.96 * 1.0 / np.sqrt(2), 0.0])
    with pytest.raises(ParameterError, match=r"one row per replication, got shape \(\)"):
        replication_statistics(1.0)
    with pytest.raises(ParameterError, match=r"one row per replication, got shape \(0,\)"):
        replication_statistics([])
    # replicate: n calls on one generator, dict results summarised per key.
    values = iter([1.0, 2.0, 3.0, 6.0])
    assert replicate(lambda g: next(values), n=4) == (pytest.approx(3.0), pytest.approx(1.96 * np.sqrt(3.5) / 2))
    dicts = iter([{"a": 1.0, "b": 0.0}, {"a": 3.0, "b": 0.0}])
    means, cis = replicate(lambda g: next(dicts), n=2)
    assert means == {"a": pytest.approx(2.0), "b": 0.0} and cis["b"] == 0.0
    assert cis["a"] == pytest.approx(1.96 * 1.0 / np.sqrt(2))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda m: m.replicate(3), r"^fn must be callable, got 3$"),
        (lambda m: m.replicate(lambda g: 1.0, n=0), r"^n must be a positive integer, got 0$"),
        (lambda m: m.replicate(lambda g: 1.0, n=True), r"^n must be a positive integer, got True$"),
        (lambda m: m.replicate(_one_by_one([{"a": 1.0}, {"b": 1.0}]), n=2),
         r"^fn must return dicts with the same keys in every replication$"),
        (lambda m: m.matching_score(np.zeros((3, 2)), np.zeros((4, 2))),
         r"text_emb and motion_emb must be paired row by row with the same shape \(N, D\), got \(3, 2\) and \(4, 2\)"),
        (lambda m: m.matching_score(np.zeros(3), np.zeros(3)), r"^text_emb must have shape \(N, D\), got \(3,\)$"),
        (lambda m: m.matching_score(np.zeros((3, 2)), np.array([["a", "b"]] * 3)), r"^motion_emb must be a numeric array"),
        (lambda m: m.matching_score(np.zeros((3, 0)), np.zeros((3, 0))), r"^text_emb has no embedding dimensions \(shape \(3, 0\)\)$"),
        (lambda m: m.matching_score(np.full((3, 2), np.nan), np.zeros((3, 2))), r"^text_emb contains NaN"),
        (lambda m: m.r_precision(np.zeros((8, 2)), np.zeros((8, 2)), batch_size=4, top_k=5), r"^top_k must be <= batch_size \(4\), got 5$"),
        (lambda m: m.r_precision(np.zeros((3, 2)), np.zeros((3, 2)), batch_size=4, top_k=2), r"at least one full batch of 4 pairs, got 3"),
        (lambda m: m.r_precision(np.zeros((8, 2)), np.zeros((8, 2)), batch_size=0), r"^batch_size must be a positive integer, got 0$"),
        (lambda m: m.multimodality(np.zeros((2, 1, 3))), r"at least 1 text and 2 generations per text, got shape \(2, 1, 3\)"),
        (lambda m: m.multimodality(np.zeros((2, 3))), r"^emb must have shape \(C, R, D\), got \(2, 3\)$"),
        (lambda m: m.multimodality(np.zeros((2, 3, 2)), n_pairs=3),
         r"^n_pairs \(3\) must be smaller than the number of generations per text \(3\), as the reference asserts; got emb of shape \(2, 3, 2\)$"),
        (lambda m: m.multimodality(np.zeros((2, 3, 2)), n_pairs=0), r"^n_pairs must be a positive integer, got 0$"),
    ],
)
def test_t2m_messages(call, message):
    import motionkit.metrics.t2m as t2m

    with pytest.raises(ParameterError, match=message):
        call(t2m)


def test_r_precision_top_k_counts_and_matching_score():
    from motionkit.metrics.t2m import matching_score, r_precision

    # One batch of 3: text i is nearest to motion i, second nearest to motion (i + 1) % 3.
    text = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    motion = text + np.array([[0.1, 0.0], [0.0, 0.2], [0.3, 0.0]])
    np.testing.assert_allclose(r_precision(text, motion, batch_size=3, top_k=2), [1.0, 1.0])
    swapped = motion[[1, 0, 2]]
    np.testing.assert_allclose(r_precision(text, swapped, batch_size=3, top_k=3), [1 / 3, 1.0, 1.0])
    assert matching_score(text, motion) == pytest.approx((0.1 + 0.2 + 0.3) / 3, rel=1e-12)


def test_diversity_with_a_single_sampled_pair():
    from motionkit.metrics import diversity

    feats = np.arange(12.0).reshape(6, 2) ** 2
    state = np.random.RandomState(5)
    i, j = state.choice(6, 1, replace=False)[0], state.choice(6, 1, replace=False)[0]
    assert diversity(feats, n_pairs=1, rng=np.random.RandomState(5)) == pytest.approx(np.linalg.norm(feats[i] - feats[j]))


def test_frechet_distance_of_float32_inputs_is_computed_in_float64():
    from motionkit.metrics import frechet_distance

    mu1, mu2 = np.array([0.1234567, 0.7654321], dtype=np.float32), np.array([-0.3333333, 0.9876543], dtype=np.float32)
    # (Their squared difference is not exact in float32.)
    assert float((mu1 - mu2) @ (mu1 - mu2)) != float(np.sum((mu1.astype(float) - mu2.astype(float)) ** 2))
    s1, s2 = np.diag([0.3, 1.7]).astype(np.float32), np.diag([2.2, 0.05]).astype(np.float32)
    m1, m2, d1, d2 = (a.astype(np.float64) for a in (mu1, mu2, np.diag(s1), np.diag(s2)))
    expected = np.sum((m1 - m2) ** 2) + np.sum((np.sqrt(d1) - np.sqrt(d2)) ** 2)
    assert frechet_distance(mu1, s1, mu2, s2) == pytest.approx(expected, rel=1e-13)


def test_fid_of_two_samples_per_set():
    from motionkit.metrics import fid

    # 1-D: means 1 and 3, unbiased variances 2 and 8: FD = 4 + (sqrt 2 - sqrt 8)^2 = 6.
    assert fid(np.array([[0.0], [2.0]]), np.array([[1.0], [5.0]])) == pytest.approx(6.0, rel=1e-12)


def test_normalize_by_single_rows_names_and_blown_up_columns():
    from motionkit.metrics import normalize_by

    gt_n, pred_n = normalize_by(np.array([[1.0, 2.0]]), np.array([[1.0, 2.0]]))
    np.testing.assert_array_equal(gt_n, 0.0)
    np.testing.assert_array_equal(pred_n, 0.0)
    # Columns 1 and 2 are constant in gt; the prediction differs only in column 2.
    gt = np.array([[0.0, 5.0, 7.0], [1.0, 5.0, 7.0]])
    with pytest.warns(RuntimeWarning, match=r"columns \[2\] are constant"):
        normalize_by(gt, np.array([[0.5, 5.0, 8.0]]))
    with pytest.raises(ParameterError, match=r"^gt\b"):
        normalize_by(np.zeros(3), np.zeros((2, 3)))
    with pytest.raises(ParameterError, match=r"^pred\b"):
        normalize_by(np.zeros((2, 3)), np.zeros(3))


def test_distance_matrix_of_float32_embeddings_is_float64(rng):
    from scipy.spatial.distance import cdist

    from motionkit.metrics.t2m import euclidean_distance_matrix

    a = rng.normal(size=(5, 8)).astype(np.float32)
    b = rng.normal(loc=3.0, size=(4, 8)).astype(np.float32)
    expected = cdist(a.astype(np.float64), b.astype(np.float64))
    np.testing.assert_allclose(euclidean_distance_matrix(a, b), expected, rtol=1e-12)
    np.testing.assert_allclose(euclidean_distance_matrix(a, b.astype(np.float64)), expected, rtol=1e-12)
    np.testing.assert_allclose(euclidean_distance_matrix(a.astype(np.float64), b), expected, rtol=1e-12)
    with pytest.raises(ParameterError, match=r"got \(8,\) and \(4, 8\)"):
        euclidean_distance_matrix(a[0], b)


def test_r_precision_names_top_k():
    from motionkit.metrics.t2m import r_precision

    with pytest.raises(ParameterError, match=r"^top_k must be a positive integer, got 0$"):
        r_precision(np.zeros((4, 2)), np.zeros((4, 2)), batch_size=4, top_k=0)


def test_multimodality_of_one_text_and_replication_edge_cases():
    from motionkit.metrics.t2m import multimodality, replicate, replication_statistics

    # One text, three generations on a 3-4-5 triangle: the mean over all 3 x 3
    # ordered pairs (diagonal included, as the reference) is 2 (3 + 4 + 5) / 9.
    emb = np.array([[[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]]])
    assert multimodality(emb) == pytest.approx(2 * 12 / 9, rel=1e-12)
    # One replication: its value, with a zero interval.
    assert replication_statistics([2.5]) == (2.5, 0.0)
    # float32 values are summarised in float64.
    values = np.array([0.1, 0.2, 0.7], dtype=np.float32)
    mean, ci = replication_statistics(values)
    exact = values.astype(np.float64)
    assert mean == pytest.approx(exact.mean(), rel=1e-15, abs=0)
    assert ci == pytest.approx(1.96 * exact.std() / np.sqrt(3), rel=1e-15, abs=0)
    # The default generator is default_rng(0).
    assert replicate(lambda g: g.random(), n=1)[0] == np.random.default_rng(0).random()


def test_embeddings_may_be_integer_and_one_dimensional():
    from motionkit.metrics.t2m import matching_score, multimodality

    assert matching_score(np.array([[1], [4]]), np.array([[3], [0]])) == pytest.approx(3.0)  # (2 + 4) / 2
    with pytest.raises(ParameterError, match=r"^emb has no embedding dimensions \(shape \(2, 3, 0\)\)$"):
        multimodality(np.zeros((2, 3, 0)))
