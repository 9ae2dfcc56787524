"""The conversion runner shared by every dataset (see :mod:`.dataset` for the dataset side).

:func:`run_conversion` takes a :class:`~.dataset.Conversion` (a dataset's scan
plus the output folder) and

1. checks the output folder (:mod:`.output_folder`: new, empty or ours; real
   folders only; locked for the run) and removes the temporaries a killed run
   left in our folders;
2. computes each distinct audio track's features once (:func:`.jobs.track_job`,
   cached under ``.motionkit/audio/``);
3. converts every clip (:func:`.jobs.clip_job`): a clip's files become visible
   together once all of them are written, then its ``.motionkit/done/{id}.json``
   marker; a rerun skips clips whose marker matches the input checksum, the
   options and the audio checksum (``overwrite=True`` redoes them);
4. writes ``index.csv``, ``errors.csv``, the split lists (training slices in
   ``{split}.txt``, whole sequences in ``full_{split}.txt``), ``Mean.npy`` /
   ``Std.npy`` (train split, i.e. what the loaders see) and ``manifest.json``
   (:mod:`.summary_files`).

A conversion whose train, val or test list would be empty stops before any
work with :class:`~.dataset.EmptySplitError` (``allow_empty_split=True`` to
convert anyway): every model repository's loader fails on an empty list.

Stale outputs (one rule): a converter never deletes a file.  A clip that fails
keeps whatever an earlier run left on disk, and is listed only when those files
were made from the current input with the current options (else it is left out
of every list and ``index.csv`` says ``failed``).

Every output depends only on the inputs and the options, never on the number
of worker processes or on the order in which they finish.
"""

from __future__ import annotations

import os

import json
import re
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import __version__
from ..exceptions import MotionkitError
from ..folder_layout import AUDIO_DIR, FEATURES_DIR, HML_FPS, JOINTS_DIR, SPLITS, STATE_DIR, TEXTS_DIR  # noqa: F401
from ..util import sha256_file, valid_int
from .dataset import AudioTrack, Clip, Conversion, EmptySplitError, InputError, OutputFolderError
from .jobs import ClipResult, RunState, base_row, clip_job, track_job
from .output_folder import OutputLock, check_real_folders, prepare_output, remove_stale_temporaries
from ..parallel import WorkerCrash, map_jobs, no_progress
from .summary_files import INDEX_COLUMNS, write_index, write_lists, write_manifest, write_statistics

__all__ = [
    "InputError",
    "OutputFolderError",
    "EmptySplitError",
    "Sequence",
    "Track",
    "Conversion",
    "ConversionResult",
    "Counts",
    "ClipError",
    "run_conversion",
    "sha256_file",
    "STATE_DIR",
    "TARGET_FPS",
]

#: Frame rate of every HumanML3D-layout output (the one definition: :data:`motionkit.folder_layout.HML_FPS`).
TARGET_FPS = HML_FPS
# Former names of the dataset records, kept for existing imports.
Sequence = Clip
Track = AudioTrack


@dataclass(frozen=True)
class ClipError:
    """One failed clip: its id, its input file (relative to the root) and why."""

    id: str
    input: str
    error: str


@dataclass(frozen=True)
class Counts:
    """Clips of a conversion: whole sequences, and (``*_slices``) the training slices of the valid ones."""

    sequences: int
    ok: int
    failed: int
    ignored: int
    train: int
    val: int
    test: int
    slices: int = 0
    train_slices: int = 0
    val_slices: int = 0
    test_slices: int = 0


@dataclass
class ConversionResult:
    """What :func:`run_conversion` returns (also summarised in ``manifest.json``)."""

    out: str
    counts: Counts
    errors: list = field(default_factory=list)
    resumed: int = 0
    converted: int = 0
    seconds: float = 0.0
    warnings: list = field(default_factory=list)


def _fingerprint(obj) -> str:
    import hashlib

    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode("utf-8")).hexdigest()


