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
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..exceptions import MotionkitError
from ..io import load_npy, read_regular_file, save_json, save_npy, save_text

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
        if _is_within(folder, out):
            raise OutputFolderError(f"the input folder {folder} is inside the output folder {out}; choose another")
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


def _single_thread_blas():
    """Context manager limiting BLAS / OpenMP pools to one thread (no-op without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: results could then depend on --jobs in the last bits
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(1)


def _init_worker(state: dict) -> None:
    _WORKER.clear()
    _WORKER.update(state)
    if state.get("single_thread_blas"):
        # One BLAS thread per worker process: with N processes on N cores,
        # OpenBLAS's own threads only oversubscribe (librosa's features run
        # about 3x faster this way on 2 cores).
        _WORKER["_blas_limit"] = _single_thread_blas()


def _writer():
    # Array writes go through a small thread pool so that the fsync latencies
    # of one sequence's files overlap; created lazily in each worker process.
    if "_writer" not in _WORKER:
        from concurrent.futures import ThreadPoolExecutor

        _WORKER["_writer"] = ThreadPoolExecutor(max_workers=8)
    return _WORKER["_writer"]


def _write_all(writes) -> None:
    """Run ``[(function, path, value), ...]`` concurrently; re-raise the first error."""
    futures = [_writer().submit(function, path, value) for function, path, value in writes]
    for future in futures:
        future.result()


def _npy_frames(path: Path):
    """Number of rows of a ``.npy`` file from its header, or None if unreadable."""
    from numpy.lib import format as npy_format

    try:
        with open(path, "rb") as handle:
            version = npy_format.read_magic(handle)
            header = (npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0)
            shape, _, _ = header(handle)
        return shape[0] if shape else None
    except (OSError, ValueError):
        return None


def _sequence_outputs(out: Path, seq_id: str, extra_names) -> dict:
    paths = {
        "new_joint_vecs": out / "new_joint_vecs" / f"{seq_id}.npy",
        "new_joints": out / "new_joints" / f"{seq_id}.npy",
    }
    for name in extra_names:
        paths[name] = out / name / f"{seq_id}.npy"
    return paths


def _base_row(sequence: Sequence, source: str) -> dict:
    row = {column: "" for column in INDEX_COLUMNS}
    row.update({"id": sequence.seq_id, "source": source, "split": sequence.split, "input": sequence.input_name})
    for key, value in sequence.info.items():
        if key in row:
            row[key] = "" if value is None else value
    return row


def _outputs_intact(out: Path, seq_id: str, previous: dict) -> bool:
    """Whether the arrays a done-marker lists exist with the recorded frame counts."""
    expected = previous.get("outputs", {})
    if not expected or not (out / "texts" / f"{seq_id}.txt").is_file():
        return False
    return all(_npy_frames(out / relative) == frames for relative, frames in expected.items())


def _sequence_job(sequence: Sequence) -> dict:
    """Convert one sequence's motion; runs in a worker.  Never raises for bad input."""
    state = _WORKER
    out = Path(state["out"])
    row = _base_row(sequence, state["source"])
    done_path = out / STATE_DIR / "done" / f"{sequence.seq_id}.json"
    try:
        raw = read_regular_file(sequence.input_path)  # regular files only, bounded (motionkit.io)
    except (OSError, MotionkitError) as error:
        return {"row": {**row, "status": "failed"}, "error": f"cannot read {sequence.input_name}: {error}",
                "resumed": False, "input_sha256": None}
    input_sha = sha256_bytes(raw)
    marker = {"input_sha256": input_sha, "fingerprint": state["fingerprint"]}
    if not state["overwrite"] and done_path.is_file():
        try:
            previous = json.loads(done_path.read_text(encoding="utf-8"))
            if {key: previous.get(key) for key in marker} == marker and _outputs_intact(out, sequence.seq_id, previous):
                return {"row": previous["row"], "error": None, "resumed": True, "input_sha256": input_sha}
        except (OSError, ValueError, KeyError, AttributeError):
            pass  # an unreadable marker means "not done"
    try:
        row, outputs = _convert_one(sequence, raw, row, out)
    except Exception as error:
        return {"row": {**row, "status": "failed"}, "error": _format_error(error), "resumed": False,
                "input_sha256": input_sha}
    # The marker is written only once every array of the sequence is in place.
    save_json(done_path, {**marker, "row": row, "outputs": outputs})
    return {"row": row, "error": None, "resumed": False, "input_sha256": input_sha}


