"""The two jobs of a conversion, run by :func:`.pool.map_jobs` in worker processes.

1. :func:`track_job` -- the audio features of one track, computed once and
   cached under ``.motionkit/audio/{key}.npy`` (+ ``.json``: sha256, recipe,
   fps, tempo prior);
2. :func:`clip_job` -- one clip: read + checksum its file, resume if its done
   marker matches, else load -> resample to 20 FPS -> ``joints_to_hml263`` ->
   ``hml263_to_joints``, audio rows from its track's cache, the training
   slices (:mod:`.slicing`: each a clip of its own, cut from the 20-FPS joints),
   all files staged and renamed together (:class:`.staging.ClipFiles`), then
   the done marker.

Neither raises for bad input: a problem becomes the ``error`` of the result.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import MotionkitError
from ..folder_layout import AUDIO_DIR, FEATURES_DIR, JOINTS_DIR, STATE_DIR, TEXTS_DIR
from ..io import load_npy, read_regular_file, save_json, save_npy
from ..util import sha256_file
from .dataset import Clip, InputError
from ..data.folder import npy_frames
from .staging import ClipFiles

__all__ = ["RunState", "ClipResult", "TrackResult", "clip_job", "track_job"]


@dataclass(frozen=True)
class RunState:
    """What every job of one run needs (sent once to each worker process)."""

    out: str
    fps: float
    source: str
    overwrite: bool
    fingerprint: str
    loader: object
    resample: str
    track_sha256: dict = field(default_factory=dict)
    slicing: object = None  # a SliceSpec, or None for no training slices


@dataclass
class ClipResult:
    """Outcome of one clip: its index row, and an error or how it was obtained."""

    row: dict
    error: str | None = None
    resumed: bool = False
    input_sha256: str | None = None
    kept: bool = False  # failed now, but valid outputs of these very inputs are on disk
    slices: list = field(default_factory=list)  # index rows of the clip's training slices


@dataclass
class TrackResult:
    key: str
    sha256: str | None = None
    error: str | None = None


def format_error(error: BaseException) -> str:
    """One line for ``errors.csv``: our messages as they are, others with their type."""
    text = str(error).strip().replace("\n", " ")
    if isinstance(error, MotionkitError):
        return text or type(error).__name__
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


@functools.lru_cache(maxsize=None)
def _writer_for(pid: int):
    # Array writes of a clip go through a few threads so that their fsync
    # latencies overlap; one pool per process (the pid key keeps a forked
    # child from reusing its parent's threads).
    from concurrent.futures import ThreadPoolExecutor

    return ThreadPoolExecutor(max_workers=8)


def output_paths(out: Path, seq_id: str, extra_names=()) -> dict:
    """Output file of each array folder of a clip (by folder name)."""
    names = [FEATURES_DIR, JOINTS_DIR, *extra_names]
    return {name: out / name / f"{seq_id}.npy" for name in names}


def _done_path(out: Path, seq_id: str) -> Path:
    return out / STATE_DIR / "done" / f"{seq_id}.json"


def _marker_key(state: RunState, clip: Clip, input_sha: str) -> dict:
    return {"input_sha256": input_sha, "fingerprint": state.fingerprint,
            "audio_sha256": state.track_sha256.get(clip.track) if clip.track is not None else None}


def previous_outputs(out: Path, clip: Clip, key: dict) -> dict | None:
    """The done marker of ``clip`` when it matches ``key`` and its files are intact, else ``None``."""
    try:
        previous = json.loads(_done_path(out, clip.seq_id).read_text(encoding="utf-8"))
        if not isinstance(previous, dict) or {name: previous.get(name) for name in key} != key:
            return None
        expected = previous["outputs"]
        texts = [clip.seq_id, *(slice_row["id"] for slice_row in previous.get("slices", []))]
        if not expected or not all((out / TEXTS_DIR / f"{name}.txt").is_file() for name in texts):
            return None
        if all(npy_frames(out / relative) == frames for relative, frames in expected.items()):
            return previous
    except (OSError, ValueError, KeyError, AttributeError, TypeError):
        pass  # an unreadable marker means "not done"
    return None


def base_row(clip: Clip, source: str, columns) -> dict:
    row = {column: "" for column in columns}
    row.update({"id": clip.seq_id, "source": source, "split": clip.split, "input": clip.input_name})
    for key, value in clip.info.items():
        if key in row:
            row[key] = "" if value is None else value
    return row


#: Index columns that come from the scan of *this* run (split lists, ignore list, metadata), never from
#: a done marker: a changed split file must move a resumed clip (issue 21 #5).
_SCAN_COLUMNS = ("id", "source", "split", "input")


def _current(previous_row: dict, row: dict, clip: Clip) -> dict:
    """An earlier run's index row with the fields the scan of this run decides."""
    return {**previous_row, **{key: row[key] for key in (*_SCAN_COLUMNS, *clip.info) if key in row}}


