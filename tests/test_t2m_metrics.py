"""Text-to-motion metrics against the text-to-motion reference, closed forms and properties.

Expected values in tests/data/t2m/metrics_reference.npz come from running
EricGuo5513/text-to-motion ``utils/metrics.py`` (see tests/data/t2m/README.md).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from motionkit import ParameterError
from motionkit.metrics import (
    diversity,
    fid,
    matching_score,
    multimodality,
    r_precision,
    replicate,
    replication_statistics,
)
from motionkit.metrics.t2m import euclidean_distance_matrix


@pytest.fixture(scope="module")
def ref(test_data_dir):
    with np.load(test_data_dir / "t2m" / "metrics_reference.npz") as data:
        return {key: data[key] for key in data.files}


# ----------------------------------------------------------------- reference parity
def test_r_precision_matches_reference_loop(ref, t2m_r_precision_reference):
    # 100 pairs: three full batches of 32, the last 4 pairs dropped; the second
    # batch holds duplicated motions (exact distance ties, ordered as
    # numpy orders them: see the fixture).
    got = r_precision(ref["text"], ref["motion"])
    np.testing.assert_array_equal(got, t2m_r_precision_reference)


def test_r_precision_top5_matches_reference(ref):
    got = r_precision(ref["text"][:32], ref["motion"][:32], top_k=5)
    np.testing.assert_array_equal(got, ref["r_precision_top5_first_batch"])


def test_matching_score_matches_reference(ref):
    assert matching_score(ref["text"], ref["motion"]) == pytest.approx(ref["matching_score_all"], rel=1e-12)
    # The reference loop's trace sum over its full batches is the same quantity.
    got = matching_score(ref["text"][:96], ref["motion"][:96])
    assert got == pytest.approx(float(ref["matching_score_full_batches"]), rel=1e-12)


def test_multimodality_sampled_reproduces_reference_draws(ref):
    for seed, expected in zip(ref["seeds"], ref["multimodality_10"]):
        got = multimodality(ref["mm_motion"], n_pairs=10, rng=np.random.RandomState(int(seed)))
        assert got == pytest.approx(expected, rel=1e-12)


def test_replication_statistics_match_reference(ref):
    mean, ci95 = replication_statistics(ref["replication_values"])
    np.testing.assert_allclose(mean, ref["replication_mean"], rtol=1e-12)
    np.testing.assert_allclose(ci95, ref["replication_ci95"], rtol=1e-12)
    mean0, ci0 = replication_statistics(ref["replication_values"][:, 0])
    assert isinstance(mean0, float)
    assert (mean0, ci0) == pytest.approx((float(ref["replication_mean_col0"]), float(ref["replication_ci95_col0"])), rel=1e-12)


def test_shared_fid_matches_t2m_reference(ref):
    # fid() is shared with the dance metrics; check it against
    # calculate_frechet_distance(calculate_activation_statistics(...)).
    assert fid(ref["motion"], ref["gt_motion"]) == pytest.approx(float(ref["fid_gt_motion"]), rel=1e-9)


def test_shared_diversity_reproduces_t2m_reference_draws(ref):
    for seed, expected in zip(ref["seeds"], ref["diversity_300"]):
        got = diversity(ref["diversity_input"], n_pairs=300, rng=np.random.RandomState(int(seed)))
        assert got == pytest.approx(expected, rel=1e-12)


# ----------------------------------------------------------- closed forms, properties
def test_distance_matrix_equals_cdist(rng):
    a, b = rng.normal(size=(7, 5)), rng.normal(size=(4, 5))
    np.testing.assert_allclose(euclidean_distance_matrix(a, b), cdist(a, b), rtol=1e-10, atol=1e-12)
    # identical rows: the clamp keeps the radicand >= 0 (no NaN)
    same = np.full((3, 4), 1e4) + rng.normal(size=(1, 4))
    assert np.all(np.isfinite(euclidean_distance_matrix(same, same)))


def test_r_precision_equals_rank_count(rng):
    # Independent computation: the rank of the own motion is the number of
    # motions strictly closer than it (no ties with continuous data).
    motion = rng.normal(size=(96, 8))
    text = motion + 1.2 * rng.normal(size=(96, 8))
    expected = np.zeros(3)
    for start in range(0, 96, 32):
        d = cdist(text[start : start + 32], motion[start : start + 32])
        rank = (d < np.diag(d)[:, None]).sum(axis=1)
        expected += [(rank < k).sum() for k in (1, 2, 3)]
    np.testing.assert_allclose(r_precision(text, motion), expected / 96)


def test_r_precision_perfect_and_drop_last(rng):
    motion = rng.normal(size=(70, 6))
    np.testing.assert_array_equal(r_precision(motion, motion), [1.0, 1.0, 1.0])
    # The 6 pairs beyond the two full batches are not used: spoiling them changes nothing.
    text = motion + 0.8 * rng.normal(size=motion.shape)
    spoiled = text.copy()
    spoiled[64:] = 100.0
    np.testing.assert_array_equal(r_precision(text, motion), r_precision(spoiled, motion))


def test_r_precision_depends_on_batch_size(rng):
    motion = rng.normal(size=(128, 6))
    text = motion + 1.5 * rng.normal(size=motion.shape)
    small, large = r_precision(text, motion, batch_size=8), r_precision(text, motion, batch_size=64)
    assert np.all(np.diff(small) >= 0) and np.all(small <= 1)
    assert small[0] > large[0]  # fewer distractors, easier retrieval


def test_matching_score_closed_form():
    text = np.array([[0.0, 0.0], [1.0, 1.0]])
    motion = np.array([[3.0, 4.0], [1.0, 2.0]])
    assert matching_score(text, motion) == pytest.approx((5.0 + 1.0) / 2)


def test_multimodality_all_pairs_closed_form():
    # Two generations per text at distance delta_c: the R*R ordered pairs hold
    # two zeros and two deltas, so the value is mean(delta) / 2.
    emb = np.zeros((3, 2, 4))
    emb[:, 1, 0] = [1.0, 2.0, 6.0]
    assert multimodality(emb) == pytest.approx(3.0 / 2)


def test_multimodality_all_pairs_equals_cdist_mean(rng):
    emb = rng.normal(size=(5, 7, 3))
    expected = np.mean([cdist(block, block).mean() for block in emb])
    assert multimodality(emb) == pytest.approx(expected, rel=1e-10)


def test_replicate_runs_fn_n_times_with_one_generator():
    seen = []

    def fn(generator):
        value = generator.normal()
        seen.append(value)
        return {"a": value, "b": np.array([value, 2 * value])}

    means, intervals = replicate(fn, n=5, rng=3)
    draws = np.random.default_rng(3).normal(size=5)
    np.testing.assert_allclose(seen, draws)
    assert means["a"] == pytest.approx(draws.mean())
    assert intervals["a"] == pytest.approx(1.96 * draws.std(ddof=0) / np.sqrt(5))
    np.testing.assert_allclose(means["b"], [draws.mean(), 2 * draws.mean()])
    assert replicate(lambda g: 1.5, n=4) == (1.5, 0.0)


# ------------------------------------------------ sampled protocols converge to all pairs
# Both sampled estimators average distances of pairs (a_k, b_k) where a_k and b_k
# are each marginally uniform and independent, so E[estimate] = mean over all
# N*N ordered pairs, self-pairs included = (N - 1) / N * (mean over distinct pairs).
# The average of M independent estimates is then within 5 standard errors of
# that expectation except with probability < 1e-6 (CLT), while a bias of the
# size of the self-pair effect (1/N) would be far outside: both are checked.
M_ESTIMATES = 2000


def _mean_and_se(values):
    values = np.asarray(values)
    return values.mean(), values.std(ddof=1) / np.sqrt(len(values))


def test_sampled_multimodality_converges_to_all_pairs():
    emb = np.random.default_rng(11).normal(size=(6, 12, 5)) * np.linspace(0.5, 2.0, 5)
    generator = np.random.default_rng(12)
    mean, se = _mean_and_se([multimodality(emb, n_pairs=10, rng=generator) for _ in range(M_ESTIMATES)])
    expected = multimodality(emb)
    assert abs(mean - expected) < 5 * se
    distinct_pairs_only = expected * 12 / 11
    assert abs(mean - distinct_pairs_only) > 5 * se  # the test can tell the two apart


def test_sampled_diversity_converges_to_all_pairs():
    feats = np.random.default_rng(21).normal(size=(40, 6)) * np.linspace(0.5, 2.0, 6)
    generator = np.random.default_rng(22)
    mean, se = _mean_and_se([diversity(feats, n_pairs=30, rng=generator) for _ in range(M_ESTIMATES)])
    all_distinct_pairs = diversity(feats)  # Bailando's mean over N(N-1)/2 distinct pairs
    assert abs(mean - all_distinct_pairs * 39 / 40) < 5 * se
    assert abs(mean - all_distinct_pairs) > 5 * se


# ------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "text, motion, match",
    [
        (np.zeros((32, 4)), np.zeros((32, 5)), "same shape"),
        (np.zeros((32, 4)), np.zeros((31, 4)), "same shape"),
        (np.zeros(32), np.zeros(32), r"\(N, D\)"),
        (np.zeros((20, 4)), np.zeros((20, 4)), "full batch of 32"),
        (np.full((32, 4), np.nan), np.zeros((32, 4)), "NaN"),
        (np.array([["a"] * 4] * 32), np.zeros((32, 4)), "numeric"),
    ],
)
def test_r_precision_rejects_bad_input(text, motion, match):
    with pytest.raises(ParameterError, match=match):
        r_precision(text, motion)


def test_r_precision_rejects_bad_options():
    emb = np.zeros((40, 3))
    with pytest.raises(ParameterError, match="top_k"):
        r_precision(emb, emb, batch_size=4, top_k=5)
    with pytest.raises(ParameterError, match="batch_size"):
        r_precision(emb, emb, batch_size=0)


def test_matching_score_rejects_unpaired():
    with pytest.raises(ParameterError, match="paired"):
        matching_score(np.zeros((3, 2)), np.zeros((4, 2)))


def test_multimodality_rejects_bad_input(rng):
    with pytest.raises(ParameterError, match=r"\(C, R, D\)"):
        multimodality(np.zeros((30, 8)))
    with pytest.raises(ParameterError, match="2 generations"):
        multimodality(np.zeros((4, 1, 8)))
    with pytest.raises(ParameterError, match="smaller than the number of generations"):
        multimodality(rng.normal(size=(4, 10, 8)), n_pairs=10, rng=0)
    with pytest.raises(ParameterError, match="rng"):
        multimodality(rng.normal(size=(4, 30, 8)), n_pairs=10, rng="seed")


def test_replicate_rejects_bad_arguments():
    with pytest.raises(ParameterError, match="positive integer"):
        replicate(lambda g: 1.0, n=0)
    with pytest.raises(ParameterError, match="callable"):
        replicate(3.0)
    with pytest.raises(ParameterError, match="same keys"):
        flips = iter([{"a": 1.0}, {"b": 1.0}])
        replicate(lambda g: next(flips), n=2)