def _convert_one(sequence: Sequence, raw: bytes, row: dict, out: Path):
    from ..features import hml263_to_joints, joints_to_hml263, resample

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
    paths = _sequence_outputs(out, sequence.seq_id, list(extra_outputs))
    arrays = {name: np.asarray(array, dtype=np.float32) for name, array in extra_outputs.items()}
    arrays["new_joints"] = new_joints
    arrays["new_joint_vecs"] = features
    writes = [(save_npy, paths[name], array) for name, array in arrays.items()]
    writes.append((save_text, out / "texts" / f"{sequence.seq_id}.txt", "".join(line + "\n" for line in captions)))
    _write_all(writes)
    outputs = {paths[name].relative_to(out).as_posix(): int(len(array)) for name, array in arrays.items()}
    return {
        **row,
        "fps_in": float(fps_in),
        "frames_in": int(len(joints)),
        "frames": int(len(features)),
        "seconds": round(len(joints) / float(fps_in), 4),
        "status": "ok",
    }, outputs


def _track_job(job: tuple) -> dict:
    """Audio features of one track (computed once, cached), then its clips' rows; runs in a worker.

    ``job`` is ``(track, [(seq_id, n_feature_frames), ...])``.
    """
    from .audio import AUDIO_RECIPE, audio_features, rows_for_motion

    track, clips = job
    out = Path(_WORKER["out"])
    fps = _WORKER["fps"]
    result = {"key": track.key, "sha256": None, "errors": {}, "error": None}
    path = Path(track.path)
    if not path.is_file():
        result["error"] = f"missing audio file {track.path}"
        return result
    try:
        result["sha256"] = sha256_file(path)
        cache = out / STATE_DIR / "audio" / f"{track.key}.npy"
        meta_path = cache.with_suffix(".json")
        meta = {"sha256": result["sha256"], "recipe": AUDIO_RECIPE, "fps": fps, "start_bpm": track.start_bpm}
        rows = None
        fresh = False
        if not _WORKER["overwrite"] and cache.is_file() and meta_path.is_file():
            try:
                if json.loads(meta_path.read_text(encoding="utf-8")) == meta:
                    rows = load_npy(cache)
            except (OSError, ValueError):
                rows = None  # recompute a damaged cache
        if rows is None:
            rows = audio_features(path, fps=fps, start_bpm=track.start_bpm)
            save_npy(cache, rows)
            save_json(meta_path, meta)
            fresh = True
    except Exception as error:  # reported for every clip of the track; other tracks go on
        result["error"] = f"cannot read audio {track.path}: {_format_error(error)}"
        return result
    writes = []
    for seq_id, n_frames in clips:
        target = out / "audio_features" / f"{seq_id}.npy"
        if not fresh and not _WORKER["overwrite"] and _npy_frames(target) == n_frames:
            continue  # written by a previous run from the same track features
        try:
            writes.append((save_npy, target, rows_for_motion(rows, n_frames, fps=fps)))
        except Exception as error:
            result["errors"][seq_id] = _format_error(error)
    _write_all(writes)
    return result


# --------------------------------------------------------------------------- pool


def _executor(jobs: int, state: dict):
    methods = multiprocessing.get_all_start_methods()
    # fork starts workers in milliseconds with numpy (and, for the audio stage,
    # librosa with its numba functions) already imported and compiled.
    context = multiprocessing.get_context("fork" if "fork" in methods and sys.platform != "darwin" else "spawn")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_init_worker,
                               initargs=({**state, "single_thread_blas": True},))


