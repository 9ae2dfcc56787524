"""The folder-level files of a conversion: index, errors, split lists, statistics, manifest.

The split lists describe what is valid on disk for the current inputs and
options: a clip is listed when its outputs were written (now, or by an earlier
run of the same inputs and options) -- not only when this run produced them.
Membership always comes from the split of *this* run's scan.

Two sets of lists: ``{split}.txt`` / ``train_val.txt`` / ``all.txt`` are the
training clips the model repositories read (the slices ``{id}_slice{k}`` when
the conversion slices, else the whole sequences); ``full_{split}.txt`` /
``full_all.txt`` are the whole sequences, which the evaluation scores.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from .. import __version__
from ..folder_layout import (
    ALL_LIST,
    ERRORS_FILE,
    FEATURES_DIR,
    full_list,
    HML_FPS,
    INDEX_FILE,
    MANIFEST_FILE,
    MEAN_FILE,
    SPLITS,
    STD_FILE,
    TRAIN_VAL_LIST,
)
from ..io import load_npy, save_json, save_npy, save_text

__all__ = ["INDEX_COLUMNS", "write_lists", "write_statistics", "write_csv", "write_manifest", "OUTPUT_LAYOUT"]

INDEX_COLUMNS = (
    "id", "source", "split", "genre", "situation", "speaker", "music_id", "bpm",
    "fps_in", "frames_in", "frames", "seconds", "status", "input",
    # kind = sequence | slice; a slice's features are rows frame_start:frame_end (20 FPS) of `sequence`
    "kind", "sequence", "frame_start", "frame_end",
)

#: Manifest description of the folders every conversion writes.
OUTPUT_LAYOUT = {
    "new_joint_vecs": "(T-1, 263) float32 HumanML3D features at 20 FPS",
    "new_joints": "(T-1, 22, 3) float32 = hml263_to_joints(new_joint_vecs), metres",
    "audio_features": "(T-1, 35) float32, one row per feature frame (motionkit.convert.audio)",
    "texts": "caption#tok/POS ...#0.0#0.0 lines",
}


def _lines(ids) -> str:
    return "".join(i + "\n" for i in ids)


def _write_set(out: Path, rows: list, name_of) -> dict:
    split_ids = {split: [row["id"] for row in rows if row["split"] == split] for split in SPLITS}
    for split in SPLITS:
        save_text(out / name_of(split), _lines(split_ids[split]))
    return split_ids


def write_lists(out: Path, ok_rows: list, slice_rows: list | None = None) -> tuple[dict, dict]:
    """The training lists and the whole-sequence lists; returns (split -> training ids, split -> sequence ids).

    Parameters
    ----------
    ok_rows : list of dict
        Index rows of the valid whole sequences.
    slice_rows : list of dict, optional
        Index rows of their training slices; ``None``: the conversion does not
        slice, and the training lists list the whole sequences.
    """
    full_ids = _write_set(out, ok_rows, full_list)
    save_text(out / full_list("all"), _lines(row["id"] for row in ok_rows))
    training = ok_rows if slice_rows is None else slice_rows
    split_ids = _write_set(out, training, lambda split: f"{split}.txt")
    save_text(out / TRAIN_VAL_LIST, _lines(split_ids["train"] + split_ids["val"]))
    save_text(out / ALL_LIST, _lines(row["id"] for row in training))
    return split_ids, full_ids


def write_statistics(out: Path, split_ids: dict, ok_rows: list, *, split: str = "train") -> dict:
    """``Mean.npy`` / ``Std.npy`` of the train split (of every valid clip when there is none).

    ``split_ids`` / ``ok_rows`` are the training clips: the slices when the
    conversion slices, i.e. the statistics of what the loaders see.

    ``split="all"`` (HumanML3D's own build, as ``cal_mean_variance``): every
    valid clip, streamed one file at a time (the full dataset is ~4 GB of features).
    """
    from ..features import mean_std

    stats_split = "train" if split_ids["train"] and split != "all" else "all"
    stats_ids = split_ids["train"] if stats_split == "train" else [row["id"] for row in ok_rows]
    function = "motionkit.features.mean_std"
    if stats_ids and split == "all":
        from .humanml3d import streamed_mean_std

        function = "motionkit.convert.humanml3d.streamed_mean_std"
        mean, std = streamed_mean_std(out / FEATURES_DIR / f"{i}.npy" for i in stats_ids)
    elif stats_ids:
        mean, std = mean_std([load_npy(out / FEATURES_DIR / f"{i}.npy") for i in stats_ids])
    if stats_ids:
        save_npy(out / MEAN_FILE, np.asarray(mean, dtype=np.float32))
        save_npy(out / STD_FILE, np.asarray(std, dtype=np.float32))
    return {"from_split": stats_split, "sequences": len(stats_ids), "function": function}


def write_csv(path: Path, columns, rows) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow(row)
    save_text(path, buffer.getvalue())


def write_index(out: Path, rows: list, errors: list) -> None:
    write_csv(out / INDEX_FILE, INDEX_COLUMNS, rows)
    write_csv(out / ERRORS_FILE, ("id", "input", "error"), errors)


def write_manifest(out: Path, *, source: str, options: dict, counts: dict, statistics: dict, inputs: dict,
                   layout_extra: dict) -> None:
    save_json(out / MANIFEST_FILE, {
        "tool": "motionkit",
        "motionkit_version": __version__,
        "source": source,
        "fps": HML_FPS,
        "options": options,
        "counts": counts,
        "statistics": statistics,
        "inputs": {name: inputs[name] for name in sorted(inputs)},
        "layout": {**OUTPUT_LAYOUT, **layout_extra},
    })