def _resumed(previous: dict, row: dict, clip: Clip, **result) -> ClipResult:
    current = _current(previous["row"], row, clip)
    slices = [{**slice_row, "split": current["split"]} for slice_row in previous.get("slices", [])]
    return ClipResult(current, slices=slices, **result)


def clip_job(state: RunState, item) -> ClipResult:
    """Convert one clip (``item = (clip, base_row)``); never raises for bad input."""
    clip, row = item
    out = Path(state.out)
    try:
        raw = read_regular_file(clip.input_path)  # regular files only, bounded (motionkit.io)
    except OSError as error:
        return ClipResult({**row, "status": "failed"}, f"cannot read {clip.input_name}: {error.strerror or error}")
    except MotionkitError as error:
        return ClipResult({**row, "status": "failed"}, f"cannot read {clip.input_name}: {error}")
    input_sha = hashlib.sha256(raw).hexdigest()
    key = _marker_key(state, clip, input_sha)
    previous = previous_outputs(out, clip, key)
    if previous is not None and not state.overwrite:
        return _resumed(previous, row, clip, resumed=True, input_sha256=input_sha)
    try:
        row, outputs, slices = _convert(state, clip, raw, row, out)
        save_json(_done_path(out, clip.seq_id), {**key, "row": row, "outputs": outputs, "slices": slices})
    except Exception as error:
        if previous is not None:  # e.g. --overwrite into a read-only folder: the old files are still right
            return _resumed(previous, row, clip, error=format_error(error), input_sha256=input_sha, kept=True)
        return ClipResult({**row, "status": "failed"}, format_error(error), input_sha256=input_sha)
    return ClipResult(row, input_sha256=input_sha, slices=slices)


def _joints_20(state: RunState, joints: np.ndarray, fps_in: float) -> np.ndarray:
    from ..features import resample

    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1] < 22 or joints.shape[2] != 3:
        raise InputError(f"the loader produced joints of shape {joints.shape}")
    # ``--resample auto`` is resample's own "auto" (stride for an integer ratio, else linear).
    joints_20 = resample(joints[:, :22], fps_in, state.fps, method=state.resample)
    if len(joints_20) < 2:
        raise InputError(
            f"too short: {len(joints)} frames at {fps_in:g} FPS give {len(joints_20)} frame at {state.fps:g} FPS "
            "(the 263-dim features need at least 2)"
        )
    return joints_20


def _hml263(joints_20: np.ndarray, what: str = ""):
    from ..features import hml263_to_joints, joints_to_hml263

    features = np.asarray(joints_to_hml263(joints_20), dtype=np.float32)
    if not np.all(np.isfinite(features)):
        raise InputError(f"the 263-dim features{what} contain NaN (degenerate pose, e.g. hips collinear with up)")
    return features, np.asarray(hml263_to_joints(features), dtype=np.float32)


def _features(state: RunState, joints: np.ndarray, fps_in: float):
    return _hml263(_joints_20(state, joints, fps_in))


