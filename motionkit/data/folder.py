"""Read-only access to a converted folder in the HumanML3D layout.

Layout (EricGuo5513/HumanML3D ``README.md``, "Data Structure"; what
``motionkit convert`` writes)::

    new_joint_vecs/{id}.npy   (T, 263) float32 features at 20 FPS   required
    Mean.npy, Std.npy         (263,) dataset statistics             required
    train.txt val.txt test.txt all.txt ...  bare ids, one per line  at least one
    new_joints/{id}.npy       (T, 22, 3) joint positions in metres  optional
    texts/{id}.txt            caption#tok/POS ...#start#end lines   optional
    audio_features/{id}.npy   (T, A) one row per feature frame      optional
    index.csv, manifest.json  provenance                            optional

Nothing here imports torch; arrays are plain numpy.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..io import load_npy, read_json_file, read_npy_header, read_text_file
from ..util import valid_finite, valid_fps
from .captions import Caption, read_captions
from .normalization import _valid_stats

from ..folder_layout import (  # noqa: F401 (re-exported)
    AUDIO_DIR, FEATURES_DIR, HANDS_FEATURES_DIR, HANDS_JOINTS_DIR, HANDS_MEAN_FILE, HANDS_STD_FILE, HML_FPS,
    JOINTS_DIR, TEXTS_DIR,
)
from ..skeleton_spec import spec_for_dim


#: ``ConvertedFolder(missing_clips=...)`` choices.
MISSING_CLIPS = ("error", "skip")


def npy_header(path: Path) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype of a ``.npy`` file, reading only its header (:func:`motionkit.io.read_npy_header`:
    regular files only, numeric dtypes only, claimed size checked against the file and the limits).

    Raises
    ------
    FileNotFoundError
        No such file.
    motionkit.ParameterError
        Not a readable ``.npy`` file (``motionkit.io.InputFileError`` names the file).
    """
    try:
        header = read_npy_header(path)
    except FileNotFoundError:
        raise
    except OSError as error:
        raise ParameterError(f"{path} is not a readable .npy file: {error}") from None
    return tuple(header.shape), header.dtype


def _read(path: Path, reader):
    """``reader(path)`` with every failure a :class:`ParameterError` naming the file.

    The readers of :mod:`motionkit.io` refuse FIFOs, devices and folders by
    kind, bound the bytes, check ``.npy`` headers before data and name the
    first bad byte of text that is not UTF-8; a missing or unreadable file
    (``OSError``) is said in one line too.
    """
    try:
        return reader(path)
    except OSError as error:
        raise ParameterError(f"cannot read {path}: {error.strerror or error}") from None


