"""The job runner shared by the dataset converters.

A conversion is a list of :class:`Sequence` records (one per input motion
file) plus the distinct audio :class:`Track` s they use.  The runner

1. checks the output folder (empty, new, or a previous motionkit output of the
   same source -- never inside an input folder) and marks it as ours;
2. computes each distinct track's audio features once (cached under
   ``.motionkit/audio/``), in a process pool;
3. converts every sequence in a process pool: load -> 60/30 FPS joints ->
   resample to 20 FPS -> ``joints_to_hml263`` -> ``hml263_to_joints``, writing
   every array atomically and, last, a ``.motionkit/done/{id}.json`` marker;
   a rerun skips sequences whose marker matches the input checksum and the
   options (``overwrite=True`` redoes them);
4. writes ``index.csv``, ``errors.csv``, the split lists, ``Mean.npy`` /
   ``Std.npy`` (train split) and ``manifest.json``.

Every output depends only on the inputs and the options, never on the number
of worker processes or on the order in which they finish.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..exceptions import MotionkitError
from ..io import load_npy, save_json, save_npy, save_text

__all__ = [
    "InputError",
    "OutputFolderError",
    "Sequence",
    "Track",
    "Conversion",
    "run_conversion",
    "STATE_DIR",
    "TARGET_FPS",
]

#: Frame rate of every HumanML3D-layout output.
TARGET_FPS = 20.0
#: Hidden folder of run state inside an output folder.
STATE_DIR = ".motionkit"
_MARKER = "output.json"
INDEX_COLUMNS = (
    "id", "source", "split", "genre", "situation", "speaker", "music_id", "bpm",
    "fps_in", "frames_in", "frames", "seconds", "status", "input",
)
SPLITS = ("train", "val", "test")


class InputError(MotionkitError):
    """One input file is unusable (reported in ``errors.csv``; the others still convert)."""


class OutputFolderError(MotionkitError):
    """The output folder cannot be used (not ours, inside an input folder, ...)."""


@dataclass
class Sequence:
    """One motion file to convert.

    Attributes
    ----------
    seq_id : str
        Output id (file stem).
    input_path : str
        Absolute path of the motion file.
    input_name : str
        Path relative to the dataset root (used in the index and manifest).
    split : str
        ``train`` / ``val`` / ``test`` / another label / ``""`` (none).
    info : dict
        Source-specific index columns (genre, speaker, music_id, bpm, ...).
    track : str or None
        Key of its audio track (``None``: no audio features).
    extra : dict
        Other per-sequence inputs, e.g. ``{"textgrid": path}``.
    status : str
        ``pending`` or ``ignored`` (left out of every output).
    error : str or None
        A problem found while scanning (the sequence fails without running).
    """

    seq_id: str
    input_path: str
    input_name: str
    split: str = ""
    info: dict = field(default_factory=dict)
    track: str | None = None
    extra: dict = field(default_factory=dict)
    status: str = "pending"
    error: str | None = None


@dataclass
class Track:
    """An audio file whose features are computed once for every sequence using it."""

    key: str
    path: str
    input_name: str
    start_bpm: float | None = None


@dataclass
class Conversion:
    """Everything a converter hands to :func:`run_conversion`.

    ``load_motion(sequence, raw_bytes, context)`` is a module-level function
    returning ``(joints, fps_in, extra_outputs, caption_lines)``: joints
    ``(T, J >= 22, 3)`` in metres (y-up), the input frame rate, a dict of extra
    arrays to save (``{"joints60": array}``) and the caption lines.
    """

    source: str
    root: Path
    out: Path
    sequences: list
    tracks: dict
    options: dict
    load_motion: Callable
    context: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)
    input_folders: tuple = ()
    warnings: list = field(default_factory=list)


# --------------------------------------------------------------------------- helpers


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _fingerprint(obj) -> str:
    return sha256_bytes(json.dumps(obj, sort_keys=True, default=str).encode("utf-8"))


def _is_within(path: Path, folder: Path) -> bool:
    try:
        path.relative_to(folder)
        return True
    except ValueError:
        return False


def prepare_output(out: Path, source: str, input_folders) -> None:
    """Check that ``out`` may be written and mark it as a motionkit output of ``source``.

    Raises
    ------
    OutputFolderError
        ``out`` is inside (or equal to) an input folder, is a file, or is a
        non-empty folder that is not a previous motionkit output of ``source``.
    """
    out = Path(out).resolve()
    for folder in input_folders:
        folder = Path(folder).resolve()
        if _is_within(out, folder):
            raise OutputFolderError(f"the output folder {out} is inside the input folder {folder}; choose another")
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"the output path {out} exists and is not a folder")
    marker = out / STATE_DIR / _MARKER
    if out.is_dir() and any(out.iterdir()):
        if not marker.is_file():
            raise OutputFolderError(
                f"the output folder {out} is not empty and is not a motionkit output; "
                "use an empty or new folder"
            )
        try:
            previous = json.loads(marker.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise OutputFolderError(f"cannot read {marker}: {error}") from None
        if previous.get("source") != source:
            raise OutputFolderError(
                f"the output folder {out} holds a motionkit {previous.get('source')!r} conversion, "
                f"not {source!r}; use another folder"
            )
    else:
        out.mkdir(parents=True, exist_ok=True)
        save_json(marker, {"tool": "motionkit", "source": source, "motionkit_version": __version__})


def _format_error(error: BaseException) -> str:
    text = str(error).strip().replace("\n", " ")
    if isinstance(error, (InputError, MotionkitError)):
        return text or type(error).__name__
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


# --------------------------------------------------------------------------- workers

_WORKER: dict = {}


def _init_worker(state: dict) -> None:
    _WORKER.clear()
    _WORKER.update(state)


def _track_job(track: Track) -> dict:
    """Compute (or reuse) one track's audio features; runs in a worker."""
    from .audio import AUDIO_RECIPE, audio_features

    out = Path(_WORKER["out"])
    fps = _WORKER["fps"]
    result = {"key": track.key, "sha256": None, "rows": 0, "error": None}
    path = Path(track.path)
    if not path.is_file():
        result["error"] = f"missing audio file {track.path}"
        return result
    try:
        result["sha256"] = sha256_file(path)
        cache = out / STATE_DIR / "audio" / f"{track.key}.npy"
        meta_path = cache.with_suffix(".json")
        meta = {"sha256": result["sha256"], "recipe": AUDIO_RECIPE, "fps": fps, "start_bpm": track.start_bpm}
        if not _WORKER["overwrite"] and cache.is_file() and meta_path.is_file():
            try:
                if json.loads(meta_path.read_text(encoding="utf-8")) == meta:
                    result["rows"] = int(np.load(cache, mmap_mode="r").shape[0])
                    return result
            except (OSError, ValueError):
                pass  # recompute a damaged cache
        rows = audio_features(path, fps=fps, start_bpm=track.start_bpm)
        save_npy(cache, rows)
        save_json(meta_path, meta)
        result["rows"] = len(rows)
    except Exception as error:  # reported per sequence; other tracks go on
        result["error"] = f"cannot read audio {track.path}: {_format_error(error)}"
    return result