def _map(function, items, *, jobs: int, state: dict, progress, label: str, background=None) -> list:
    """``[function(item) for item in items]`` in order, in ``jobs`` processes, with progress.

    ``background`` (a callable) runs in a thread of this process while the
    workers are busy (used to import librosa once, for the next stage).
    """
    results = [None] * len(items)
    thread = None
    if background is not None:
        import threading

        thread = threading.Thread(target=background, daemon=True)
    if not items:
        if thread is not None:
            thread.start()
            thread.join()
        return results
    with progress(len(items), label) as bar:
        if jobs <= 1:
            previous = dict(_WORKER)
            _init_worker(state)
            try:
                # Same BLAS threading as the workers, so that floating-point
                # sums (MFCC, mel filters) do not depend on --jobs.
                with _single_thread_blas():
                    for index, item in enumerate(items):
                        results[index] = function(item)
                        bar.update(1)
            finally:
                writer = _WORKER.get("_writer")
                _init_worker(previous)
                if writer is not None:
                    writer.shutdown()
            if thread is not None:
                thread.start()
                thread.join()
            return results
        with _executor(jobs, state) as pool:
            chunk = max(1, min(8, len(items) // (jobs * 16)))
            iterator = pool.map(function, items, chunksize=chunk)
            if thread is not None:
                thread.start()  # after the workers were forked
            for index, result in enumerate(iterator):
                results[index] = result
                bar.update(1)
    if thread is not None:
        thread.join()
    return results


def _import_librosa() -> None:
    try:
        import librosa  # noqa: F401
        import librosa.beat  # noqa: F401
        import librosa.feature  # noqa: F401
        import librosa.onset  # noqa: F401
    except Exception:  # the audio stage reports a real problem itself
        pass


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


class _ResampleChooser:
    """Picklable ``(fps_in, fps_out) -> method`` for the ``--resample`` option."""

    def __init__(self, option: str):
        self.option = option

    def __call__(self, fps_in: float, fps_out: float) -> str:
        if self.option != "auto":
            return self.option
        ratio = fps_in / fps_out
        return "stride" if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1 else "linear"


def _remove_outputs(out: Path, seq_id: str) -> None:
    for path in [out / STATE_DIR / "done" / f"{seq_id}.json", out / "texts" / f"{seq_id}.txt",
                 *(folder / f"{seq_id}.npy" for folder in out.iterdir() if folder.is_dir())]:
        try:
            path.unlink()
        except (FileNotFoundError, IsADirectoryError):
            pass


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
    # Imported here, before any worker is forked, so that workers inherit them.
    from .. import features  # noqa: F401
    from . import audio  # noqa: F401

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
        "resample_method": _ResampleChooser(options.get("resample", "auto")),
    }
    sequences = sorted(conversion.sequences, key=lambda s: s.seq_id)
    ids = [s.seq_id for s in sequences]
    if len(set(ids)) != len(ids):
        duplicates = sorted({i for i in ids if ids.count(i) > 1})
        raise MotionkitError(f"several input files map to the same output id: {', '.join(duplicates[:5])}")
    pending = [s for s in sequences if s.status == "pending" and s.error is None]
    for sequence in pending:  # a missing audio file is known before any work
        if sequence.track is not None and not Path(conversion.tracks[sequence.track].path).is_file():
            sequence.error = f"missing audio file {conversion.tracks[sequence.track].path}"
    runnable = [s for s in pending if s.error is None]
    needs_audio = any(s.track is not None for s in runnable)

    # 1. Motions.
    results = _map(_sequence_job, runnable, jobs=jobs, state=state, progress=progress, label="sequences",
                   background=_import_librosa if needs_audio and jobs > 1 else None)
    by_id = {s.seq_id: r for s, r in zip(runnable, results)}

    # 2. Audio: each distinct track once, then the rows of each of its clips.
    clips_of = {}
    for sequence in runnable:
        result = by_id[sequence.seq_id]
        if sequence.track is not None and not result["error"]:
            clips_of.setdefault(sequence.track, []).append((sequence.seq_id, int(result["row"]["frames"])))
    track_jobs = [(conversion.tracks[key], clips_of[key]) for key in sorted(clips_of)]
    track_results = _map(_track_job, track_jobs, jobs=min(jobs, max(1, len(track_jobs))), state=state,
                         progress=progress, label="audio tracks")
    input_checksums = dict(conversion.inputs)
    for (track, clips), result in zip(track_jobs, track_results):
        if result["sha256"]:
            input_checksums[track.input_name] = result["sha256"]
        for seq_id, _ in clips:
            error = result["error"] or result["errors"].get(seq_id)
            if error:
                by_id[seq_id] = {**by_id[seq_id], "error": error,
                                 "row": {**by_id[seq_id]["row"], "status": "failed"}}
                _remove_outputs(out, seq_id)

    # 3. Index, errors, splits, statistics, manifest.
    rows, errors = [], []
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
        "statistics": {"from_split": stats_split, "sequences": len(stats_ids),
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
    return {
        "out": str(out),
        "counts": counts,
        "errors": errors,
        "resumed": sum(1 for r in results if r and r["resumed"]),
        "converted": sum(1 for r in by_id.values() if not r["resumed"] and not r["error"]),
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