def _manifest_fps(manifest, path: Path):
    """The manifest's ``"fps"`` entry: absent (None) or a finite positive number, nothing else."""
    if not isinstance(manifest, dict) or "fps" not in manifest:
        return None
    value = manifest["fps"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ParameterError(f"{path}: \"fps\" must be a positive number, got {value!r}")
    return float(value)


def npy_frames(path: Path) -> int | None:
    """Rows of a ``.npy`` file from its header; ``None`` when missing, unreadable or 0-d."""
    try:
        shape, _ = npy_header(path)
    except (OSError, ParameterError):
        return None
    return shape[0] if shape else None


class ConvertedFolder:
    """A converted motion folder (HumanML3D layout), checked on opening.

    Parameters
    ----------
    root : str or pathlib.Path
        The folder.
    fps : float, keyword-only
        Frame rate of the arrays, used to turn caption spans (seconds) into
        frames.  HumanML3D-layout folders are 20 FPS; when ``manifest.json``
        has a numeric ``"fps"`` entry it must agree (``convert kit``: 12.5).
    hands : bool, keyword-only
        Read the body + hands features of ``convert ... --hands``
        (``new_joint_vecs_hands/``, ``Mean_hands.npy`` / ``Std_hands.npy``)
        instead of the 263.  The feature size (263, 251 KIT-ML, 623) is the
        statistics' length (:attr:`dim`, :attr:`skeleton`).
    missing_clips : {"error", "skip"}, keyword-only
        What to do with ids of a split list whose features file
        (``new_joint_vecs/{id}.npy``) is absent (a partial download):
        ``"error"`` (default) raises when the clip is read; ``"skip"`` leaves
        them out of :meth:`split_ids`, lists them in :attr:`missing` and warns
        with their number (the model repositories' loaders skip them silently).

    Attributes
    ----------
    root : pathlib.Path
    mean, std : np.ndarray, shape (263,), float32
        ``Mean.npy`` and ``Std.npy`` as stored (no ``feat_bias``; see
        :func:`motionkit.data.training_std`).
    manifest : dict
        ``manifest.json`` when present, else ``{}``.
    fps : float
    missing : dict
        ``{split: [ids]}`` of the clips skipped by ``missing_clips="skip"``.

    Raises
    ------
    motionkit.ParameterError
        When the folder lacks ``new_joint_vecs/``, ``Mean.npy``/``Std.npy`` or
        any split list, or when the statistics have the wrong shape.

    Examples
    --------
    >>> folder = ConvertedFolder("converted/aistpp")            # doctest: +SKIP
    >>> ids = folder.split_ids("train")                          # doctest: +SKIP
    >>> features = folder.load_features(ids[0])  # (T, 263)      # doctest: +SKIP
    """

    def __init__(self, root, *, fps: float = HML_FPS, hands: bool = False, missing_clips: str = "error"):
        if missing_clips not in MISSING_CLIPS:
            raise ParameterError(f"missing_clips must be one of {MISSING_CLIPS}, got {missing_clips!r}")
        self.missing_clips = missing_clips
        self.missing: dict[str, list[str]] = {}
        self.root = Path(root)
        # ``hands``: the body + hands features of ``convert ... --hands`` (new_joint_vecs_hands/, Mean_hands.npy).
        self.features_dir = HANDS_FEATURES_DIR if hands else FEATURES_DIR
        self.joints_dir = HANDS_JOINTS_DIR if hands else JOINTS_DIR
        mean_file, std_file = (HANDS_MEAN_FILE, HANDS_STD_FILE) if hands else ("Mean.npy", "Std.npy")
        if not self.root.is_dir():
            raise ParameterError(f"converted folder {self.root} does not exist or is not a folder")
        missing = [
            name
            for name in (self.features_dir, mean_file, std_file)
            if not (self.root / name).exists()
        ]
        if missing:
            raise ParameterError(
                f"{self.root} is not a converted folder (HumanML3D layout): missing "
                f"{', '.join(missing)}; expected new_joint_vecs/, Mean.npy, Std.npy and split lists "
                "(train.txt, ...), as written by 'motionkit convert'"
            )
        if not self.available_splits():
            raise ParameterError(
                f"{self.root} has no split list: expected at least one of train.txt, val.txt, "
                "test.txt, all.txt (bare ids, one per line)"
            )
        mean = _read(self.root / mean_file, load_npy)
        std = _read(self.root / std_file, load_npy)
        try:
            self.mean, self.std = _valid_stats(mean, std)
        except ParameterError as error:
            raise ParameterError(f"{self.root}: {mean_file}/{std_file}: {error}") from None
        #: Channels per frame, from the statistics: 263 (HumanML3D), 251 (KIT-ML) or 623 (body + hands).
        self.dim = int(self.mean.shape[0])
        self.skeleton = spec_for_dim(self.dim)
        manifest_path = self.root / "manifest.json"
        self.manifest = {}
        if os.path.lexists(manifest_path):
            self.manifest = _read(manifest_path, read_json_file)
            if not isinstance(self.manifest, dict):
                raise ParameterError(f"{manifest_path}: expected a JSON object, got {type(self.manifest).__name__}")
        self.fps = valid_fps(fps)
        manifest_fps = _manifest_fps(self.manifest, manifest_path)
        if manifest_fps is not None and abs(manifest_fps - self.fps) > 1e-6:
            raise ParameterError(
                f"{manifest_path} says fps={manifest_fps}, but the reader was opened with fps={self.fps}"
            )

    def __repr__(self) -> str:
        return f"ConvertedFolder({str(self.root)!r}, splits={self.available_splits()})"

    # -- lists -------------------------------------------------------------
    def available_splits(self) -> list[str]:
        """Names of the split lists present (``train``, ``val``, ``test``, ``all``, ...)."""
        return sorted(
            path.stem
            for path in self.root.glob("*.txt")
            if path.is_file()
        )

    def split_ids(self, split: str) -> list[str]:
        """Clip ids of a split list (``{split}.txt``), in file order.

        Parameters
        ----------
        split : str
            ``"train"``, ``"val"``, ``"test"``, ``"all"``, ``"train_val"``...

        Returns
        -------
        list of str
            Bare ids; blank lines are ignored, duplicates are refused.
        """
        path = self.root / f"{split}.txt"
        if not os.path.lexists(path):
            raise ParameterError(
                f"split list {path} not found; available splits: {self.available_splits()}"
            )
        ids = [line.strip() for line in _read(path, read_text_file).splitlines() if line.strip()]
        for clip_id in ids:
            if "/" in clip_id or clip_id.endswith(".npy"):
                raise ParameterError(
                    f"{path}: ids must be bare names without folder or extension, got {clip_id!r}"
                )
        if len(set(ids)) != len(ids):
            seen, duplicate = set(), None
            for clip_id in ids:
                if clip_id in seen:
                    duplicate = clip_id
                    break
                seen.add(clip_id)
            raise ParameterError(f"{path}: id {duplicate!r} is listed more than once")
        if self.missing_clips == "skip":
            ids = self._present(split, ids)
        return ids

    def _present(self, split: str, ids: list[str]) -> list[str]:
        """``ids`` without those whose features file is absent (``missing_clips="skip"``), counted and warned."""
        absent = [clip_id for clip_id in ids if not self.features_path(clip_id).is_file()]
        self.missing[split] = absent
        if absent:
            import warnings

            warnings.warn(f"{len(absent)} of {len(ids)} clips of split list {split}.txt are not in "
                          f"{self.root / self.features_dir} and are skipped (missing_clips='skip'; first: {absent[0]})",
                          stacklevel=3)
        absent_set = set(absent)
        return [clip_id for clip_id in ids if clip_id not in absent_set]

    @property
    def has_texts(self) -> bool:
        """Whether the folder has a ``texts/`` folder."""
        return (self.root / TEXTS_DIR).is_dir()

    @property
    def has_audio(self) -> bool:
        """Whether the folder has an ``audio_features/`` folder."""
        return (self.root / AUDIO_DIR).is_dir()

    # -- paths and shapes ----------------------------------------------------
    def features_path(self, clip_id: str) -> Path:
        return self.root / self.features_dir / f"{clip_id}.npy"

    def joints_path(self, clip_id: str) -> Path:
        return self.root / self.joints_dir / f"{clip_id}.npy"

    def audio_path(self, clip_id: str) -> Path:
        return self.root / AUDIO_DIR / f"{clip_id}.npy"

    def text_path(self, clip_id: str) -> Path:
        return self.root / TEXTS_DIR / f"{clip_id}.txt"

    def features_shape(self, clip_id: str) -> tuple[int, ...]:
        """Shape of ``new_joint_vecs/{id}.npy`` (header only), checked to be (T, 263) (``(T, dim)``)."""
        path = self.features_path(clip_id)
        if not os.path.lexists(path):
            raise ParameterError(
                f"features of clip {clip_id!r} not found: {path} (a split list names a clip that is not in the "
                "folder; ConvertedFolder(..., missing_clips='skip') skips such clips and reports how many)")
        shape, dtype = npy_header(path)
        if len(shape) != 2 or shape[1] != self.dim or shape[0] < 1:
            raise ParameterError(f"{path} must have shape (T, {self.dim}), got {shape}")
        if not np.issubdtype(dtype, np.floating):
            raise ParameterError(f"{path} must hold floating-point numbers, got dtype {dtype}")
        return shape

    def audio_shape(self, clip_id: str) -> tuple[int, ...]:
        """Shape of ``audio_features/{id}.npy`` (header only), checked to be (T, A)."""
        path = self.audio_path(clip_id)
        if not os.path.lexists(path):
            raise ParameterError(f"audio features of clip {clip_id!r} not found: {path}")
        shape, dtype = npy_header(path)
        if len(shape) != 2 or shape[0] < 1 or shape[1] < 1:
            raise ParameterError(f"{path} must have shape (T, A), one row per feature frame; got {shape}")
        if not np.issubdtype(dtype, np.floating):
            raise ParameterError(f"{path} must hold floating-point numbers, got dtype {dtype}")
        return shape

    # -- loaders -------------------------------------------------------------
    def load_features(self, clip_id: str) -> np.ndarray:
        """Raw (un-normalised) features of a clip, shape (T, 263), float32."""
        self.features_shape(clip_id)
        features = _read(self.features_path(clip_id), load_npy).astype(np.float32, copy=False)
        valid_finite(features, str(self.features_path(clip_id)))
        return features

    def load_joints(self, clip_id: str) -> np.ndarray:
        """Joint positions of a clip, shape (T, 22, 3), metres, float32 (KIT-ML: (T, 21, 3) mm; hands: 52)."""
        path = self.joints_path(clip_id)
        if not os.path.lexists(path):
            raise ParameterError(f"joints of clip {clip_id!r} not found: {path}")
        joints = _read(path, load_npy)  # header checked before the data is read
        n_joints = self.skeleton.n_joints
        if joints.ndim != 3 or joints.shape[1:] != (n_joints, 3) or joints.shape[0] < 1:
            raise ParameterError(f"{path} must have shape (T, {n_joints}, 3), got {joints.shape}")
        valid_finite(joints, str(path))
        return joints.astype(np.float32, copy=False)

    def load_audio(self, clip_id: str) -> np.ndarray:
        """Audio-feature rows of a clip, shape (T, A), float32, one row per feature frame."""
        self.audio_shape(clip_id)
        audio = _read(self.audio_path(clip_id), load_npy).astype(np.float32, copy=False)
        valid_finite(audio, str(self.audio_path(clip_id)))
        return audio

    def load_captions(self, clip_id: str) -> list[Caption]:
        """Captions of a clip (``texts/{id}.txt``); raises when the file is missing."""
        path = self.text_path(clip_id)
        if not os.path.lexists(path):
            raise ParameterError(f"captions of clip {clip_id!r} not found: {path}")
        return _read(path, read_captions)
