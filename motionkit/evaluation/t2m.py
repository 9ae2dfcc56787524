"""The text-to-motion protocol on cached evaluator embeddings.

:func:`evaluate_embeddings` reads the embeddings a user computed once with the
T2M evaluator (:mod:`motionkit.t2m`, or any port of it) and runs the metrics
of Guo et al. (CVPR 2022) with their constants: R-precision on shuffled
batches of 32, matching score, FID against the ground-truth embeddings,
diversity over 300 sampled pairs, MultiModality over 10 sampled pairs per
text, replicated ``replications`` times with ``mean ± 1.96·σ/√n``.

Embedding file (``.npz``)
-------------------------
``text`` (N, D)
    Text embeddings of the evaluated captions.
``motion`` (N, D)
    Embeddings of the generated motions, row ``i`` generated from caption ``i``.
``gt_motion`` (M, D)
    Embeddings of the ground-truth test motions (FID reference).
``mm_motion`` (C, R, D), optional
    ``R`` generations for each of ``C`` captions (100 × 30 in the protocol).

Only the arrays the requested metrics need must be present.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_int
from ..metrics.diversity import diversity
from ..metrics.fid import fid
from ..metrics.t2m import (
    MM_NUM_TIMES,
    R_PRECISION_BATCH_SIZE,
    matching_score,
    multimodality,
    r_precision,
    replicate,
)

__all__ = ["evaluate_embeddings", "T2M_METRICS", "DIVERSITY_TIMES"]

#: Metric names accepted by :func:`evaluate_embeddings`, in report order.
T2M_METRICS = ("r_precision", "matching_score", "fid", "diversity", "multimodality")
#: Sampled pairs of the protocol's diversity.
DIVERSITY_TIMES = 300
_TOP_K = 3
_NEEDS = {
    "r_precision": ("text", "motion"),
    "matching_score": ("text", "motion"),
    "fid": ("motion", "gt_motion"),
    "diversity": ("motion",),
    "multimodality": ("mm_motion",),
}


def _read_arrays(path_or_mapping) -> tuple[dict, str]:
    if isinstance(path_or_mapping, Mapping):
        return {str(key): path_or_mapping[key] for key in path_or_mapping}, "<mapping>"
    if not isinstance(path_or_mapping, (str, os.PathLike)):
        raise ParameterError(
            f"expected a path to an .npz file or a mapping of arrays, got {type(path_or_mapping).__name__}"
        )
    path = os.fspath(path_or_mapping)
    if not os.path.lexists(path):
        raise ParameterError(f"embedding file not found: {path!r}")
    from ..io import InputFileError, load_npz

    try:  # a regular file; members' headers checked (numeric, frame and byte limits) before data
        with load_npz(path) as archive:
            return {key: archive[key] for key in archive.files}, path
    except InputFileError as error:
        if "not a valid .npz archive" in str(error):
            raise ParameterError(f"{path!r} is not an .npz archive; expected numpy.savez(..., text=, motion=, "
                                 "gt_motion=[, mm_motion=])") from None
        raise
    except OSError as error:
        raise ParameterError(f"could not read the arrays of {path!r}: {error.strerror or error}") from None


def _numeric(arrays: dict, key: str, ndim: int, shape_text: str) -> np.ndarray:
    array = np.asarray(arrays[key])
    if array.dtype == object or not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ):
        raise ParameterError(f"array {key!r} must be numeric, got dtype {array.dtype}")
    if array.ndim != ndim:
        raise ParameterError(f"array {key!r} must have shape {shape_text}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"array {key!r} contains NaN or inf values")
    return array.astype(np.float64, copy=False)


def _selected_metrics(metrics, arrays: dict) -> tuple[list, dict]:
    if metrics is None:
        metrics = ["t2m"]
    elif isinstance(metrics, str):
        metrics = [metrics]
    selected, explicit = [], set()
    for name in metrics:
        if name != "t2m" and name not in T2M_METRICS:
            raise ParameterError(f"unknown text-to-motion metric {name!r}; expected one of {list(T2M_METRICS)} or 't2m'")
        if name != "t2m":
            explicit.add(name)
        for item in T2M_METRICS if name == "t2m" else (name,):
            if item not in selected:
                selected.append(item)
    if not selected:
        raise ParameterError("metrics is empty; name at least one of " + ", ".join(T2M_METRICS))
    notes = {}
    # "t2m" (and the default) include MultiModality only when the file can
    # provide it; naming the metric explicitly makes its array required.
    if "multimodality" in selected and "multimodality" not in explicit and "mm_motion" not in arrays:
        selected.remove("multimodality")
        notes["multimodality"] = "skipped: the file has no mm_motion array"
    return [name for name in T2M_METRICS if name in selected], notes


def _sample_count(value, name: str):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ParameterError(f"{name} must be a positive integer or None (all pairs), got {value!r}")
    return int(value)


def evaluate_embeddings(
    path_or_mapping,
    *,
    metrics=None,
    seed: int = 0,
    replications: int = 1,
    diversity_times: int | None = DIVERSITY_TIMES,
    mm_times: int | None = MM_NUM_TIMES,
    batch_size: int = R_PRECISION_BATCH_SIZE,
    shuffle: bool = True,
) -> dict:
    """Text-to-motion metrics of cached evaluator embeddings.

    Parameters
    ----------
    path_or_mapping : str, os.PathLike or Mapping
        An ``.npz`` file (or a dict) with the arrays ``text`` (N, D),
        ``motion`` (N, D), ``gt_motion`` (M, D) and optionally ``mm_motion``
        (C, R, D); see the module docstring.
    metrics : None, str or sequence of str, keyword-only
        Any of ``"r_precision"``, ``"matching_score"``, ``"fid"``,
        ``"diversity"``, ``"multimodality"``, or ``"t2m"`` for all five.
        ``None`` = ``"t2m"``.  Through ``"t2m"``, MultiModality is computed only
        when the file has ``mm_motion`` (``info`` says so otherwise); a metric
        named explicitly requires its arrays.
    seed : int, keyword-only
        Seed of the one ``numpy.random.Generator`` used for all draws (batch
        shuffling, diversity and MultiModality pairs), in that order within each
        replication.
    replications : int, keyword-only
        Repetitions of the sampled metrics (20 in the protocol).  With fixed
        embeddings, what varies is the batch composition of R-precision and
        the sampled pairs; matching score and FID do not vary (interval 0).
    diversity_times : int or None, keyword-only
        Pairs of the sampled diversity (300); ``None`` for the all-pairs mean
        of :func:`motionkit.metrics.diversity`.  The reference requires
        ``N > diversity_times``.
    mm_times : int or None, keyword-only
        Pairs per text of the sampled MultiModality (10); ``None`` for all pairs.
    batch_size : int, keyword-only
        R-precision batch (32; other values are not comparable with papers).
    shuffle : bool, keyword-only
        Shuffle the pairs before cutting R-precision batches, as the reference
        loader does (``shuffle=True, drop_last=True``).  ``False`` keeps the
        file order.

    Returns
    -------
    dict
        ``{"summary": {...}, "per_sequence": [], "info": {...}}`` for
        :func:`motionkit.report.render`.  Summary keys:
        ``r_precision_top1..3``, ``matching_score``, ``fid``, ``diversity``,
        ``multimodality`` (those requested); with ``replications > 1`` each is
        the mean and ``<key>_ci95`` the 95% interval half-width.

    Raises
    ------
    motionkit.ParameterError
        Not an ``.npz``; a needed array missing; bad shapes or embedding sizes
        that differ; fewer than ``batch_size`` pairs for R-precision, fewer
        than ``diversity_times + 1`` motions, or fewer than ``mm_times + 1``
        generations per text.

    Notes
    -----
    Matching score is the mean over all N pairs.  R-precision uses the
    ``N // batch_size`` full batches; the reference's ``drop_last`` loader
    also leaves the remaining pairs out of the matching score, FID and
    diversity, which is the same when N is a multiple of the batch size (as
    embeddings collected from that loader are).
    """
    arrays, source = _read_arrays(path_or_mapping)
    selected, notes = _selected_metrics(metrics, arrays)
    needed = sorted({key for name in selected for key in _NEEDS[name]})
    missing = [key for key in needed if key not in arrays]
    if missing:
        raise ParameterError(
            f"the metrics {selected} need the arrays {needed}; {source} lacks {missing} "
            f"(it has {sorted(arrays)})"
        )
    replications = valid_int(replications, name="replications")
    batch_size = valid_int(batch_size, name="batch_size", minimum=_TOP_K)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ParameterError(f"seed must be an integer, got {seed!r}")
    diversity_times = _sample_count(diversity_times, "diversity_times")
    mm_times = _sample_count(mm_times, "mm_times")
    data = _embedding_arrays(arrays, needed)
    num_pairs = data["motion"].shape[0] if "motion" in data else None
    _check_sizes(selected, data, num_pairs, batch_size, diversity_times, mm_times)
    summary = _replicated_scores(selected, data, num_pairs, batch_size, shuffle, diversity_times, mm_times,
                                 replications, seed)
    info = _t2m_info(selected, data, source, num_pairs, batch_size, shuffle, diversity_times, mm_times,
                     replications, seed)
    info.update(notes)
    return {"summary": summary, "per_sequence": [], "info": info}


def _embedding_arrays(arrays: dict, needed) -> dict:
    """The needed arrays as float64, checked: numeric, finite, one embedding size, text/motion paired."""
    shapes = {"text": (2, "(N, D)"), "motion": (2, "(N, D)"), "gt_motion": (2, "(M, D)"),
              "mm_motion": (3, "(C, R, D)")}
    data = {key: _numeric(arrays, key, *shapes[key]) for key in shapes if key in needed}
    dims = {key: value.shape[-1] for key, value in data.items()}
    if len(set(dims.values())) > 1:
        raise ParameterError(f"all embeddings must have the same size D, got {dims}")
    if "text" in data and data["text"].shape != data["motion"].shape:
        raise ParameterError(
            "text and motion must be paired row by row (same shape (N, D)), "
            f"got {data['text'].shape} and {data['motion'].shape}"
        )
    return data


def _check_sizes(selected, data, num_pairs, batch_size, diversity_times, mm_times) -> None:
    if "r_precision" in selected and num_pairs < batch_size:
        raise ParameterError(f"R-precision needs at least one full batch of {batch_size} pairs, got N={num_pairs}")
    if "matching_score" in selected and num_pairs < 1:
        raise ParameterError("matching_score needs at least one text-motion pair, got N=0")
    if "fid" in selected:
        for key in ("motion", "gt_motion"):
            if data[key].shape[0] < 2:
                raise ParameterError(f"FID needs at least 2 rows in {key!r}, got {data[key].shape[0]}")
    if "diversity" in selected:
        needed_rows = 2 if diversity_times is None else diversity_times + 1
        if num_pairs < needed_rows:
            raise ParameterError(
                f"diversity with diversity_times={diversity_times} needs more than "
                f"{needed_rows - 1} motions (the reference asserts N > diversity_times), got N={num_pairs}"
            )
    if "multimodality" in selected:
        num_texts, num_repeats = data["mm_motion"].shape[:2]
        needed_repeats = 2 if mm_times is None else mm_times + 1
        if num_texts < 1 or num_repeats < needed_repeats:
            raise ParameterError(
                f"multimodality with mm_times={mm_times} needs at least 1 text and {needed_repeats} "
                f"generations per text, got mm_motion of shape {data['mm_motion'].shape}"
            )


def _replicated_scores(selected, data, num_pairs, batch_size, shuffle, diversity_times, mm_times,
                       replications, seed) -> dict:
    """Summary values (means over the replications, with ``_ci95`` half-widths when > 1)."""
    deterministic = {}
    if "matching_score" in selected:
        deterministic["matching_score"] = matching_score(data["text"], data["motion"])
    if "fid" in selected:
        deterministic["fid"] = fid(data["motion"], data["gt_motion"])

    def one_replication(generator) -> dict:
        values = {}
        if "r_precision" in selected:
            order = generator.permutation(num_pairs) if shuffle else np.arange(num_pairs)
            top = r_precision(data["text"][order], data["motion"][order], batch_size=batch_size, top_k=_TOP_K)
            for k in range(_TOP_K):
                values[f"r_precision_top{k + 1}"] = float(top[k])
        values.update(deterministic)
        if "diversity" in selected:
            values["diversity"] = diversity(data["motion"], n_pairs=diversity_times, rng=generator)
        if "multimodality" in selected:
            values["multimodality"] = multimodality(data["mm_motion"], n_pairs=mm_times, rng=generator)
        return values

    means, intervals = replicate(one_replication, n=int(replications), rng=np.random.default_rng(int(seed)))
    order = ["r_precision_top1", "r_precision_top2", "r_precision_top3", "matching_score", "fid", "diversity",
             "multimodality"]
    summary = {}
    for key in order:
        if key in means:
            summary[key] = float(means[key])
            if replications > 1:
                summary[f"{key}_ci95"] = float(intervals[key])
    return summary


def _t2m_info(selected, data, source, num_pairs, batch_size, shuffle, diversity_times, mm_times,
              replications, seed) -> dict:
    info = {"protocol": "text-to-motion (Guo et al. 2022)", "source": source, "metrics": ",".join(selected)}
    if num_pairs is not None:
        info["pairs"] = int(num_pairs)
    if "r_precision" in selected:
        info["batch_size"] = int(batch_size)
        info["pairs_in_full_batches"] = int(num_pairs // batch_size * batch_size)
        info["shuffle"] = bool(shuffle)
    if "gt_motion" in data:
        info["gt_motions"] = int(data["gt_motion"].shape[0])
    if "diversity" in selected:
        info["diversity_times"] = "all pairs" if diversity_times is None else diversity_times
    if "multimodality" in selected:
        info["mm_texts"], info["mm_repeats"] = (int(v) for v in data["mm_motion"].shape[:2])
        info["mm_times"] = "all pairs" if mm_times is None else mm_times
    info["embedding_dim"] = int(next(iter(data.values())).shape[-1])
    info["replications"] = int(replications)
    if replications > 1:
        info["interval"] = "1.96*std(ddof=0)/sqrt(replications)"
    info["seed"] = int(seed)
    return info