def _track_rows(key: str) -> np.ndarray:
    cache = _WORKER.setdefault("_track_cache", {})
    if key not in cache:
        if len(cache) > 8:
            cache.clear()
        cache[key] = load_npy(Path(_WORKER["out"]) / STATE_DIR / "audio" / f"{key}.npy")
    return cache[key]


def _sequence_outputs(out: Path, seq_id: str, extra_names, with_audio: bool, with_texts: bool) -> dict:
    paths = {
        "new_joint_vecs": out / "new_joint_vecs" / f"{seq_id}.npy",
        "new_joints": out / "new_joints" / f"{seq_id}.npy",
    }
    for name in extra_names:
        paths[name] = out / name / f"{seq_id}.npy"
    if with_audio:
        paths["audio_features"] = out / "audio_features" / f"{seq_id}.npy"
    if with_texts:
        paths["texts"] = out / "texts" / f"{seq_id}.txt"
    return paths


def _base_row(sequence: Sequence, source: str) -> dict:
    row = {column: "" for column in INDEX_COLUMNS}
    row.update({"id": sequence.seq_id, "source": source, "split": sequence.split, "input": sequence.input_name})
    for key, value in sequence.info.items():
        if key in row:
            row[key] = "" if value is None else value
    return row


def _sequence_job(job: tuple) -> dict:
    """Convert one sequence; runs in a worker.  Never raises for bad input."""
    sequence, track_sha = job
    state = _WORKER
    out = Path(state["out"])
    row = _base_row(sequence, state["source"])
    done_path = out / STATE_DIR / "done" / f"{sequence.seq_id}.json"
    try:
        raw = Path(sequence.input_path).read_bytes()
    except OSError as error:
        return {"row": {**row, "status": "failed"}, "error": f"cannot read {sequence.input_name}: {error}",
                "resumed": False, "input_sha256": None}
    input_sha = sha256_bytes(raw)
    marker = {"input_sha256": input_sha, "track_sha256": track_sha, "fingerprint": state["fingerprint"]}
    if not state["overwrite"] and done_path.is_file():
        try:
            previous = json.loads(done_path.read_text(encoding="utf-8"))
            if {key: previous.get(key) for key in marker} == marker:
                return {"row": previous["row"], "error": None, "resumed": True, "input_sha256": input_sha}
        except (OSError, ValueError, KeyError):
            pass  # an unreadable marker means "not done"
    try:
        row = _convert_one(sequence, raw, row, out)
    except Exception as error:
        return {"row": {**row, "status": "failed"}, "error": _format_error(error), "resumed": False,
                "input_sha256": input_sha}
    save_json(done_path, {**marker, "row": row})
    return {"row": row, "error": None, "resumed": False, "input_sha256": input_sha}


