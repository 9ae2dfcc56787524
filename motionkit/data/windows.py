"""Random training windows of a converted folder, as padded numpy batches.

One item is one clip: a caption is drawn at random among its captions, a
window of at most ``max_frames`` frames is drawn inside the span that caption
describes, and the same frame indices are taken from the features and from the
audio-feature rows.  Randomness comes only from the ``numpy.random.Generator``
passed to each call, so a seed fixes every batch.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_int
from .captions import Caption
from .folder import ConvertedFolder
from .normalization import training_std


class _FieldsAsMapping(Mapping):
    """Read a dataclass's fields as ``obj["name"]`` too (the reader's results were dicts before)."""

    def __getitem__(self, key):
        if key not in self._names():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    def _names(self) -> tuple:
        return tuple(f.name for f in fields(self))


@dataclass(frozen=True, eq=False)
class Window(_FieldsAsMapping):
    """One random window of a clip (:meth:`MotionWindows.item`).

    Attributes
    ----------
    motion : np.ndarray, shape (max_frames, 263), float32
        Normalised features, zero-padded after ``length`` frames.
    mask : np.ndarray, shape (max_frames,), bool
        True on the ``length`` valid frames.
    length, start : np.int64
        Valid frames and the window's first frame in the clip.
    audio : np.ndarray, shape (max_frames, A), float32, or None
    caption : str
    tokens : list of str
    id : str
    """

    motion: np.ndarray
    mask: np.ndarray
    length: np.int64
    start: np.int64
    audio: np.ndarray | None
    caption: str
    tokens: list
    id: str


@dataclass(frozen=True, eq=False)
class WindowBatch(_FieldsAsMapping):
    """A padded batch of windows (:meth:`MotionWindows.batch`): the fields of :class:`Window`, stacked.

    ``motion`` (B, max_frames, 263), ``mask`` (B, max_frames), ``length`` /
    ``start`` (B,) int64, ``audio`` (B, max_frames, A) or None, and lists of
    ``caption``, ``tokens`` and ``id``.
    """

    motion: np.ndarray
    mask: np.ndarray
    length: np.ndarray
    start: np.ndarray
    audio: np.ndarray | None
    caption: list
    tokens: list
    id: list


@dataclass(frozen=True)
class _Clip:
    clip_id: str
    n_frames: int
    captions: tuple  # of (Caption, begin, end), spans long enough to be used


def _valid_generator(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(
            "rng must be a numpy.random.Generator (e.g. numpy.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    return rng


def audio_mean_std(folder: ConvertedFolder, ids) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension mean and std of the audio-feature rows of some clips.

    Parameters
    ----------
    folder : ConvertedFolder
    ids : sequence of str
        Clips to pool (normally the training split).

    Returns
    -------
    mean, std : np.ndarray, shape (A,), float32
        Over all frames of all clips; std is floored at 1e-6 so that constant
        dimensions (e.g. an all-zero beat column) normalise to 0, not inf.
    """
    ids = list(ids)
    if not ids:
        raise ParameterError("audio_mean_std needs at least one clip id")
    total = None
    total_sq = None
    count = 0
    for clip_id in ids:
        audio = folder.load_audio(clip_id).astype(np.float64)
        if total is None:
            total = np.zeros(audio.shape[1])
            total_sq = np.zeros(audio.shape[1])
        elif audio.shape[1] != total.shape[0]:
            raise ParameterError(
                f"audio features of {clip_id!r} have {audio.shape[1]} dims, earlier clips {total.shape[0]}"
            )
        total += audio.sum(axis=0)
        total_sq += np.square(audio).sum(axis=0)
        count += audio.shape[0]
    mean = total / count
    var = np.maximum(total_sq / count - np.square(mean), 0.0)
    return mean.astype(np.float32), np.maximum(np.sqrt(var), 1e-6).astype(np.float32)