def _our_folders(conversion: Conversion) -> list:
    extra = list(conversion.scan.layout)
    return [FEATURES_DIR, JOINTS_DIR, TEXTS_DIR, AUDIO_DIR, *extra, STATE_DIR, f"{STATE_DIR}/done",
            f"{STATE_DIR}/audio"]


#: An output id: a file stem that every list and reader accepts (``\Z``: no trailing newline).
_OUTPUT_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*\Z")


_SLICE_ID = re.compile(r"(.+)_slice[0-9]+\Z")


def _check_id(clip: Clip) -> None:
    if clip.error is None and not _OUTPUT_ID.match(clip.seq_id):
        clip.error = (f"the name {clip.seq_id!r} cannot be an output id (letters, digits and _ . + - only, "
                      "starting with a letter or digit)")


def _runnable(conversion: Conversion) -> tuple[list, list]:
    """Clips sorted by id, and those to run (pending, no scan error, audio file present)."""
    clips = sorted(conversion.scan.clips, key=lambda c: c.seq_id)
    ids = [c.seq_id for c in clips]
    if len(set(ids)) != len(ids):
        duplicates = sorted({i for i in ids if ids.count(i) > 1})
        raise MotionkitError(f"several input files map to the same output id: {', '.join(duplicates[:5])}")
    if conversion.scan.slicing is not None:
        known = set(ids)
        taken = [i for i in ids if _SLICE_ID.match(i) and _SLICE_ID.match(i).group(1) in known]
        if taken:
            raise MotionkitError(f"input {taken[0]!r} has the name of a training slice of {taken[0].rsplit('_', 1)[0]!r}; "
                                 "rename it or convert with --slices none")
    tracks = conversion.scan.tracks
    for clip in clips:  # a bad name or a missing audio file is known before any work
        _check_id(clip)
        # Only what is not there at all: a FIFO or a device is refused by name when it is read.
        if clip.status == "pending" and clip.error is None and clip.track is not None \
                and not os.path.lexists(tracks[clip.track].path):
            clip.error = f"missing audio file {tracks[clip.track].path}"
    return clips, [c for c in clips if c.status == "pending" and c.error is None]


def _import_librosa() -> None:
    """Import librosa's submodules here, once, so that forked audio workers inherit them.

    librosa loads its submodules lazily: ``import librosa`` alone would leave
    each worker to import (and compile) them again.
    """
    try:
        import librosa.beat  # noqa: F401
        import librosa.feature  # noqa: F401
        import librosa.onset  # noqa: F401
    except Exception:  # the audio stage reports a real problem itself
        pass


def _audio_stage(conversion, runnable, state, jobs, progress) -> dict:
    """Track key -> TrackResult for the tracks the runnable clips use."""
    keys = sorted({c.track for c in runnable if c.track is not None})
    if keys and jobs > 1:
        _import_librosa()
    tracks = [conversion.scan.tracks[key] for key in keys]
    results = map_jobs(track_job, tracks, state=state, jobs=min(jobs, max(1, len(tracks))), progress=progress,
                       label="audio tracks")
    return {key: _crash_to_track(key, result) for key, result in zip(keys, results)}


def _crash_to_track(key, result):
    if isinstance(result, WorkerCrash):
        from .jobs import TrackResult

        return TrackResult(key, error=f"audio {key}: {result.message}")
    return result


def _clip_stage(runnable, tracks_done, state, source, jobs, progress) -> dict:
    """Clip id -> ClipResult for the runnable clips (those whose track failed fail here)."""
    results, items = {}, []
    for clip in runnable:
        row = base_row(clip, source, INDEX_COLUMNS)
        track = tracks_done.get(clip.track) if clip.track is not None else None
        if track is not None and track.error:
            results[clip.seq_id] = ClipResult({**row, "status": "failed"}, track.error)
        else:
            items.append((clip, row))
    for (clip, row), result in zip(items, map_jobs(clip_job, items, state=state, jobs=jobs, progress=progress,
                                                   label="sequences")):
        if isinstance(result, WorkerCrash):
            result = ClipResult({**row, "status": "failed"}, result.message)
        results[clip.seq_id] = result
    return results


