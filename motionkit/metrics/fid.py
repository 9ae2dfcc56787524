"""Fréchet distance between two feature sets, and ground-truth z-scoring.

The Fréchet (inception) distance between Gaussians fitted to two sets of
feature vectors is

    ``FD = ||mu_1 - mu_2||^2 + tr(S_1) + tr(S_2) - 2 tr((S_1 S_2)^(1/2))``

with sample means ``mu`` and unbiased (``ddof=1``) covariances ``S``.  This is
the quantity of Bailando's ``calc_fid`` (FID_k / FID_g of the AIST++
benchmarks) and of the text-to-motion ``calculate_frechet_distance``.

Those references take ``scipy.linalg.sqrtm`` of the non-symmetric product
``S_1 S_2``, which on the rank-deficient covariances of small sets (40 samples
in 72 dimensions) returns complex matrices with spurious imaginary parts, and
they use SciPy's deprecated ``disp`` argument.  Here the trace of the square
root is the nuclear norm of ``S_1^(1/2) S_2^(1/2)`` (symmetric roots by
eigendecomposition), whose squared singular values are the eigenvalues of
``S_1 S_2``: always real, no warnings, and equal to the reference values to
about 1e-7 relative (see ``tests/test_dance_fid.py``).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_feature_matrix, valid_finite
from .validation import finite_result, real_array

__all__ = ["fid", "frechet_distance", "normalize_by"]


def _psd_sqrt(matrix: np.ndarray) -> np.ndarray:
    """Symmetric square root of a symmetric PSD matrix (negative round-off clipped)."""
    eigenvalues, eigenvectors = np.linalg.eigh(matrix)
    roots = np.sqrt(np.clip(eigenvalues, 0.0, None))
    return (eigenvectors * roots) @ eigenvectors.T


def _trace_sqrt_product(sigma1: np.ndarray, sigma2: np.ndarray) -> float:
    """``tr((sigma1 @ sigma2)^(1/2))`` for covariance matrices, computed stably.

    With symmetric roots ``R_i = sigma_i^(1/2)``, ``(R_1 R_2)(R_1 R_2)^T =
    R_1 sigma_2 R_1`` has the eigenvalues of ``sigma_1 sigma_2``, so the trace
    of the square root is the sum of the singular values of ``R_1 R_2`` (its
    nuclear norm).  Taking singular values directly, instead of square roots of
    eigenvalues, keeps the small eigenvalues of rank-deficient covariances
    accurate (FID of a set with itself is 0 to ~1e-12 relative).
    """
    product = _psd_sqrt(sigma1) @ _psd_sqrt(sigma2)
    return float(np.sum(np.linalg.svd(product, compute_uv=False)))


def frechet_distance(mu1, sigma1, mu2, sigma2) -> float:
    """Fréchet distance between two Gaussians given by mean and covariance.

    Parameters
    ----------
    mu1, mu2 : array_like, shape (D,)
        Means.
    sigma1, sigma2 : array_like, shape (D, D)
        Covariance matrices (symmetric positive semi-definite).

    Returns
    -------
    float
        ``||mu1 - mu2||^2 + tr(sigma1) + tr(sigma2) - 2 tr((sigma1 sigma2)^(1/2))``,
        always real.

    Raises
    ------
    motionkit.ParameterError
        If the shapes do not agree or an input is not finite.
    """
    mu1 = np.atleast_1d(real_array(mu1, "mu1"))
    mu2 = np.atleast_1d(real_array(mu2, "mu2"))
    sigma1 = np.atleast_2d(real_array(sigma1, "sigma1"))
    sigma2 = np.atleast_2d(real_array(sigma2, "sigma2"))
    if mu1.ndim != 1 or mu1.shape != mu2.shape:
        raise ParameterError(f"means must be vectors of the same length, got {mu1.shape} and {mu2.shape}")
    dim = mu1.shape[0]
    if sigma1.shape != (dim, dim) or sigma2.shape != (dim, dim):
        raise ParameterError(f"covariances must have shape ({dim}, {dim}), got {sigma1.shape} and {sigma2.shape}")
    for name, value in (("mu1", mu1), ("mu2", mu2), ("sigma1", sigma1), ("sigma2", sigma2)):
        valid_finite(value, name)
    if dim == 0:
        raise ParameterError("means must have at least one dimension, got length 0")
    diff = mu1 - mu2
    with np.errstate(over="ignore", invalid="ignore"):
        value = diff @ diff + np.trace(sigma1) + np.trace(sigma2) - 2.0 * _trace_sqrt_product(sigma1, sigma2)
    return float(finite_result(value, "frechet_distance"))


def feature_statistics(pred, gt) -> dict:
    """``{"pred": (mean, cov), "gt": (mean, cov)}`` of two validated feature sets (``np.cov``, ddof=1).

    Shared by FID and FGD: each set needs >= 2 rows and the same dimension, and
    finite features whose covariance overflows are named as such (not "sigma1
    contains NaN" further down).
    """
    pred = valid_feature_matrix(pred, name="pred", min_rows=2)
    gt = valid_feature_matrix(gt, name="gt", min_rows=2)
    if pred.shape[1] != gt.shape[1]:
        raise ParameterError(f"pred and gt must have the same feature dimension, got {pred.shape[1]} and {gt.shape[1]}")
    with np.errstate(over="ignore", invalid="ignore"):
        statistics = {
            "pred": (pred.mean(axis=0), np.atleast_2d(np.cov(pred, rowvar=False))),
            "gt": (gt.mean(axis=0), np.atleast_2d(np.cov(gt, rowvar=False))),
        }
    for name, (mean, cov) in statistics.items():
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
            raise ParameterError(
                f"{name} features are too large for a covariance (largest |value| "
                f"{np.max(np.abs(pred if name == 'pred' else gt)):.3g}); normalise them first (normalize_by)"
            )
    return statistics


def fid(pred, gt) -> float:
    """Fréchet distance between the feature sets ``pred`` and ``gt``.

    Parameters
    ----------
    pred : array_like, shape (N1, D)
        Features of the generated samples, one row per sample (for FID_k / FID_g
        the kinetic / geometric features, usually after :func:`normalize_by`).
    gt : array_like, shape (N2, D)
        Features of the real samples.

    Returns
    -------
    float
        The Fréchet distance between Gaussians fitted to both sets (means, and
        covariances with ``ddof=1`` as ``np.cov``).  Real, >= 0 up to round-off;
        0 for a set against itself.

    Raises
    ------
    motionkit.ParameterError
        If a set is not 2-d, has fewer than 2 rows, holds NaN, or the feature
        dimensions differ.

    Notes
    -----
    Matches Bailando ``utils/metrics_new.py::calc_fid`` (real part) and
    text-to-motion ``calculate_frechet_distance`` applied to
    ``calculate_activation_statistics``; with fewer samples than dimensions the
    covariances are singular, which is handled without adding a ridge.

    Examples
    --------
    >>> import numpy as np
    >>> feats = np.random.default_rng(0).normal(size=(50, 4))
    >>> abs(fid(feats, feats)) < 1e-6
    True
    """
    statistics = feature_statistics(pred, gt)
    return frechet_distance(*statistics["pred"], *statistics["gt"])


def normalize_by(gt, pred, *, eps: float = 1e-10):
    """Z-score both feature sets with the ground-truth mean and standard deviation.

    This is Bailando's ``normalize(gt, pred)`` (also mint's): both sets become
    ``(x - mean_gt) / (std_gt + eps)`` with the population (``ddof=0``) standard
    deviation of ``gt``.

    Parameters
    ----------
    gt : array_like, shape (N1, D)
        Real features; their statistics define the normalisation.
    pred : array_like, shape (N2, D)
        Generated features.
    eps : float
        Added to the standard deviation (the reference uses 1e-10).

    Returns
    -------
    gt_normalized, pred_normalized : np.ndarray
        float64 arrays of the input shapes.

    Warns
    -----
    RuntimeWarning
        When a ground-truth column is constant while ``pred`` varies in it: that
        column of ``pred`` is then multiplied by ``1/eps`` and dominates any
        distance (the reference silently does the same).
    """
    gt = valid_feature_matrix(gt, name="gt", min_rows=1)
    pred = valid_feature_matrix(pred, name="pred", min_rows=1)
    if pred.shape[1] != gt.shape[1]:
        raise ParameterError(f"pred and gt must have the same feature dimension, got {pred.shape[1]} and {gt.shape[1]}")
    try:
        eps = float(eps)
    except (TypeError, ValueError):
        raise ParameterError(f"eps must be a small positive number, got {eps!r}") from None
    if not (np.isfinite(eps) and eps > 0):
        raise ParameterError(f"eps must be a small positive number, got {eps!r}")
    with np.errstate(over="ignore", invalid="ignore"):
        mean = gt.mean(axis=0)
        std = gt.std(axis=0)
    constant = std == 0.0
    blown_up = constant & np.any(pred != mean, axis=0)
    if np.any(blown_up):
        columns = np.flatnonzero(blown_up).tolist()
        warnings.warn(
            f"ground-truth feature columns {columns} are constant; the corresponding prediction "
            f"columns are scaled by 1/{eps:g} and will dominate FID / diversity",
            RuntimeWarning,
            stacklevel=2,
        )
    scale = std + eps
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        normalised = (gt - mean) / scale, (pred - mean) / scale
    return tuple(finite_result(part, "normalize_by (features too large for their spread)") for part in normalised)
