"""``mcm eval t2m``: the text-to-motion protocol of Guo et al. (CVPR 2022), as the MCM paper reports it.

Per replication ``r`` (seed ``seed + r``; 20 in the paper):

1. one caption and window per test clip (``motionkit.data.MotionWindows``,
   lengths rounded down to multiples of 4, at most 196 frames);
2. a motion generated for each caption with the window's length
   (:func:`mcm.generate`; raw features);
3. generated motions, ground-truth windows and captions embedded with the
   user's T2M evaluator (:class:`motionkit.t2m.T2MEvaluator`; captions as GloVe
   + POS arrays by :func:`motionkit.t2m.encode_captions`);
4. R-precision (top 1-3), matching score (MM Dist), FID, diversity and, with
   ``mm_captions``, MultiModality by
   :func:`motionkit.evaluation.t2m.evaluate_embeddings` (one replication each).

The five metrics are reported as mean and 95 % half-width ``1.96 std / sqrt(R)``
over the replications (the protocol's ``get_metric_statistics``), in the
column order of the paper's table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from .eval_aist import interval

#: (summary key, table header) in the paper's column order.
TABLE_COLUMNS = (
    ("r_precision_top1", "R-Prec Top-1 ↑"),
    ("r_precision_top2", "Top-2 ↑"),
    ("r_precision_top3", "Top-3 ↑"),
    ("fid", "FID ↓"),
    ("matching_score", "MM Dist ↓"),
    ("diversity", "Diversity →"),
    ("multimodality", "MModality ↑"),
)
#: Signature of a sampler: (captions, frames, seed) -> (len(captions), frames, 263) raw features.
TextSampler = Callable[[list, int, int], np.ndarray]


def _generate_by_length(sampler: TextSampler, captions: list, lengths: np.ndarray, seed: int) -> list:
    """One motion per caption with its own length (one sampler call per distinct length)."""
    motions = [None] * len(captions)
    for offset, length in enumerate(np.unique(lengths)):
        rows = np.flatnonzero(lengths == length)
        batch = sampler([captions[i] for i in rows], int(length), seed + 7919 * offset)
        for row, motion in zip(rows, batch):
            motions[row] = np.asarray(motion, dtype=np.float32)
    return motions


def _replication(windows, evaluator, word_vectors, sampler, seed, mm_captions, mm_repeats, options) -> dict:
    from motionkit.evaluation.t2m import evaluate_embeddings
    from motionkit.t2m import encode_captions

    rng = np.random.default_rng(seed)
    batch = windows.batch(np.arange(len(windows)), rng)
    lengths = batch["length"].astype(np.int64)
    raw_gt = batch["motion"] * windows.std + windows.mean  # the windows are normalised; the evaluator wants raw
    generated = _generate_by_length(sampler, batch["caption"], lengths, seed)
    words, pos, token_lengths = encode_captions(batch["tokens"], word_vectors)
    arrays = {
        "text": evaluator.embed_texts(words, pos, token_lengths),
        "motion": evaluator.embed_motions(generated),
        "gt_motion": evaluator.embed_motions(raw_gt, lengths),
    }
    if mm_captions:
        chosen = rng.choice(len(windows), size=min(int(mm_captions), len(windows)), replace=False)
        repeated = [batch["caption"][i] for i in chosen for _ in range(int(mm_repeats))]
        mm = _generate_by_length(sampler, repeated, np.repeat(lengths[chosen], int(mm_repeats)), seed + 1)
        arrays["mm_motion"] = evaluator.embed_motions(mm).reshape(len(chosen), int(mm_repeats), -1)
    return evaluate_embeddings(arrays, seed=seed, replications=1, **options)["summary"]


def run_eval_t2m(
    data_dir,
    sampler: TextSampler,
    evaluator,
    word_vectors: Mapping,
    *,
    split: str = "test",
    replications: int = 20,
    seed: int = 0,
    mm_captions: int = 0,
    mm_repeats: int = 30,
    diversity_times: int | None = 300,
    mm_times: int | None = 10,
    out_path=None,
    provenance: dict | None = None,
) -> dict:
    """The T2M protocol over ``replications`` generations.

    Parameters
    ----------
    data_dir : path
        HumanML3D-style folder with ``texts/`` (``caption#word/POS ...#start#end``)
        and the split list.
    sampler : callable
        ``sampler(captions, frames, seed) -> (len(captions), frames, 263)`` raw features.
    evaluator : motionkit.t2m.T2MEvaluator
    word_vectors : Mapping[str, (300,) array]
        GloVe table (:func:`motionkit.t2m.load_word_vectors`).
    split : str
    replications : int
    seed : int
    mm_captions, mm_repeats : int
        MultiModality: ``mm_repeats`` generations for ``mm_captions`` captions
        (protocol: 100 x 30); 0 captions leaves it out.
    diversity_times, mm_times : int or None
        Sampled pairs (protocol: 300 and 10), passed to ``evaluate_embeddings``.
    out_path : path, optional
        Write the report JSON here (atomically).
    provenance : dict, optional
        Merged into the report.

    Returns
    -------
    dict
        ``{"metrics": {key: {"mean", "std", "ci95", "values"}}, "table": str, ...}``.
    """
    import motionkit
    from motionkit import ParameterError
    from motionkit.data import MotionWindows
    from motionkit.io import save_json

    if int(replications) < 1:
        raise ParameterError(f"replications must be >= 1, got {replications}")
    windows = MotionWindows(data_dir, split=split, max_frames=196, min_frames=40, unit_length=4, normalize=True)
    options = {"diversity_times": diversity_times, "mm_times": mm_times}
    runs = [
        _replication(windows, evaluator, word_vectors, sampler, seed + r, mm_captions, mm_repeats, options)
        for r in range(int(replications))
    ]
    keys = [key for key, _ in TABLE_COLUMNS if key in runs[0]]
    metrics = {key: interval([run[key] for run in runs]) for key in keys}
    report = {
        "protocol": "t2m (Guo et al. 2022)",
        "split": split,
        "clips": len(windows),
        "seed": int(seed),
        "replications": int(replications),
        "metrics": metrics,
        "table": paper_table(metrics),
        "runs": runs,
        "motionkit_version": motionkit.__version__,
        **(provenance or {}),
    }
    if out_path is not None:
        save_json(Path(out_path), report)
    return report


def paper_table(metrics: dict) -> str:
    """A markdown table in the paper's layout: ``mean±ci95`` per column (``-`` when absent)."""
    header = "| " + " | ".join(title for _, title in TABLE_COLUMNS) + " |"
    rule = "|" + "---|" * len(TABLE_COLUMNS)
    cells = []
    for key, _ in TABLE_COLUMNS:
        value = metrics.get(key)
        cells.append("-" if value is None else f"{value['mean']:.3f}±{value['ci95']:.3f}")
    return "\n".join([header, rule, "| " + " | ".join(cells) + " |"])


def checkpoint_text_sampler(loaded, *, steps=None, sampler=None, guidance_text=None, device="cpu") -> TextSampler:
    """A :data:`TextSampler` over :func:`mcm.generate` (text only, long-form past the window)."""
    from .sample import generate

    def sample(captions, frames, seed):
        return generate(loaded, list(captions), frames=frames, steps=steps, sampler=sampler,
                        guidance_text=guidance_text, seed=seed, device=device)

    return sample
