"""The folder-level files of a conversion: index, errors, split lists, statistics, manifest.

The split lists describe what is valid on disk for the current inputs and
options: a clip is listed when its outputs were written (now, or by an earlier
run of the same inputs and options) -- not only when this run produced them.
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


def write_lists(out: Path, ok_rows: list) -> dict:
    """``{split}.txt``, ``train_val.txt`` and ``all.txt`` of the valid clips; returns split -> ids."""
    split_ids = {split: [row["id"] for row in ok_rows if row["split"] == split] for split in SPLITS}
    for split in SPLITS:
        save_text(out / f"{split}.txt", _lines(split_ids[split]))
    save_text(out / TRAIN_VAL_LIST, _lines(split_ids["train"] + split_ids["val"]))
    save_text(out / ALL_LIST, _lines(row["id"] for row in ok_rows))
    return split_ids


def write_statistics(out: Path, split_ids: dict, ok_rows: list, *, split: str = "train") -> dict:
    """``Mean.npy`` / ``Std.npy`` of the train split (of every valid clip when there is none).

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