def _rows_and_errors(clips, results, source) -> tuple[list, list]:
    rows, errors = [], []
    for clip in clips:
        result = results.get(clip.seq_id)
        if result is not None:
            rows.append(result.row)
            if result.error:
                kept = " (the files of an earlier run of the same input are kept and listed)" if result.kept else ""
                errors.append(ClipError(clip.seq_id, clip.input_name, result.error + kept))
            continue
        row = base_row(clip, source, INDEX_COLUMNS)
        row["status"] = "ignored" if clip.status == "ignored" else "failed"
        if clip.status != "ignored":
            errors.append(ClipError(clip.seq_id, clip.input_name, clip.error))
        rows.append(row)
    return rows, errors


def _checksums(conversion, clips, results, tracks_done) -> dict:
    inputs = dict(conversion.scan.inputs)
    for key, track in tracks_done.items():
        if track.sha256:
            inputs[conversion.scan.tracks[key].input_name] = track.sha256
    for clip in clips:
        result = results.get(clip.seq_id)
        if result is not None and result.input_sha256:
            inputs[clip.input_name] = result.input_sha256
    return inputs


def _check_splits(conversion: Conversion, clips: list, allow_empty_split: bool) -> None:
    """Stop before any work when a train, val or test list would be empty."""
    if allow_empty_split:
        return
    to_run = [clip for clip in clips if clip.status == "pending"]
    sizes = {split: sum(clip.split == split for clip in to_run) for split in SPLITS}
    empty = [split for split in SPLITS if not sizes[split]]
    if empty:
        sources = conversion.scan.split_sources
        where = "; ".join(f"{split}: {sources[split]}" for split in SPLITS if split in sources)
        raise EmptySplitError(
            f"the {'/'.join(empty)} split{'s' if len(empty) > 1 else ''} would be empty "
            f"({len(to_run)} sequences: {sizes['train']} train, {sizes['val']} val, {sizes['test']} test"
            f"{'; ' + where if where else ''}); every model repository's loader fails on an empty list. "
            "Give the split files, or pass --allow-empty-split (allow_empty_split=True) to convert anyway")


def _check_slices(counts: Counts) -> None:
    """A split with sequences but no training slice (all too short) is an empty training list."""
    from .slicing import MIN_SLICE_ROWS

    empty = [split for split in SPLITS if getattr(counts, split) and not getattr(counts, f"{split}_slices")]
    if empty:
        raise EmptySplitError(
            f"{'/'.join(empty)}.txt list no training slice: every {'/'.join(empty)} sequence is shorter than "
            f"{(MIN_SLICE_ROWS + 1) / HML_FPS:g} s ({MIN_SLICE_ROWS} feature rows, the shortest clip every loader "
            "keeps); the whole sequences are in full_*.txt. Pass --allow-empty-split to accept it, or --slices none")


def _slice_rows(rows: list, results: dict, sliced: bool) -> tuple[list, list]:
    """(training slice rows of the valid sequences, index rows: each sequence followed by its slices)."""
    slices, index_rows = [], []
    for row in rows:
        index_rows.append(row)
        result = results.get(row["id"])
        if sliced and row["status"] == "ok" and result is not None:
            own = [{**slice_row, "split": row["split"]} for slice_row in result.slices]
            slices += own
            index_rows += own
    return slices, index_rows


