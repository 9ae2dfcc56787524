"""FID, normalize_by and diversity against Bailando / text-to-motion outputs (tests/data/dance/README.md)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.metrics import diversity, fid, normalize_by
from motionkit.metrics.fid import frechet_distance


@pytest.fixture(scope="module")
def ref(test_data_dir):
    return dict(np.load(test_data_dir / "dance" / "fid_div.npz"))


@pytest.mark.parametrize("kind", ["k", "g"])
def test_normalize_by_matches_bailando(ref, kind):
    gt_n, pred_n = normalize_by(ref[f"gt_{kind}"], ref[f"pred_{kind}"])
    # The reference normalises float32 features in float32; we work in float64.
    np.testing.assert_allclose(pred_n, ref[f"pred_{kind}_normalized"], rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(gt_n.mean(axis=0), 0.0, atol=1e-6)


@pytest.mark.parametrize("kind", ["k", "g"])
def test_fid_matches_bailando_calc_fid(ref, kind):
    # Raw (unnormalised) sets: the reference returned a complex number for the
    # kinetic set; its real part is the value.
    assert fid(ref[f"pred_{kind}"], ref[f"gt_{kind}"]) == pytest.approx(float(ref[f"fid_{kind}_raw"]), rel=1e-6)
    gt_n, pred_n = normalize_by(ref[f"gt_{kind}"], ref[f"pred_{kind}"])
    assert fid(pred_n, gt_n) == pytest.approx(float(ref[f"fid_{kind}_normalized"]), rel=1e-6)


@pytest.mark.parametrize("kind", ["k", "g"])
def test_frechet_distance_matches_text_to_motion(ref, kind):
    gt_n, pred_n = normalize_by(ref[f"gt_{kind}"], ref[f"pred_{kind}"])
    value = frechet_distance(pred_n.mean(0), np.cov(pred_n, rowvar=False), gt_n.mean(0), np.cov(gt_n, rowvar=False))
    assert value == pytest.approx(float(ref[f"t2m_fd_{kind}_normalized"]), rel=1e-6)


@pytest.mark.parametrize("kind", ["k", "g"])
def test_diversity_all_pairs_matches_bailando(ref, kind):
    assert diversity(ref[f"pred_{kind}"]) == pytest.approx(float(ref[f"div_{kind}_raw"]), rel=1e-5)
    gt_n, pred_n = normalize_by(ref[f"gt_{kind}"], ref[f"pred_{kind}"])
    assert diversity(pred_n) == pytest.approx(float(ref[f"div_{kind}_normalized"]), rel=1e-5)
    assert diversity(gt_n) == pytest.approx(float(ref[f"div_{kind}_gt_normalized"]), rel=1e-5)
    # Bailando's second helper (calc_diversity) averages the same pairs.
    assert diversity(pred_n) == pytest.approx(float(ref[f"calc_diversity_{kind}_normalized"]), rel=1e-5)


@pytest.mark.parametrize("kind", ["k", "g"])
def test_diversity_sampled_matches_text_to_motion_with_same_state(ref, kind):
    gt_n, _ = normalize_by(ref[f"gt_{kind}"], ref[f"pred_{kind}"])
    value = diversity(gt_n, n_pairs=100, rng=np.random.RandomState(1234))
    assert value == pytest.approx(float(ref[f"t2m_div_{kind}_gt_normalized_100_seed1234"]), rel=1e-6)


def test_fid_of_a_set_with_itself_is_zero(rng):
    for shape in [(40, 72), (300, 32), (10, 3)]:
        feats = rng.normal(size=shape) * rng.uniform(0.1, 100, size=shape[1])
        assert abs(fid(feats, feats)) < 1e-6


def test_fid_closed_form_for_gaussians():
    # Sets with exact mean (0 / m) and covariance (I / 4I): FD = |m|^2 + D + 4D - 2*2D = |m|^2 + D.
    base = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]) * np.sqrt(3.0 / 2.0)
    assert np.allclose(np.cov(base, rowvar=False), np.eye(2))
    shifted = 2.0 * base + np.array([3.0, 4.0])
    assert fid(shifted, base) == pytest.approx(25.0 + 2.0, abs=1e-9)


def test_fid_is_real_and_emits_no_warning(ref):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value = fid(ref["pred_g"], ref["gt_g"])  # singular covariances (columns 4 == 5)
    assert isinstance(value, float)


def test_diversity_closed_form():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    # 4 sides of length 1, 2 diagonals of length sqrt(2).
    assert diversity(square) == pytest.approx((4 + 2 * np.sqrt(2)) / 6)


def test_diversity_sampled_is_reproducible_and_validates(rng):
    feats = rng.normal(size=(20, 5))
    assert diversity(feats, n_pairs=10, rng=7) == diversity(feats, n_pairs=10, rng=7)
    with pytest.raises(ParameterError, match="n_pairs"):
        diversity(feats, n_pairs=21)
    with pytest.raises(ParameterError, match="rng"):
        diversity(feats, n_pairs=5, rng="seed")


def test_normalize_by_warns_on_constant_gt_column(rng):
    gt = rng.normal(size=(10, 3))
    gt[:, 1] = 0.5
    pred = rng.normal(size=(4, 3))
    with pytest.warns(RuntimeWarning, match=r"\[1\]"):
        normalize_by(gt, pred)


@pytest.mark.parametrize(
    "pred, gt",
    [
        (np.zeros((5, 3)), np.zeros((5, 4))),
        (np.zeros((1, 3)), np.zeros((5, 3))),
        (np.zeros(5), np.zeros((5, 1))),
        (np.full((5, 3), np.nan), np.zeros((5, 3))),
    ],
)
def test_fid_rejects_bad_input(pred, gt):
    with pytest.raises(ParameterError):
        fid(pred, gt)
