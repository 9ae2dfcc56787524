"""Text-to-motion metrics of the HumanML3D protocol (Guo et al., CVPR 2022).

Every function works on **embeddings** produced by the pretrained T2M evaluator
(:mod:`motionkit.t2m`): a text embedding and a motion embedding per sample,
512-d for the public checkpoint.  Distances are Euclidean.

Metrics
-------
- :func:`r_precision` -- top-1/2/3 retrieval accuracy of the paired motion among
  the motions of the same batch of 32 ("R-precision").
- :func:`matching_score` -- mean paired text-motion distance ("Matching Score",
  called "MM-Dist" / "Multimodal Dist" in later papers).
- :func:`multimodality` -- mean distance between motions generated for the same
  text ("MultiModality", "MModality").
- FID and Diversity are shared with the dance metrics:
  :func:`motionkit.metrics.fid.fid` and :func:`motionkit.metrics.diversity.diversity`.

Replications
------------
The protocol repeats the whole evaluation 20 times and reports
``mean ± 1.96·σ/√n`` with the population standard deviation (``ddof=0``),
as ``final_evaluations.py::get_metric_statistics`` of the reference does:
:func:`replicate` and :func:`replication_statistics`.

Sampling
--------
Random draws take an explicit ``rng``: a :class:`numpy.random.Generator`, an
``int`` seed, or a legacy :class:`numpy.random.RandomState`.  The reference
code draws from the global legacy state (``np.random.choice``); passing
``np.random.RandomState(s)`` reproduces its draws after ``np.random.seed(s)``
exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from ..exceptions import ParameterError
from ..util import as_random_source, valid_finite
from .validation import finite_result, real_array

__all__ = [
    "euclidean_distance_matrix",
    "r_precision",
    "matching_score",
    "multimodality",
    "replicate",
    "replication_statistics",
    "R_PRECISION_BATCH_SIZE",
    "MM_NUM_TIMES",
    "MM_NUM_SAMPLES",
    "MM_NUM_REPEATS",
    "REPLICATION_TIMES",
]

#: Batch size of R-precision in the protocol (31 distractors per query).
R_PRECISION_BATCH_SIZE = 32
#: Pairs drawn per text by the sampled MultiModality of the protocol.
MM_NUM_TIMES = 10
#: Texts and generations per text used for MultiModality in the protocol.
MM_NUM_SAMPLES = 100
MM_NUM_REPEATS = 30
#: Replications of the whole evaluation in the protocol.
REPLICATION_TIMES = 20


def _valid_embeddings(array, name: str, *, ndim: int = 2) -> np.ndarray:
    """Return ``array`` as a finite float64 array of ``ndim`` dims, else raise."""
    values = np.asarray(array)
    if values.dtype == object or not (
        np.issubdtype(values.dtype, np.floating) or np.issubdtype(values.dtype, np.integer)
    ):
        raise ParameterError(f"{name} must be a numeric array, got dtype {values.dtype}")
    expected = {2: "(N, D)", 3: "(C, R, D)"}[ndim]
    if values.ndim != ndim:
        raise ParameterError(f"{name} must have shape {expected}, got {values.shape}")
    if values.shape[-1] < 1:
        raise ParameterError(f"{name} has no embedding dimensions (shape {values.shape})")
    values = values.astype(np.float64, copy=False)
    valid_finite(values, name)
    return values


def _valid_pairs(text_emb, motion_emb):
    text = _valid_embeddings(text_emb, "text_emb")
    motion = _valid_embeddings(motion_emb, "motion_emb")
    if text.shape != motion.shape:
        raise ParameterError(
            "text_emb and motion_emb must be paired row by row with the same shape (N, D), "
            f"got {text.shape} and {motion.shape}"
        )
    return text, motion


def euclidean_distance_matrix(embeddings_a, embeddings_b) -> np.ndarray:
    """Pairwise Euclidean distances between the rows of two arrays.

    Parameters
    ----------
    embeddings_a : array_like, shape (..., N1, D)
    embeddings_b : array_like, shape (..., N2, D)
        Leading axes broadcast (a batch of matrices is allowed).

    Returns
    -------
    np.ndarray, shape (..., N1, N2)
        ``d[..., i, j] = ||a_i - b_j||``, computed as
        ``sqrt(-2 a·b + |a|² + |b|²)`` like the reference, with the radicand
        clamped at 0 (the reference gives NaN when rounding makes it negative).
    """
    a = real_array(embeddings_a, "embeddings_a")
    b = real_array(embeddings_b, "embeddings_b")
    if a.ndim < 2 or b.ndim < 2 or a.shape[-1] != b.shape[-1]:
        raise ParameterError(
            f"expected two arrays (..., N1, D) and (..., N2, D), got {a.shape} and {b.shape}"
        )
    # Same order of operations as the reference, so that ties in R-precision
    # sort identically.
    cross = -2.0 * np.matmul(a, np.swapaxes(b, -1, -2))
    squared_a = np.sum(np.square(a), axis=-1)[..., :, None]
    squared_b = np.sum(np.square(b), axis=-1)[..., None, :]
    return np.sqrt(np.maximum(cross + squared_a + squared_b, 0.0))


def r_precision(text_emb, motion_emb, *, batch_size: int = R_PRECISION_BATCH_SIZE, top_k: int = 3) -> np.ndarray:
    """R-precision: how often a text retrieves its own motion among a batch.

    The samples are cut into **consecutive** batches of ``batch_size`` pairs
    (the last partial batch is dropped, like the reference loader's
    ``drop_last=True``).  In each batch, the motions are ranked by distance to
    each text; a text scores a hit at ``k`` when its paired motion is among the
    ``k`` nearest.  Shuffle the pairs beforehand to mirror the reference's
    shuffled loader (:func:`motionkit.evaluation.t2m.evaluate_embeddings` does).

    Parameters
    ----------
    text_emb, motion_emb : array_like, shape (N, D)
        Paired embeddings: row ``i`` of both belongs to sample ``i``.
    batch_size : int, keyword-only
        Pairs per batch, 32 in the protocol (``batch_size - 1`` distractors).
        Other values give numbers that are not comparable with published ones.
    top_k : int, keyword-only
        Largest rank reported.

    Returns
    -------
    np.ndarray, shape (top_k,)
        Fraction of hits at rank 1..top_k over the ``(N // batch_size) *
        batch_size`` samples used (non-decreasing, in [0, 1]).

    Raises
    ------
    motionkit.ParameterError
        On unpaired or malformed inputs, ``top_k > batch_size``, or fewer than
        ``batch_size`` samples (no full batch).
    """
    text, motion = _valid_pairs(text_emb, motion_emb)
    batch_size = _positive_int(batch_size, "batch_size")
    top_k = _positive_int(top_k, "top_k")
    if top_k > batch_size:
        raise ParameterError(f"top_k must be <= batch_size ({batch_size}), got {top_k}")
    num_batches = text.shape[0] // batch_size
    if num_batches == 0:
        raise ParameterError(
            f"r_precision needs at least one full batch of {batch_size} pairs, got {text.shape[0]}"
        )
    used = num_batches * batch_size
    dim = text.shape[1]
    text_batches = text[:used].reshape(num_batches, batch_size, dim)
    motion_batches = motion[:used].reshape(num_batches, batch_size, dim)
    distances = euclidean_distance_matrix(text_batches, motion_batches)
    # Rank of the paired motion in each row, using the same sort as the
    # reference (np.argsort, default kind) so that exact ties resolve alike.
    order = np.argsort(distances, axis=-1)
    own = np.arange(batch_size)[None, :, None]
    rank_of_own = np.argmax(order == own, axis=-1)  # (num_batches, batch_size)
    hits = rank_of_own.reshape(-1)[:, None] < np.arange(1, top_k + 1)[None, :]
    return hits.sum(axis=0) / used


def matching_score(text_emb, motion_emb) -> float:
    """Matching score (MM-Dist): mean Euclidean distance of paired embeddings.

    Parameters
    ----------
    text_emb, motion_emb : array_like, shape (N, D)
        Paired embeddings.

    Returns
    -------
    float
        ``mean_i ||t_i - m_i||``.  The reference sums the trace of each batch's
        distance matrix and divides by the number of samples, which is the same
        quantity over the samples of its full batches; it does not depend on
        the batch size.
    """
    text, motion = _valid_pairs(text_emb, motion_emb)
    with np.errstate(over="ignore", invalid="ignore"):
        value = np.mean(np.linalg.norm(text - motion, axis=1))
    return float(finite_result(value, "matching_score (embeddings too large for a distance)"))


def multimodality(emb, *, n_pairs: int | None = None, rng=None) -> float:
    """MultiModality: mean distance between generations for the same text.

    Parameters
    ----------
    emb : array_like, shape (C, R, D)
        Motion embeddings of ``R`` generations for each of ``C`` texts
        (100 × 30 in the protocol).
    n_pairs : int or None, keyword-only
        ``None``: deterministic value over **all** ordered pairs ``(i, j)`` of
        generations of each text, self-pairs included.  It is the exact
        expectation of the sampled protocol, whose two independent draws can
        pick the same generation (multiply by ``R / (R - 1)`` for distinct pairs
        only).  An int (10 in the protocol): the reference's sampling -- two
        independent sets of ``n_pairs`` indices out of ``R``, each drawn without
        replacement, shared by all texts; the mean of the ``C × n_pairs``
        distances.
    rng : None, int, numpy.random.Generator or numpy.random.RandomState, keyword-only
        Source of the sampled draws (ignored when ``n_pairs`` is None).  Pass
        ``np.random.RandomState(seed)`` to reproduce the reference after
        ``np.random.seed(seed)``; None draws unseeded (not reproducible).

    Returns
    -------
    float

    Raises
    ------
    motionkit.ParameterError
        On a malformed array, fewer than 2 generations per text, or
        ``n_pairs >= R`` (the reference asserts ``R > n_pairs``).
    """
    values = _valid_embeddings(emb, "emb", ndim=3)
    num_texts, num_repeats, _ = values.shape
    if num_texts < 1 or num_repeats < 2:
        raise ParameterError(
            f"multimodality needs at least 1 text and 2 generations per text, got shape {values.shape}"
        )
    if n_pairs is None:
        squared = np.sum(np.square(values), axis=-1)
        gram = np.einsum("crd,csd->crs", values, values)
        radicand = squared[:, :, None] + squared[:, None, :] - 2.0 * gram
        distances = np.sqrt(np.maximum(radicand, 0.0))
        # The diagonal is exactly 0; the Gram form can leave rounding there.
        distances[:, np.arange(num_repeats), np.arange(num_repeats)] = 0.0
        return float(finite_result(distances.mean(), "multimodality (embeddings too large for a distance)"))
    n_pairs = _positive_int(n_pairs, "n_pairs")
    if n_pairs >= num_repeats:
        raise ParameterError(
            f"n_pairs ({n_pairs}) must be smaller than the number of generations per text "
            f"({num_repeats}), as the reference asserts; got emb of shape {values.shape}"
        )
    source = as_random_source(rng)
    first = source.choice(num_repeats, n_pairs, replace=False)
    second = source.choice(num_repeats, n_pairs, replace=False)
    with np.errstate(over="ignore", invalid="ignore"):
        value = np.linalg.norm(values[:, first] - values[:, second], axis=2).mean()
    return float(finite_result(value, "multimodality (embeddings too large for a distance)"))


def replication_statistics(values):
    """Mean and 95% interval half-width of replicated metric values.

    Parameters
    ----------
    values : array_like, shape (n, ...)
        One row per replication (a scalar metric or a vector such as the three
        R-precision values).

    Returns
    -------
    mean, ci95 : np.ndarray or float
        ``mean(values, axis=0)`` and ``1.96 * std(values, axis=0, ddof=0) /
        sqrt(n)`` -- the population standard deviation, as the reference's
        ``get_metric_statistics``.
    """
    array = real_array(values, "values", allow_bool=True)
    if array.ndim < 1 or array.shape[0] < 1:
        raise ParameterError(f"values must have one row per replication, got shape {array.shape}")
    valid_finite(array, "replicated values")
    with np.errstate(over="ignore", invalid="ignore"):
        mean = finite_result(np.mean(array, axis=0), "replication_statistics (values too large for a mean)")
        ci95 = finite_result(1.96 * np.std(array, axis=0) / math.sqrt(array.shape[0]),
                             "replication_statistics (values too large for a spread)")
    if mean.ndim == 0:
        return float(mean), float(ci95)
    return mean, ci95


def replicate(fn: Callable, *, n: int = REPLICATION_TIMES, rng=0):
    """Run ``fn(rng)`` ``n`` times and summarise as mean ± 95% interval.

    Parameters
    ----------
    fn : callable
        ``fn(generator)`` returns one replication's value: a float, an array
        (e.g. R-precision top-1..3) or a dict mapping names to such values.
        All calls share one generator, drawn from in sequence, so the
        replications differ and the whole run is reproducible.
    n : int, keyword-only
        Number of replications (20 in the protocol).
    rng : numpy.random.Generator, numpy.random.RandomState or int, keyword-only
        Random source or seed.

    Returns
    -------
    mean, ci95
        As :func:`replication_statistics`; dicts of the same keys when ``fn``
        returns dicts.
    """
    if not callable(fn):
        raise ParameterError(f"fn must be callable, got {fn!r}")
    n = _positive_int(n, "n")
    source = as_random_source(rng)
    results = [fn(source) for _ in range(n)]
    if isinstance(results[0], Mapping):
        keys = list(results[0])
        for result in results[1:]:
            if not isinstance(result, Mapping) or list(result) != keys:
                raise ParameterError("fn must return dicts with the same keys in every replication")
        means, cis = {}, {}
        for key in keys:
            means[key], cis[key] = replication_statistics([result[key] for result in results])
        return means, cis
    return replication_statistics(results)


def _positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ParameterError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
