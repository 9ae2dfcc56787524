"""Music / speech features at the motion frame rate (one row per motion feature frame).

The recipe is the librosa "baseline" 35-d feature set of EDGE
(``data/audio_extraction/baseline_features.py``), as MCM copies it at 20 FPS:
the audio is loaded at ``SR = fps * 512`` Hz so that librosa's default hop of
512 samples gives exactly one feature frame per motion frame (row ``k`` is
centred at ``t = k / fps`` s, the time of motion frame ``k``).  Columns:

====== ======================================================================
0      onset-strength envelope (``librosa.onset.onset_strength``)
1:21   20 MFCCs (``librosa.feature.mfcc``, n_fft 2048)
21:33  12 CENS chroma bins (``librosa.feature.chroma_cens``)
33     onset peaks one-hot (``librosa.onset.onset_detect`` on the envelope)
34     beats one-hot (``librosa.beat.beat_track``, ``tightness=100``, tempo
       prior ``start_bpm``: the AIST++ BPM of the music id; for speech and
       unknown music, ``librosa.feature.tempo`` of the same envelope -- the
       reference re-loads the file at 22050 Hz for that, we do not)
====== ======================================================================
"""

from __future__ import annotations

import numpy as np

from ..exceptions import MissingDependencyError, ParameterError
from .constants import HOP_LENGTH

__all__ = ["audio_features", "rows_for_motion", "AUDIO_FEATURE_DIM", "AUDIO_RECIPE", "AUDIO_COLUMNS"]
#: Feature width of :func:`audio_features`.
AUDIO_FEATURE_DIM = 35
#: Version of the recipe, recorded in converter manifests and cache keys.
AUDIO_RECIPE = "edge-baseline-35d/v1"

AUDIO_COLUMNS = {
    "envelope": slice(0, 1),
    "mfcc": slice(1, 21),
    "chroma_cens": slice(21, 33),
    "onset_peaks": slice(33, 34),
    "beats": slice(34, 35),
}


def _librosa():
    try:
        import librosa
    except ImportError as error:  # pragma: no cover - librosa is a dependency
        raise MissingDependencyError("audio features need librosa (pip install librosa)") from error
    return librosa


def audio_features(path, *, fps: float = 20.0, start_bpm: float | None = None) -> np.ndarray:
    """The 35-d librosa feature rows of an audio file at the motion frame rate.

    Parameters
    ----------
    path : str or os.PathLike
        Audio file (any format librosa reads; mixed to mono).
    fps : float
        Motion frame rate; the audio is resampled to ``fps * 512`` Hz.
    start_bpm : float, optional
        Tempo prior of the beat tracker (AIST++: the BPM of the music id).
        ``None`` estimates it with ``librosa.feature.tempo``.

    Returns
    -------
    np.ndarray, shape (n, 35), float32
        Row ``k`` describes the audio around ``t = k / fps`` seconds;
        ``n = 1 + floor(samples / 512)``.
    """
    if not fps > 0:
        raise ParameterError(f"fps must be positive, got {fps!r}")
    from .files import load_audio

    librosa = _librosa()
    sample_rate = int(round(fps * HOP_LENGTH))
    signal, _ = load_audio(path, sr=sample_rate, mono=True)  # a regular file, bounded bytes and seconds
    if signal.size == 0:
        raise ParameterError(f"{path}: the audio file holds no samples")
    envelope = librosa.onset.onset_strength(y=signal, sr=sample_rate, hop_length=HOP_LENGTH)
    mfcc = librosa.feature.mfcc(y=signal, sr=sample_rate, n_mfcc=20, hop_length=HOP_LENGTH).T
    chroma = librosa.feature.chroma_cens(y=signal, sr=sample_rate, hop_length=HOP_LENGTH, n_chroma=12).T
    n_rows = min(len(envelope), len(mfcc), len(chroma))
    peaks = np.zeros(n_rows)
    peak_frames = librosa.onset.onset_detect(onset_envelope=envelope, sr=sample_rate, hop_length=HOP_LENGTH)
    peaks[peak_frames[peak_frames < n_rows]] = 1.0
    if start_bpm is None:
        start_bpm = float(
            np.atleast_1d(librosa.feature.tempo(onset_envelope=envelope, sr=sample_rate, hop_length=HOP_LENGTH))[0]
        )
    _, beat_frames = librosa.beat.beat_track(
        onset_envelope=envelope, sr=sample_rate, hop_length=HOP_LENGTH, start_bpm=float(start_bpm), tightness=100
    )
    beats = np.zeros(n_rows)
    beat_frames = np.asarray(beat_frames, dtype=np.int64)
    beats[beat_frames[beat_frames < n_rows]] = 1.0
    rows = np.concatenate(
        [envelope[:n_rows, None], mfcc[:n_rows], chroma[:n_rows], peaks[:, None], beats[:, None]], axis=1
    )
    return rows.astype(np.float32)


def rows_for_motion(
    track_rows: np.ndarray, n_frames: int, *, fps: float = 20.0, max_pad_seconds: float = 1.0
) -> np.ndarray:
    """The first ``n_frames`` rows of a track's features, for one motion clip.

    A track a few rows short of the motion (rounding of lengths) is padded by
    repeating its last row; a shorter one is an error, not silently padded.

    Parameters
    ----------
    track_rows : np.ndarray, shape (n, 35)
    n_frames : int
        Number of motion feature frames (rows wanted).
    fps : float
        Frame rate of both, for the message and the tolerance.
    max_pad_seconds : float
        Largest deficit that is padded.

    Returns
    -------
    np.ndarray, shape (n_frames, 35), float32
    """
    missing = n_frames - len(track_rows)
    if missing <= 0:
        return np.ascontiguousarray(track_rows[:n_frames])
    if missing > max_pad_seconds * fps or len(track_rows) == 0:
        raise ParameterError(
            f"the audio ({len(track_rows) / fps:.2f} s) is shorter than the motion ({n_frames / fps:.2f} s)"
        )
    pad = np.repeat(track_rows[-1:], missing, axis=0)
    return np.concatenate([track_rows, pad], axis=0)
