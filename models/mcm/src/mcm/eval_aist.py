"""``mcm eval aist``: full-length dances for AIST++ clips, scored on the Bailando protocol.

For every clip of the chosen splits of a converted AIST++ folder, a dance as
long as the clip is generated from the clip's audio rows
(``audio_features/{id}.npy``, the converter's recipe, frame-aligned at 20 FPS)
and a caption (the clip's first ``texts/{id}.txt`` caption, a fixed one, or
none), with :mod:`mcm.longform`'s overlapping windows.  The samples are written
as ``(T, 263)`` raw features and scored with
:func:`motionkit.evaluation.dance.evaluate_dance` (FID_k, FID_g, Div_k, Div_g,
BAS; upsampled 20 -> 60 FPS inside motionkit), once per replication (seed
``seed + r``).

Reference bank (``reference``):

- ``"hml263"`` (default): the clips' own ``new_joint_vecs`` decoded exactly as
  the samples are (``hml263_to_joints``, 20 -> 60 FPS), so the scores measure
  the model and not the 60 -> 20 FPS conversion or the retargeting to the
  HumanML3D skeleton (a perfect model scores FID 0);
- ``"joints60"``: the converter's original 60-FPS capture joints (first 22),
  Bailando's reference; the conversion's own error enters the FIDs.

Which clips the bank holds (``bank``): ``"all"`` (default, Bailando's: every
whole sequence of the folder, ``full_all.txt``, else ``all.txt``) or ``"evaluated"`` (the evaluated splits' own
clips: generated and real sets of the same music, where a perfect model scores
FID 0).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Literal

import numpy as np

REFERENCES = ("hml263", "joints60")
BANKS = ("all", "evaluated")
METRICS = ("fid_k", "fid_g", "div_k", "div_g", "bas")
#: Signature of a sampler: (clip id, audio rows (T, A), caption, frames, seed) -> (frames, 263) raw features.
ClipSampler = Callable[[str, np.ndarray, str, int, int], np.ndarray]


def split_clips(data_dir, splits) -> list[str]:
    """Clip ids of the whole sequences of split lists of a converted folder, sorted, without repeats.

    ``full_{split}.txt`` (the whole sequences of a folder whose ``{split}.txt``
    lists training slices, the paper's protocol: "the complete dance motion
    sequences from the validation and test sets") when present, else ``{split}.txt``.
    Read by :meth:`motionkit.data.ConvertedFolder.split_ids`: bare names only (an id
    ``../x`` would read and write outside the folders), regular UTF-8 files.
    """
    from motionkit import ParameterError
    from motionkit.data import ConvertedFolder
    from motionkit.folder_layout import full_list

    folder = ConvertedFolder(data_dir)
    ids: set[str] = set()
    for split in splits:
        whole = full_list(split)
        ids.update(folder.split_ids(whole[: -len(".txt")] if (folder.root / whole).is_file() else split))
    if not ids:
        raise ParameterError(f"splits {list(splits)} of {folder.root} list no clips")
    return sorted(ids)


def clip_caption(data_dir, clip: str, caption: str | None) -> str:
    """``caption`` when given, else the clip's first folder caption (``""`` without one)."""
    import os

    from motionkit.io import read_text_file

    if caption is not None:
        return caption
    path = Path(data_dir) / "texts" / f"{clip}.txt"
    if not os.path.lexists(path):
        return ""
    lines = [line for line in read_text_file(path, max_bytes=1 << 20).splitlines() if line.strip()]
    return lines[0].split("#")[0].strip() if lines else ""


def _write_reference(data_dir, clips, reference: str, out_dir: Path) -> dict:
    from motionkit.evaluation.dance import load_prediction, reference_bank, reference_paths
    from motionkit.io import save_npy

    if reference == "joints60":
        paths = reference_paths(data_dir)
        missing = [clip for clip in clips if clip not in paths]
        if missing:
            from motionkit import ParameterError

            raise ParameterError(f"{len(missing)} clips have no joints60/ file in {data_dir} (first: {missing[0]})")
        return reference_bank({clip: paths[clip] for clip in clips}, num_joints=22)
    folder = out_dir / "reference_joints60"
    for clip in clips:
        joints, _ = load_prediction(Path(data_dir) / "new_joint_vecs" / f"{clip}.npy", fps=20, kind="hml263")
        save_npy(folder / f"{clip}.npy", joints.astype(np.float32))
    return reference_bank(reference_paths(folder), num_joints=22)


def _generate_all(data_dir, clips, sampler: ClipSampler, caption, seed: int, folder: Path) -> list[dict]:
    import os

    from motionkit import ParameterError
    from motionkit.io import load_npy, read_npy_header, save_npy

    records = []
    for clip in clips:
        motion_path = Path(data_dir) / "new_joint_vecs" / f"{clip}.npy"
        audio_path = Path(data_dir) / "audio_features" / f"{clip}.npy"
        if not os.path.lexists(audio_path):
            raise ParameterError(f"{audio_path}: no audio rows for clip {clip} (convert with audio features)")
        audio = load_npy(audio_path)  # regular files, headers checked before data
        frames = min((read_npy_header(motion_path).shape or (0,))[0], len(audio))
        text = clip_caption(data_dir, clip, caption)
        motion = np.asarray(sampler(clip, audio[:frames], text, frames, seed), dtype=np.float32)
        if motion.shape != (frames, 263) or not np.all(np.isfinite(motion)):
            raise ParameterError(f"sampler gave {motion.shape} (finite: {np.isfinite(motion).all()}) for {clip}")
        save_npy(folder / f"{clip}.npy", motion)
        records.append({"id": clip, "frames": int(frames), "caption": text})
    return records


def interval(values) -> dict:
    """Mean, population std and the T2M protocol's 95 % half-width ``1.96 std / sqrt(R)``."""
    values = np.asarray(values, dtype=np.float64)
    std = float(values.std())
    return {
        "mean": float(values.mean()),
        "std": std,
        "ci95": 1.96 * std / math.sqrt(len(values)),
        "values": [float(v) for v in values],
    }


def run_eval_aist(
    data_dir,
    out_dir,
    sampler: ClipSampler,
    *,
    splits=("val", "test"),
    music_dir=None,
    caption: str | None = None,
    reference: Literal["hml263", "joints60"] = "hml263",
    bank: Literal["all", "evaluated"] = "all",
    replications: int = 1,
    seed: int = 0,
    provenance: dict | None = None,
) -> dict:
    """Generate and score every clip of ``splits``; writes ``out_dir/eval_aist.json``.

    Parameters
    ----------
    data_dir : path
        Converted AIST++ folder (``new_joint_vecs/``, ``audio_features/``,
        ``joints60/``, split lists).
    out_dir : path
        Receives ``rep_{r:02d}/{id}.npy`` samples, ``reference_joints60/``
        (``reference="hml263"``) and ``eval_aist.json``.
    sampler : callable
        ``sampler(clip, audio_rows, caption, frames, seed) -> (frames, 263)``.
    splits : sequence of str
    music_dir : path, optional
        AIST++ music (``mBR0.wav`` ...) for BAS; without it BAS is skipped.
    caption : str, optional
        One caption for every clip (default: each clip's folder caption).
    reference : {"hml263", "joints60"}
        What the bank is made of (module docstring).
    bank : {"all", "evaluated"}
        Which clips the bank holds (module docstring).
    replications : int
        Generations with seeds ``seed, seed + 1, ...``; every metric is
        reported as mean, std and 95 % half-width over them.
    seed : int
    provenance : dict, optional
        Merged into the JSON (checkpoint path, config, versions).

    Returns
    -------
    dict
        What ``eval_aist.json`` holds.
    """
    import motionkit
    from motionkit import ParameterError
    from motionkit.evaluation.dance import evaluate_dance
    from motionkit.io import save_json

    if reference not in REFERENCES:
        raise ParameterError(f"reference must be one of {REFERENCES}, got {reference!r}")
    if bank not in BANKS:
        raise ParameterError(f"bank must be one of {BANKS}, got {bank!r}")
    if int(replications) < 1:
        raise ParameterError(f"replications must be >= 1, got {replications}")
    out_dir = Path(out_dir)
    clips = split_clips(data_dir, splits)
    bank_clips = clips if bank == "evaluated" else split_clips(data_dir, ["all"])
    features = _write_reference(data_dir, bank_clips, reference, out_dir)
    metrics = METRICS if music_dir is not None else METRICS[:4]
    runs = []
    for replication in range(int(replications)):
        folder = out_dir / f"rep_{replication:02d}"
        records = _generate_all(data_dir, clips, sampler, caption, seed + replication, folder)
        result = evaluate_dance(folder, bank=features, music_dir=music_dir, metrics=list(metrics), fps=20)
        runs.append({"seed": seed + replication, "samples": str(folder), "clips": records,
                     "summary": result["summary"], "per_sequence": result["per_sequence"]})
    report = {
        "protocol": "bailando",
        "reference": reference,
        "bank": bank,
        "bank_clips": bank_clips,
        "splits": list(splits),
        "clips": clips,
        "seed": int(seed),
        "replications": int(replications),
        "metrics": {name: interval([run["summary"][name] for run in runs]) for name in metrics},
        "skipped": [] if music_dir is not None else ["bas: no music folder (--music)"],
        "evaluation_info": result["info"],
        "runs": runs,
        "motionkit_version": motionkit.__version__,
        **(provenance or {}),
    }
    save_json(out_dir / "eval_aist.json", report)
    return report


def checkpoint_sampler(loaded, *, window=None, overlap=None, steps=None, sampler=None,
                       guidance_text=None, guidance_audio=None, device="cpu") -> ClipSampler:
    """A :data:`ClipSampler` that runs :func:`mcm.generate` (long-form) on a loaded checkpoint."""
    from .sample import generate

    with_audio = loaded.model.audio_dim is not None  # a text-stage model is scored from its caption alone

    def sample(clip, audio_rows, text, frames, seed):
        return generate(
            loaded, [text], frames=frames, audio_rows=audio_rows if with_audio else None, window=window, overlap=overlap,
            steps=steps, sampler=sampler, guidance_text=guidance_text, guidance_audio=guidance_audio,
            seed=seed, device=device,
        )[0]

    return sample


def ground_truth_sampler(data_dir) -> ClipSampler:
    """A perfect "model": every clip's own features (the protocol's floor, FID 0 on the ``hml263`` bank)."""

    from motionkit.io import load_npy

    def sample(clip, audio_rows, text, frames, seed):
        return load_npy(Path(data_dir) / "new_joint_vecs" / f"{clip}.npy")[:frames]

    return sample
