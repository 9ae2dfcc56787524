"""Diversity of a feature set: the mean Euclidean distance between samples.

Two published definitions, selected by ``n_pairs``:

- ``n_pairs=None`` -- the mean over **all** ``N(N-1)/2`` unordered pairs
  (Bailando ``calculate_avg_distance`` / ``calc_diversity``, mint "Dist"):
  Div_k and Div_g of the AIST++ benchmarks.
- ``n_pairs=k`` -- the sampled protocol of text-to-motion
  (``utils/metrics.py::calculate_diversity``): two independent draws of ``k``
  row indices without replacement, ``first`` and ``second``, and the mean of
  ``||f[first] - f[second]||``.  The draws are made exactly as the reference
  makes them (``choice(N, k, replace=False)`` twice, first then second) but on
  the generator passed in, so a :class:`numpy.random.RandomState` in the same
  state as the reference's global ``np.random`` reproduces its number.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import pdist

from ..exceptions import ParameterError
from ..util import as_random_source, valid_feature_matrix
from .validation import finite_result

__all__ = ["diversity"]


def diversity(feats, *, n_pairs=None, rng=None) -> float:
    """Mean Euclidean distance between feature vectors of one set.

    Parameters
    ----------
    feats : array_like, shape (N, D)
        One feature vector per sample (for Div_k / Div_g: the generated set
        normalised with :func:`motionkit.metrics.normalize_by`).
    n_pairs : int or None
        ``None``: average over all ``N(N-1)/2`` unordered pairs (Bailando).
        An int ``k`` (``1 <= k <= N``): the text-to-motion sampled protocol
        with ``k`` pairs (300 in the HumanML3D evaluation).
    rng : None, int, numpy.random.Generator or numpy.random.RandomState
        Source of the sampled pairs (ignored when ``n_pairs`` is None).  Pass
        ``np.random.RandomState(seed)`` to reproduce the reference after
        ``np.random.seed(seed)``; an int seeds a fresh ``default_rng``; None
        draws unseeded (not reproducible).

    Returns
    -------
    float
        The mean distance, in feature units.

    Raises
    ------
    motionkit.ParameterError
        If ``feats`` is not ``(N, D)`` with N >= 2, holds NaN, or ``n_pairs`` is
        not an int in ``[1, N]``.

    Examples
    --------
    >>> import numpy as np
    >>> diversity(np.array([[0.0, 0.0], [3.0, 4.0]]))
    5.0
    """
    feats = valid_feature_matrix(feats, name="feats", min_rows=2)
    num_samples = feats.shape[0]
    if n_pairs is None:
        # pdist evaluates sqrt(sum((a - b)^2)) pair by pair, the same arithmetic
        # as the reference double loop over np.linalg.norm, in compiled code.
        with np.errstate(over="ignore", invalid="ignore"):
            value = np.mean(pdist(feats, metric="euclidean"))
        return float(finite_result(value, "diversity (features too large for a Euclidean distance)"))
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, (int, np.integer)):
        raise ParameterError(f"n_pairs must be None or an int, got {n_pairs!r}")
    if not 1 <= n_pairs <= num_samples:
        raise ParameterError(f"n_pairs must be between 1 and the number of samples ({num_samples}), got {n_pairs}")
    generator = as_random_source(rng)
    first = generator.choice(num_samples, int(n_pairs), replace=False)
    second = generator.choice(num_samples, int(n_pairs), replace=False)
    with np.errstate(over="ignore", invalid="ignore"):
        value = np.linalg.norm(feats[first] - feats[second], axis=1).mean()
    return float(finite_result(value, "diversity (features too large for a Euclidean distance)"))