def _convert_one(sequence: Sequence, raw: bytes, row: dict, out: Path) -> dict:
    from ..features import hml263_to_joints, joints_to_hml263, resample
    from .audio import rows_for_motion

    state = _WORKER
    joints, fps_in, extra_outputs, captions = state["load_motion"](sequence, raw, state["context"])
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1] < 22 or joints.shape[2] != 3:
        raise InputError(f"the loader produced joints of shape {joints.shape}")
    fps_out = state["fps"]
    joints_20 = resample(joints[:, :22], fps_in, fps_out, method=state["resample_method"](fps_in, fps_out))
    if len(joints_20) < 2:
        raise InputError(
            f"too short: {len(joints)} frames at {fps_in:g} FPS give {len(joints_20)} frame at {fps_out:g} FPS "
            "(the 263-dim features need at least 2)"
        )
    features = np.asarray(joints_to_hml263(joints_20), dtype=np.float32)
    if not np.all(np.isfinite(features)):
        raise InputError("the 263-dim features contain NaN (degenerate pose, e.g. hips collinear with up)")
    new_joints = np.asarray(hml263_to_joints(features), dtype=np.float32)
    audio_rows = None
    if sequence.track is not None:
        audio_rows = rows_for_motion(_track_rows(sequence.track), len(features), fps=fps_out)
    paths = _sequence_outputs(out, sequence.seq_id, list(extra_outputs), audio_rows is not None, True)
    for name, array in extra_outputs.items():
        save_npy(paths[name], np.asarray(array, dtype=np.float32))
    save_npy(paths["new_joints"], new_joints)
    if audio_rows is not None:
        save_npy(paths["audio_features"], audio_rows)
    save_text(paths["texts"], "".join(line + "\n" for line in captions))
    # The features go last among the arrays: readers list new_joint_vecs/.
    save_npy(paths["new_joint_vecs"], features)
    return {
        **row,
        "fps_in": float(fps_in),
        "frames_in": int(len(joints)),
        "frames": int(len(features)),
        "seconds": round(len(joints) / float(fps_in), 4),
        "status": "ok",
    }


