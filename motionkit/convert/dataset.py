"""The dataset interface: what one dataset module provides to the conversion runner.

A dataset module (``aistpp.py``, ``beat2.py``, ...) declares one
:class:`Dataset` value::

    DATASET = Dataset(name="aist++", options=AistppOptions, scan=scan)

- ``scan(root, options) -> DatasetScan`` lists the clips (id, split, source
  file, index metadata, audio track), the input checksums, the options to record
  in the manifest and a picklable ``loader``;
- ``loader(clip, raw_bytes) -> Motion`` turns one clip's source file (its bytes,
  read and checksummed by the runner) into joint positions at the source frame
  rate.  It raises :class:`InputError` for bad input (the clip fails, the others
  go on).

Everything else -- the process pool, resume markers, staging and writing the
HumanML3D-layout folder, lists, statistics, manifest -- belongs to the runner
(:func:`motionkit.convert.run_conversion`).  A new dataset is one module with a
``DATASET`` plus one line in ``cli/convert_cmd.py``; see ``docs/architecture.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

from ..exceptions import MotionkitError

__all__ = [
    "InputError",
    "OutputFolderError",
    "EmptySplitError",
    "AudioTrack",
    "Clip",
    "Motion",
    "DatasetScan",
    "Dataset",
    "Conversion",
    "ResampleOption",
]

#: ``--resample``: ``auto`` = stride for integer frame-rate ratios, linear otherwise.
ResampleOption = Literal["auto", "stride", "linear"]


class InputError(MotionkitError):
    """One input file is unusable (reported in ``errors.csv``; the others still convert)."""


class OutputFolderError(MotionkitError):
    """The output folder cannot be used (not ours, inside an input folder, locked, ...)."""


class EmptySplitError(MotionkitError):
    """A train, val or test list would be empty (``allow_empty_split=True`` / ``--allow-empty-split`` converts anyway)."""


@dataclass
class AudioTrack:
    """An audio file whose features are computed once for every clip that uses it.

    Attributes
    ----------
    key : str
        Cache key (AIST++: the music id; BEAT2: the clip id).
    path : str
        Absolute path of the audio file.
    input_name : str
        Path relative to the dataset root (manifest).
    start_bpm : float or None
        Tempo prior of the beat tracker (``None``: estimated).
    """

    key: str
    path: str
    input_name: str
    start_bpm: float | None = None


@dataclass
class Clip:
    """One motion file to convert.

    Attributes
    ----------
    seq_id : str
        Output id (file stem of every output).
    input_path : str
        Absolute path of the motion file.
    input_name : str
        Path relative to the dataset root (index, manifest, messages).
    split : str
        ``train`` / ``val`` / ``test`` / another label / ``""`` (none).
    info : dict
        Index columns of the dataset (genre, speaker, music_id, bpm, ...).
    track : str or None
        Key of its :class:`AudioTrack` (``None``: no audio features).
    extra : dict
        Other per-clip inputs the loader needs, e.g. ``{"textgrid": path}``.
    status : {"pending", "ignored"}
        ``ignored`` clips are left out of every output.
    error : str or None
        A problem found while scanning (the clip fails without running).
    """

    seq_id: str
    input_path: str
    input_name: str
    split: str = ""
    info: dict = field(default_factory=dict)
    track: str | None = None
    extra: dict = field(default_factory=dict)
    status: Literal["pending", "ignored"] = "pending"
    error: str | None = None


@dataclass
class Motion:
    """One clip as loaded by a dataset: joint positions at the source frame rate.

    Attributes
    ----------
    joints : np.ndarray, shape (T, J >= 22, 3)
        Joint positions in metres, y-up, translation included (the first 22 in
        the SMPL body order).
    fps : float
        Frame rate of ``joints``.
    captions : list of str
        HumanML3D caption lines (``caption#tok/POS ...#start#end``).
    extra_arrays : dict
        Other arrays to save, folder name -> array (``{"joints60": (N, 24, 3)}``).
        Whole sequences only: training slices get ``slice_arrays``' instead.
    span_captions : callable, optional
        ``span_captions(start_s, end_s) -> list of str``: the caption lines of
        the part ``[start_s, end_s)`` (seconds from the first frame), for the
        training slices (BEAT2: the words spoken then).  ``None``: every slice
        has ``captions``.
    slice_arrays : callable, optional
        ``slice_arrays(start, end) -> {folder: array}``: the extra arrays of
        the training slice of 20-FPS frames ``[start, end)``, computed from
        that part alone as the slice's 263 is (``--hands``: a representation
        relative to its first frame cannot be cut out of the whole
        sequence's rows).  ``None``: slices get no extra arrays.
    """

    joints: np.ndarray
    fps: float
    captions: list = field(default_factory=list)
    extra_arrays: dict = field(default_factory=dict)
    span_captions: Callable[[float, float], list] | None = None
    slice_arrays: Callable[[int, int], dict] | None = None


@dataclass
class DatasetScan:
    """What :attr:`Dataset.scan` returns: the clips and everything the runner records about them.

    Attributes
    ----------
    clips : list of Clip
    tracks : dict
        Track key -> :class:`AudioTrack`.
    loader : callable
        ``loader(clip, raw_bytes) -> Motion``; picklable (it is sent to worker
        processes).
    options : dict
        JSON-able description of the options, recorded in ``manifest.json`` and
        in the resume fingerprint.
    inputs : dict
        Input name -> sha256 of the files read while scanning (splits, model).
    input_folders : tuple of Path
        Folders the output may not be inside of (nor contain).
    warnings : list of str
    layout : dict
        Manifest descriptions of the dataset's extra output folders.
    statistics_split : {"train", "all"}
        Clips ``Mean.npy`` / ``Std.npy`` come from (HumanML3D's own build: all).
    slicing : SliceSpec or None
        Training slices of every sequence (:mod:`.slicing`); ``None``: the
        split lists list whole sequences (HumanML3D, whose index crops are its clips).
    split_sources : dict
        Where each split came from (split -> description), for messages and the manifest.
    """

    clips: list
    tracks: dict
    loader: Callable[[Clip, bytes], Motion]
    options: dict
    inputs: dict = field(default_factory=dict)
    input_folders: tuple = ()
    warnings: list = field(default_factory=list)
    layout: dict = field(default_factory=dict)
    statistics_split: Literal["train", "all"] = "train"
    slicing: Any = None
    split_sources: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Dataset:
    """A dataset module's declaration.

    Attributes
    ----------
    name : str
        Source name written to the manifest (``"aist++"``).
    options : type
        Dataclass of the dataset's options (``scan``'s second argument).
    scan : callable
        ``scan(root, options) -> DatasetScan``.
    """

    name: str
    options: type
    scan: Callable[[Path, Any], DatasetScan]

    def conversion(self, root, out, **options) -> "Conversion":
        """Scan ``root`` with ``options`` (keywords of :attr:`options`) -> :class:`Conversion`."""
        root = Path(root).resolve()
        return Conversion(source=self.name, root=root, out=Path(out), scan=self.scan(root, self.options(**options)))


@dataclass
class Conversion:
    """A scanned dataset and where to write it: what :func:`run_conversion` runs."""

    source: str
    root: Path
    out: Path
    scan: DatasetScan

    @property
    def sequences(self) -> list:
        return self.scan.clips

    @property
    def warnings(self) -> list:
        return self.scan.warnings