class MotionWindows:
    """Random fixed-size windows of one split of a converted folder.

    Parameters
    ----------
    folder : ConvertedFolder or str or pathlib.Path
        The converted folder (opened when a path is given).
    split : str, keyword-only
        Split list to read (``"train"``, ``"val"``, ``"test"``, ``"all"``...).
    max_frames : int, keyword-only
        Window length cap and padded length of every batch (196 in HumanML3D
        training).
    min_frames : int, keyword-only
        Clips (or caption spans) shorter than this are left out and listed in
        :attr:`skipped` (MCM training skips HumanML3D items under 24 frames).
    unit_length : int, keyword-only
        Window lengths are rounded down to a multiple of this (text-to-motion
        uses 4); 1 keeps every length.
    feat_bias : float, keyword-only
        Divide the std of the root ``[0:4]`` and foot-contact ``[259:263]``
        channels by this before normalising (:func:`training_std`); 1 is plain
        ``Mean.npy``/``Std.npy`` normalisation.
    normalize : bool, keyword-only
        Return z-normalised features (default) or raw ones.
    audio : bool or None, keyword-only
        Return aligned audio-feature rows.  ``None`` (default) means "when the
        folder has ``audio_features/``".  ``True`` requires them for every clip.
    audio_stats : tuple of (mean, std) arrays, optional, keyword-only
        When given, audio rows are returned as ``(audio - mean) / std``
        (see :func:`audio_mean_std`).
    max_audio_mismatch : int, keyword-only
        Largest accepted difference, in frames, between the feature and audio
        row counts of a clip; both are cut to the shorter one.  Larger
        differences raise.
    allow_missing_text : bool, keyword-only
        Give clips without ``texts/{id}.txt`` a single empty caption instead of
        raising (AIST++-style folders without captions).

    Attributes
    ----------
    folder : ConvertedFolder
    ids : list of str
        Clips that can be drawn, in split-file order.
    lengths : np.ndarray, shape (N,), int64
        Usable frame count of each clip (features and audio agreed).
    skipped : dict
        ``{id: reason}`` for the clips of the split that were left out.
    mean, std : np.ndarray, shape (263,), float32
        The statistics the features are normalised with (``std`` includes
        ``feat_bias``).  De-normalise model output with these.
    audio_dim : int or None
        Width A of the audio rows, or None without audio.

    Notes
    -----
    A batch (:meth:`batch`) is a dict of numpy arrays and lists:

    ``"motion"`` (B, max_frames, 263) float32
        Normalised (or raw) features, zero after ``length``.
    ``"mask"`` (B, max_frames) bool
        True on valid frames.
    ``"length"`` (B,) int64
        Valid frames per item.
    ``"start"`` (B,) int64
        First frame of the window in its clip.
    ``"audio"`` (B, max_frames, A) float32 or None
        Audio rows of the same frames, zero after ``length``.
    ``"caption"``, ``"tokens"``, ``"id"`` : lists of length B
        Caption text, its ``word/POS`` tokens, and the clip id.
    """

    def __init__(
        self,
        folder,
        *,
        split: str = "train",
        max_frames: int = 196,
        min_frames: int = 24,
        unit_length: int = 1,
        feat_bias: float = 1.0,
        normalize: bool = True,
        audio=None,
        audio_stats=None,
        max_audio_mismatch: int = 2,
        allow_missing_text: bool = False,
    ):
        self.folder = folder if isinstance(folder, ConvertedFolder) else ConvertedFolder(folder)
        for name, value, low in (
            ("max_frames", max_frames, 1),
            ("min_frames", min_frames, 1),
            ("unit_length", unit_length, 1),
            ("max_audio_mismatch", max_audio_mismatch, 0),
        ):
            valid_int(value, name=name, minimum=low)
        if min_frames > max_frames:
            raise ParameterError(f"min_frames ({min_frames}) must not exceed max_frames ({max_frames})")
        if unit_length > min_frames:
            raise ParameterError(f"unit_length ({unit_length}) must not exceed min_frames ({min_frames})")
        self.split = split
        self.max_frames = int(max_frames)
        self.min_frames = int(min_frames)
        self.unit_length = int(unit_length)
        self.normalize = bool(normalize)
        self.mean = self.folder.mean.copy()
        self.std = training_std(self.folder.std, feat_bias=feat_bias)
        self.feat_bias = float(feat_bias)
        self.allow_missing_text = bool(allow_missing_text)
        self.with_audio = self._audio_option(audio)
        self.audio_stats = self._checked_audio_stats(audio_stats)
        self.skipped: dict[str, str] = {}
        clips, audio_dim = self._scan_clips(split, max_audio_mismatch)
        if self.audio_stats is not None and audio_dim is not None and self.audio_stats[0].shape[0] != audio_dim:
            raise ParameterError(
                f"audio_stats have {self.audio_stats[0].shape[0]} dims, the audio features {audio_dim}"
            )
        if not clips:
            raise ParameterError(
                f"split {split!r} of {self.folder.root} has no clip with at least min_frames="
                f"{self.min_frames} frames ({len(self.skipped)} skipped)"
            )
        self._clips = clips
        self.ids = [clip.clip_id for clip in clips]
        self.lengths = np.array([clip.n_frames for clip in clips], dtype=np.int64)
        self.audio_dim = audio_dim if self.with_audio else None

    def _audio_option(self, audio) -> bool:
        if audio is None:
            return self.folder.has_audio
        if audio and not self.folder.has_audio:
            raise ParameterError(f"audio=True but {self.folder.root} has no audio_features/ folder")
        return bool(audio)

    def _checked_audio_stats(self, audio_stats):
        if audio_stats is None:
            return None
        if not self.with_audio:
            raise ParameterError("audio_stats were given but audio is off")
        audio_mean, audio_std = (np.asarray(a, dtype=np.float32) for a in audio_stats)
        if audio_mean.ndim != 1 or audio_mean.shape != audio_std.shape or np.any(audio_std <= 0):
            raise ParameterError(
                "audio_stats must be (mean, std), two (A,) arrays with std > 0, got shapes "
                f"{audio_mean.shape} and {audio_std.shape}"
            )
        return audio_mean, audio_std

    def _audio_frames(self, clip_id: str, n_frames: int, audio_dim, max_audio_mismatch: int):
        """Frames usable with the clip's audio rows, and the audio width (checked against earlier clips)."""
        audio_frames, width = self.folder.audio_shape(clip_id)
        if audio_dim is not None and width != audio_dim:
            raise ParameterError(
                f"{self.folder.audio_path(clip_id)} has {width} audio dims, earlier clips {audio_dim}"
            )
        if abs(audio_frames - n_frames) > max_audio_mismatch:
            raise ParameterError(
                f"clip {clip_id!r}: {n_frames} feature frames but {audio_frames} audio rows "
                f"(more than max_audio_mismatch={max_audio_mismatch} apart); the audio rows "
                "must be one per feature frame at the same FPS"
            )
        return min(n_frames, audio_frames), width

    def _scan_clips(self, split: str, max_audio_mismatch: int):
        """The clips of ``split`` with at least one caption span of ``min_frames``; the others in ``skipped``."""
        clips, audio_dim = [], None
        ids = self.folder.split_ids(split)
        for clip_id in self.folder.missing.get(split, []):
            self.skipped[clip_id] = "not in the folder (missing_clips='skip')"
        for clip_id in ids:
            n_frames = self.folder.features_shape(clip_id)[0]
            if self.with_audio:
                n_frames, audio_dim = self._audio_frames(clip_id, n_frames, audio_dim, max_audio_mismatch)
            captions = self._captions(clip_id)
            usable = []
            for caption in captions:
                begin, end = caption.frame_span(n_frames, fps=self.folder.fps)
                if end - begin >= self.min_frames:
                    usable.append((caption, begin, end))
            if not usable:
                self.skipped[clip_id] = (
                    f"shorter than min_frames={self.min_frames} ({n_frames} frames"
                    + (", caption spans included)" if len(captions) > 1 or not captions[0].whole_clip else ")")
                )
                continue
            clips.append(_Clip(clip_id, n_frames, tuple(usable)))
        return clips, audio_dim

    def _captions(self, clip_id: str) -> list[Caption]:
        if self.folder.text_path(clip_id).is_file():
            captions = self.folder.load_captions(clip_id)
            if not captions:
                if not self.allow_missing_text:
                    raise ParameterError(f"{self.folder.text_path(clip_id)} holds no caption line")
                captions = [Caption("")]
            return captions
        if not self.allow_missing_text:
            raise ParameterError(
                f"captions of clip {clip_id!r} not found: {self.folder.text_path(clip_id)} "
                "(pass allow_missing_text=True to use an empty caption)"
            )
        return [Caption("")]

    def __len__(self) -> int:
        return len(self._clips)

    def __repr__(self) -> str:
        return (
            f"MotionWindows({str(self.folder.root)!r}, split={self.split!r}, clips={len(self)}, "
            f"max_frames={self.max_frames}, audio_dim={self.audio_dim})"
        )

    def item(self, index: int, rng: np.random.Generator) -> Window:
        """One random window of clip ``index``; same keys as :meth:`batch`, without the batch axis."""
        rng = _valid_generator(rng)
        if not 0 <= int(index) < len(self._clips):
            raise ParameterError(f"index must be in [0, {len(self._clips)}), got {index}")
        clip = self._clips[int(index)]
        caption, begin, end = clip.captions[int(rng.integers(len(clip.captions)))]
        length = min(end - begin, self.max_frames)
        length -= length % self.unit_length
        start = begin + int(rng.integers(end - begin - length + 1))

        features = np.load(self.folder.features_path(clip.clip_id), mmap_mode="r", allow_pickle=False)
        window = np.asarray(features[start : start + length], dtype=np.float32)
        if not np.all(np.isfinite(window)):
            raise ParameterError(f"{self.folder.features_path(clip.clip_id)} has NaN or inf values")
        if self.normalize:
            window = (window - self.mean) / self.std
        motion = np.zeros((self.max_frames, self.folder.dim), dtype=np.float32)
        motion[:length] = window
        mask = np.zeros(self.max_frames, dtype=bool)
        mask[:length] = True

        audio = None
        if self.with_audio:
            rows = np.load(self.folder.audio_path(clip.clip_id), mmap_mode="r", allow_pickle=False)
            audio_window = np.asarray(rows[start : start + length], dtype=np.float32)
            if not np.all(np.isfinite(audio_window)):
                raise ParameterError(f"{self.folder.audio_path(clip.clip_id)} has NaN or inf values")
            if self.audio_stats is not None:
                audio_window = (audio_window - self.audio_stats[0]) / self.audio_stats[1]
            audio = np.zeros((self.max_frames, self.audio_dim), dtype=np.float32)
            audio[:length] = audio_window
        return Window(motion=motion, mask=mask, length=np.int64(length), start=np.int64(start), audio=audio,
                      caption=caption.text, tokens=list(caption.tokens), id=clip.clip_id)

    def batch(self, indices, rng: np.random.Generator) -> WindowBatch:
        """Stack random windows of the clips ``indices`` into one padded batch.

        Parameters
        ----------
        indices : sequence of int
            Clip indices (into :attr:`ids`); repeats allowed.
        rng : numpy.random.Generator
            Source of every random choice (caption, window start).

        Returns
        -------
        WindowBatch
            See the class notes (fields also readable as ``batch["motion"]``).
        """
        rng = _valid_generator(rng)
        items = [self.item(int(index), rng) for index in np.asarray(indices).reshape(-1)]
        if not items:
            raise ParameterError("a batch needs at least one index")
        return WindowBatch(
            motion=np.stack([item.motion for item in items]),
            mask=np.stack([item.mask for item in items]),
            length=np.array([item.length for item in items], dtype=np.int64),
            start=np.array([item.start for item in items], dtype=np.int64),
            audio=np.stack([item.audio for item in items]) if self.with_audio else None,
            caption=[item.caption for item in items],
            tokens=[item.tokens for item in items],
            id=[item.id for item in items],
        )

    def random_batch(self, batch_size: int, rng: np.random.Generator) -> WindowBatch:
        """A batch of ``batch_size`` clips drawn uniformly with replacement."""
        rng = _valid_generator(rng)
        batch_size = valid_int(batch_size, name="batch_size")
        return self.batch(rng.integers(len(self._clips), size=int(batch_size)), rng)

    def epoch(self, batch_size: int, rng: np.random.Generator, *, shuffle: bool = True, drop_last: bool = False):
        """Iterate over every clip once, in batches.

        Parameters
        ----------
        batch_size : int
        rng : numpy.random.Generator
            Shuffles the order (when ``shuffle``) and draws the windows.
        shuffle : bool, keyword-only
        drop_last : bool, keyword-only
            Leave out the last, smaller batch.

        Yields
        ------
        dict
            Batches as returned by :meth:`batch`.
        """
        rng = _valid_generator(rng)
        batch_size = valid_int(batch_size, name="batch_size")
        order = rng.permutation(len(self._clips)) if shuffle else np.arange(len(self._clips))
        for begin in range(0, len(order), int(batch_size)):
            chunk = order[begin : begin + int(batch_size)]
            if drop_last and len(chunk) < batch_size:
                return
            yield self.batch(chunk, rng)