# --------------------------------------------------------------------------- pool


def _executor(jobs: int, state: dict):
    methods = multiprocessing.get_all_start_methods()
    # fork starts workers in milliseconds with numpy already imported; the
    # workers share no locks with the parent (which runs no threads here).
    context = multiprocessing.get_context("fork" if "fork" in methods and sys.platform != "darwin" else "spawn")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_init_worker, initargs=(state,))


def _map(function, items, *, jobs: int, state: dict, progress, label: str) -> list:
    """``[function(item) for item in items]`` in order, in ``jobs`` processes, with progress."""
    results = [None] * len(items)
    if not items:
        return results
    with progress(len(items), label) as bar:
        if jobs <= 1:
            previous = dict(_WORKER)
            _init_worker(state)
            try:
                for index, item in enumerate(items):
                    results[index] = function(item)
                    bar.update(1)
            finally:
                _init_worker(previous)
            return results
        with _executor(jobs, state) as pool:
            chunk = max(1, min(16, len(items) // (jobs * 8)))
            for index, result in enumerate(pool.map(function, items, chunksize=chunk)):
                results[index] = result
                bar.update(1)
    return results


class _NoProgress:
    def __init__(self, *args):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n):
        pass


# --------------------------------------------------------------------------- run


def _resample_method_chooser(option: str):
    return _ResampleChooser(option)


class _ResampleChooser:
    """Picklable ``(fps_in, fps_out) -> method`` for the ``--resample`` option."""

    def __init__(self, option: str):
        self.option = option

    def __call__(self, fps_in: float, fps_out: float) -> str:
        if self.option != "auto":
            return self.option
        ratio = fps_in / fps_out
        return "stride" if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1 else "linear"


def run_conversion(conversion: Conversion, *, jobs: int = 1, overwrite: bool = False, progress=None) -> dict:
    """Run a conversion end to end (see the module docstring).

    Parameters
    ----------
    conversion : Conversion
    jobs : int
        Worker processes (1 = in this process).  Outputs do not depend on it.
    overwrite : bool
        Redo finished sequences and audio tracks instead of skipping them.
    progress : callable, optional
        ``progress(total, label)`` -> context manager with ``update(n)``
        (e.g. a ``click.progressbar`` factory).

    Returns
    -------
    dict
        ``{"out", "counts": {...}, "errors": [{"id", "input", "error"}],
        "resumed", "converted", "seconds", "warnings"}``.
    """
    started = time.perf_counter()
    progress = progress or _NoProgress
    out = Path(conversion.out).resolve()
    prepare_output(out, conversion.source, conversion.input_folders)
    options = dict(conversion.options)
    fingerprint = _fingerprint({"options": options, "version": __version__})
    state = {
        "out": str(out),
        "fps": TARGET_FPS,
        "source": conversion.source,
        "overwrite": bool(overwrite),
        "fingerprint": fingerprint,
        "load_motion": conversion.load_motion,
        "context": conversion.context,
        "resample_method": _resample_method_chooser(options.get("resample", "auto")),
    }
    sequences = sorted(conversion.sequences, key=lambda s: s.seq_id)
    ids = [s.seq_id for s in sequences]
    if len(set(ids)) != len(ids):
        duplicates = sorted({i for i in ids if ids.count(i) > 1})
        raise MotionkitError(f"several input files map to the same output id: {', '.join(duplicates[:5])}")
    pending = [s for s in sequences if s.status == "pending" and s.error is None]

    # 1. Audio tracks, each once.
    needed = sorted({s.track for s in pending if s.track is not None})
    track_list = [conversion.tracks[key] for key in needed]
    track_results = {
        r["key"]: r for r in _map(_track_job, track_list, jobs=min(jobs, max(1, len(track_list))), state=state,
                                  progress=progress, label="audio tracks")
    }
    for sequence in pending:
        if sequence.track is not None and track_results[sequence.track]["error"]:
            sequence.error = track_results[sequence.track]["error"]
    runnable = [s for s in pending if s.error is None]

    # 2. Motions.
    jobs_list = [(s, track_results[s.track]["sha256"] if s.track else None) for s in runnable]
    results = _map(_sequence_job, jobs_list, jobs=jobs, state=state, progress=progress, label="sequences")
    by_id = {s.seq_id: r for s, r in zip(runnable, results)}

    # 3. Index, errors, splits, statistics, manifest.
    rows, errors, input_checksums = [], [], dict(conversion.inputs)
    for sequence in sequences:
        if sequence.seq_id in by_id:
            result = by_id[sequence.seq_id]
            row = result["row"]
            if result["input_sha256"]:
                input_checksums[sequence.input_name] = result["input_sha256"]
            if result["error"]:
                errors.append({"id": sequence.seq_id, "input": sequence.input_name, "error": result["error"]})
        else:
            row = _base_row(sequence, conversion.source)
            if sequence.status == "ignored":
                row["status"] = "ignored"
            else:
                row["status"] = "failed"
                errors.append({"id": sequence.seq_id, "input": sequence.input_name, "error": sequence.error})
        rows.append(row)
    for key in needed:
        result = track_results[key]
        if result["sha256"]:
            input_checksums[conversion.tracks[key].input_name] = result["sha256"]

    ok_rows = [row for row in rows if row["status"] == "ok"]
    split_ids = {split: [row["id"] for row in ok_rows if row["split"] == split] for split in SPLITS}
    for split in SPLITS:
        save_text(out / f"{split}.txt", "".join(i + "\n" for i in split_ids[split]))
    save_text(out / "train_val.txt", "".join(i + "\n" for i in split_ids["train"] + split_ids["val"]))
    save_text(out / "all.txt", "".join(row["id"] + "\n" for row in ok_rows))
    stats_split = "train" if split_ids["train"] else "all"
    stats_ids = split_ids["train"] if split_ids["train"] else [row["id"] for row in ok_rows]
    if stats_ids:
        from ..features import mean_std

        arrays = [load_npy(out / "new_joint_vecs" / f"{i}.npy") for i in stats_ids]
        mean, std = mean_std(arrays)
        save_npy(out / "Mean.npy", np.asarray(mean, dtype=np.float32))
        save_npy(out / "Std.npy", np.asarray(std, dtype=np.float32))
    _write_csv(out / "index.csv", INDEX_COLUMNS, rows)
    _write_csv(out / "errors.csv", ("id", "input", "error"), errors)
    counts = {
        "sequences": len(rows),
        "ok": len(ok_rows),
        "failed": len(errors),
        "ignored": sum(row["status"] == "ignored" for row in rows),
        **{split: len(split_ids[split]) for split in SPLITS},
    }
    manifest = {
        "tool": "motionkit",
        "motionkit_version": __version__,
        "source": conversion.source,
        "fps": TARGET_FPS,
        "options": options,
        "counts": counts,
        "statistics": {"Mean/Std from": stats_split, "sequences": len(stats_ids),
                       "function": "motionkit.features.mean_std"},
        "inputs": {name: input_checksums[name] for name in sorted(input_checksums)},
        "layout": {
            "new_joint_vecs": "(T-1, 263) float32 HumanML3D features at 20 FPS",
            "new_joints": "(T-1, 22, 3) float32 = hml263_to_joints(new_joint_vecs), metres",
            "audio_features": "(T-1, 35) float32, one row per feature frame (motionkit.convert.audio)",
            "texts": "caption#tok/POS ...#0.0#0.0 lines",
            **conversion.context.get("layout_extra", {}),
        },
    }
    save_json(out / "manifest.json", manifest)
    resumed = sum(1 for r in results if r and r["resumed"])
    return {
        "out": str(out),
        "counts": counts,
        "errors": errors,
        "resumed": resumed,
        "converted": sum(1 for r in results if r and not r["resumed"] and not r["error"]),
        "seconds": time.perf_counter() - started,
        "warnings": list(conversion.warnings),
    }


def _write_csv(path: Path, columns, rows) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow(row)
    save_text(path, buffer.getvalue())
