"""Fréchet gesture distance (FGD) between two sets of encoder features.

Reference: PantoMatrix ``emage_evaltools/mertic.py::FGD.frechet_distance``
(EMAGE): the features of every 16 frames of every clip (the FGD encoder,
:mod:`motionkit.speech`) are pooled per set, and

    ``FGD = ||mu_1 - mu_2||^2 + tr(S_1) + tr(S_2) - 2 tr(((S_1 + eps I)(S_2 + eps I))^(1/2))``

with ``ddof=1`` covariances and ``eps = 1e-6``: unlike the dance FID
(:func:`motionkit.metrics.fid`), a ridge is added to both covariances inside
the square root (not in the traces).  ``eps=0`` gives the plain Fréchet distance.
The trace of the square root is computed as in :mod:`motionkit.metrics.fid`
(real, stable); it equals the reference's ``scipy.linalg.sqrtm`` real part.
"""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from ..exceptions import ParameterError
from .fid import _trace_sqrt_product, feature_statistics
from .validation import finite_result

__all__ = ["fgd", "FGD_EPS"]

#: Ridge added to both covariances inside the square root (the reference's ``eps``).
FGD_EPS = 1e-6


def fgd(pred, gt, *, eps: float = FGD_EPS) -> float:
    """FGD between generated and real feature sets.

    Parameters
    ----------
    pred, gt : array_like, shape (N1, D) and (N2, D)
        Encoder features, one row per 16 frames (N >= 2).
    eps : float, keyword-only
        Ridge on both covariances inside the square root (>= 0).

    Returns
    -------
    float

    >>> feats = np.random.default_rng(0).normal(size=(60, 3))
    >>> abs(fgd(feats, feats)) < 1e-5
    True
    """
    # 240 x 240 covariances and eigendecompositions: one BLAS thread is ~40 ms, a contended pool
    # of them seconds.
    with threadpool_limits(limits=1, user_api="blas"):
        statistics = feature_statistics(pred, gt)
        (mu1, sigma1), (mu2, sigma2) = statistics["pred"], statistics["gt"]
        try:
            eps = float(eps)
        except (TypeError, ValueError):
            raise ParameterError(f"eps must be a number >= 0, got {eps!r}") from None
        if not np.isfinite(eps) or eps < 0:
            raise ParameterError(f"eps must be a number >= 0, got {eps!r}")
        with np.errstate(over="ignore", invalid="ignore"):
            ridge = np.eye(len(sigma1)) * eps
            diff = mu1 - mu2
            value = (diff @ diff + np.trace(sigma1) + np.trace(sigma2)
                     - 2.0 * _trace_sqrt_product(sigma1 + ridge, sigma2 + ridge))
    return float(finite_result(value, "fgd (features too large for a covariance)"))