def _finish(conversion, out, clips, results, tracks_done) -> tuple[Counts, list]:
    rows, errors = _rows_and_errors(clips, results, conversion.source)
    ok_rows = [row for row in rows if row["status"] == "ok"]
    sliced = conversion.scan.slicing is not None
    slices, index_rows = _slice_rows(rows, results, sliced)
    split_ids, full_ids = write_lists(out, ok_rows, slices if sliced else None)
    statistics = write_statistics(out, split_ids, slices if sliced else ok_rows,
                                  split=conversion.scan.statistics_split)
    write_index(out, index_rows, [asdict(error) for error in errors])
    counts = Counts(sequences=len(rows), ok=len(ok_rows), failed=len(errors),
                    ignored=sum(row["status"] == "ignored" for row in rows),
                    **{split: len(full_ids[split]) for split in SPLITS}, slices=len(slices),
                    **{f"{split}_slices": len(split_ids[split]) if sliced else 0 for split in SPLITS})
    write_manifest(out, source=conversion.source, options=_manifest_options(conversion), counts=asdict(counts),
                   statistics=statistics, inputs=_checksums(conversion, clips, results, tracks_done),
                   layout_extra=conversion.scan.layout)
    return counts, errors


def _manifest_options(conversion: Conversion) -> dict:
    """The dataset's options plus the runner's own: slicing and where each split came from."""
    slicing = conversion.scan.slicing
    options = {**conversion.scan.options, "slices": None if slicing is None else slicing.manifest()}
    if conversion.scan.split_sources:
        options["split_sources"] = dict(conversion.scan.split_sources)
    return options


def run_conversion(conversion: Conversion, *, jobs: int = 1, overwrite: bool = False,
                   progress=None, allow_empty_split: bool = False) -> ConversionResult:
    """Run a conversion end to end (see the module docstring).

    Parameters
    ----------
    conversion : Conversion
        From :meth:`Dataset.conversion` (or ``aist_conversion`` / ``beat_conversion``).
    jobs : int
        Worker processes (1 = in this process).  Outputs do not depend on it.
    overwrite : bool
        Redo finished clips and audio tracks instead of skipping them.
    progress : callable, optional
        ``progress(total, label)`` -> context manager with ``update(n)``
        (e.g. a ``click.progressbar`` factory).
    allow_empty_split : bool
        Convert even when the train, val or test list would be empty (else
        :class:`EmptySplitError` before any work).

    Returns
    -------
    ConversionResult
    """
    started = time.perf_counter()
    jobs = valid_int(jobs, name="jobs")
    from .. import features  # noqa: F401  (imported before any worker is forked)

    out = Path(conversion.out).resolve()
    _check_splits(conversion, conversion.scan.clips, allow_empty_split)
    prepare_output(out, conversion.source, conversion.scan.input_folders)
    check_real_folders(out, _our_folders(conversion))
    with OutputLock(out):
        remove_stale_temporaries(out, ["", *_our_folders(conversion)])
        clips, runnable = _runnable(conversion)
        slicing = conversion.scan.slicing
        state = RunState(out=str(out), fps=TARGET_FPS, source=conversion.source, overwrite=bool(overwrite),
                         fingerprint=_fingerprint({"options": conversion.scan.options, "version": __version__,
                                                   **({} if slicing is None else {"slices": slicing.manifest()})}),
                         loader=conversion.scan.loader, resample=conversion.scan.options.get("resample", "auto"),
                         slicing=slicing)
        progress = progress or no_progress
        tracks_done = _audio_stage(conversion, runnable, state, jobs, progress)
        state = RunState(**{**asdict_shallow(state), "track_sha256": {k: t.sha256 for k, t in tracks_done.items()}})
        results = _clip_stage(runnable, tracks_done, state, conversion.source, jobs, progress)
        counts, errors = _finish(conversion, out, clips, results, tracks_done)
    if conversion.scan.slicing is not None and not allow_empty_split:
        _check_slices(counts)
    return ConversionResult(
        out=str(out), counts=counts, errors=errors,
        resumed=sum(1 for r in results.values() if r.resumed),
        converted=sum(1 for r in results.values() if not r.resumed and not r.error),
        seconds=time.perf_counter() - started, warnings=list(conversion.warnings),
    )


def asdict_shallow(instance) -> dict:
    """Fields of a dataclass without copying them (``dataclasses.asdict`` deep-copies)."""
    return {name: getattr(instance, name) for name in instance.__dataclass_fields__}
