"""Reading an audio file by name, bounded: the one reader behind librosa for every command.

librosa (soundfile, audioread) opens the file itself, so the checks of
:mod:`motionkit.io` happen first: only a regular file of at most
``MOTIONKIT_MAX_INPUT_BYTES`` is handed over (a FIFO would block the decoder,
``/dev/zero`` feed it forever), and at most
:func:`motionkit.io.max_audio_seconds` seconds are decoded -- a few hundred
kilobytes of FLAC can hold hours of silence, gigabytes once decoded.  A longer
track is refused (from its header when soundfile can read one), never cut
silently.
"""

from __future__ import annotations

import os

import numpy as np

from ..exceptions import MissingDependencyError, ParameterError

__all__ = ["load_audio"]


def _librosa():
    try:
        import librosa
    except ImportError as error:  # pragma: no cover - librosa is a dependency
        raise MissingDependencyError("audio needs librosa (pip install librosa)") from error
    return librosa


def _header_seconds(path) -> float | None:
    """Duration claimed by the file's header, or None when soundfile cannot read one (mp3 via audioread)."""
    try:
        import soundfile

        info = soundfile.info(str(path))
        return info.frames / info.samplerate if info.samplerate > 0 else None
    except Exception:  # not a soundfile format: the bounded decode below still applies
        return None


def load_audio(path, *, sr=None, mono: bool = True) -> tuple[np.ndarray, int]:
    """``librosa.load(path, sr=sr, mono=mono)`` of a checked file, at most the audio limit long.

    Returns
    -------
    signal : np.ndarray, float32
    sr : int
        The sampling rate of ``signal`` (``sr``, or the file's when None).

    Raises
    ------
    motionkit.ParameterError
        Missing file, not a regular file (named: a FIFO, a device, a folder),
        over the byte limit, longer than ``MOTIONKIT_MAX_AUDIO_SECONDS``, or
        not decodable.
    """
    from ..io import check_regular_file, max_audio_seconds

    if not os.path.lexists(path):
        raise ParameterError(f"audio file not found: {path}")
    try:
        check_regular_file(path)
    except OSError as error:
        raise ParameterError(f"{path}: cannot read ({error.strerror or error})") from None
    limit = max_audio_seconds()
    claimed = _header_seconds(path)
    too_long = f"{path}: more than {limit} s of audio (raise the limit with MOTIONKIT_MAX_AUDIO_SECONDS)"
    if claimed is not None and claimed > limit:
        raise ParameterError(too_long)
    try:
        signal, rate = _librosa().load(str(path), sr=sr, mono=mono, duration=limit + 1.0)
    except Exception as error:  # soundfile / audioread raise many types (EOFError too) for a bad file
        raise ParameterError(f"{path}: cannot read audio ({type(error).__name__}: {error})") from None
    if signal.shape[-1] > limit * rate:  # the header lied, or there was none
        raise ParameterError(too_long)
    return signal, int(rate)