def _slices(state: RunState, clip: Clip, motion, joints_20, audio_rows, row: dict, out: Path, files, outputs) -> list:
    """Stage the training slices of one sequence; their index rows."""
    from .slicing import slice_name, slice_ranges

    rows = []
    duration = len(motion.joints) / float(motion.fps)
    for k, (start, end) in enumerate(slice_ranges(len(joints_20), duration, state.slicing, state.fps)):
        name = slice_name(clip.seq_id, k)
        features, new_joints = _hml263(joints_20[start:end], f" of slice {k} (frames {start}:{end})")
        captions = motion.span_captions(start / state.fps, end / state.fps) if motion.span_captions else \
            motion.captions
        staged = {FEATURES_DIR: features, JOINTS_DIR: new_joints}
        if motion.slice_arrays is not None:
            staged.update({folder: np.asarray(array, dtype=np.float32)
                           for folder, array in motion.slice_arrays(start, end).items()})
        if audio_rows is not None:
            staged[AUDIO_DIR] = audio_rows[start:start + len(features)]
        for folder, array in staged.items():
            files.add_npy(out / folder / f"{name}.npy", array)
            outputs[f"{folder}/{name}.npy"] = int(len(array))
        files.add_text(out / TEXTS_DIR / f"{name}.txt", "".join(line + "\n" for line in captions))
        rows.append({**row, "id": name, "frames_in": "", "frames": int(len(features)),
                     "seconds": round((end - start) / state.fps, 4), "kind": "slice", "sequence": clip.seq_id,
                     "frame_start": int(start), "frame_end": int(start + len(features))})
    return rows


def _convert(state: RunState, clip: Clip, raw: bytes, row: dict, out: Path):
    motion = state.loader(clip, raw)
    joints_20 = _joints_20(state, motion.joints, float(motion.fps))
    features, new_joints = _hml263(joints_20)
    arrays = {name: np.asarray(array, dtype=np.float32) for name, array in motion.extra_arrays.items()}
    arrays[JOINTS_DIR] = new_joints
    arrays[FEATURES_DIR] = features
    paths = output_paths(out, clip.seq_id, list(motion.extra_arrays))
    files = ClipFiles(_writer_for(os.getpid()))
    for name, array in arrays.items():
        files.add_npy(paths[name], array)
    files.add_text(out / TEXTS_DIR / f"{clip.seq_id}.txt", "".join(line + "\n" for line in motion.captions))
    outputs = {paths[name].relative_to(out).as_posix(): int(len(array)) for name, array in arrays.items()}
    audio_rows = None
    if clip.track is not None:
        from ..audio.features import rows_for_motion

        rows = load_npy(out / STATE_DIR / "audio" / f"{clip.track}.npy")
        audio_path = out / AUDIO_DIR / f"{clip.seq_id}.npy"
        audio_rows = rows_for_motion(rows, len(features), fps=state.fps)
        files.add_npy(audio_path, audio_rows)
        outputs[audio_path.relative_to(out).as_posix()] = int(len(features))
    row = {
        **row,
        "fps_in": float(motion.fps),
        "frames_in": int(len(motion.joints)),
        "frames": int(len(features)),
        "seconds": round(len(motion.joints) / float(motion.fps), 4),
        "status": "ok",
        "kind": "sequence",
        "sequence": clip.seq_id,
        "frame_start": 0,
        "frame_end": int(len(features)),
    }
    slices = [] if state.slicing is None else _slices(state, clip, motion, joints_20, audio_rows, row, out, files,
                                                      outputs)
    files.commit()
    return row, outputs, slices


def track_job(state: RunState, track) -> TrackResult:
    """Audio features of one track, from the cache when it matches (runs in a worker)."""
    from ..audio.features import AUDIO_RECIPE, audio_features

    result = TrackResult(track.key)
    path = Path(track.path)
    if not os.path.lexists(path):  # a FIFO or a device is there: sha256_file refuses it by name below
        result.error = f"missing audio file {track.path}"
        return result
    try:
        result.sha256 = sha256_file(path)
        cache = Path(state.out) / STATE_DIR / "audio" / f"{track.key}.npy"
        meta_path = cache.with_suffix(".json")
        meta = {"sha256": result.sha256, "recipe": AUDIO_RECIPE, "fps": state.fps, "start_bpm": track.start_bpm}
        if not state.overwrite and _cache_matches(cache, meta_path, meta):
            return result
        save_npy(cache, audio_features(path, fps=state.fps, start_bpm=track.start_bpm))
        save_json(meta_path, meta)
    except Exception as error:  # reported for every clip of the track; other tracks go on
        result.error = f"cannot read audio {track.path}: {format_error(error)}"
    return result


def _cache_matches(cache: Path, meta_path: Path, meta: dict) -> bool:
    try:
        return (json.loads(meta_path.read_text(encoding="utf-8")) == meta
                and npy_frames(cache) is not None)
    except (OSError, ValueError):
        return False  # recompute a damaged cache
