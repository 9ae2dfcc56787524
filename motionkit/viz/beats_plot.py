"""``motionkit plot beats``: what the beat alignment score of one dance is made of.

:func:`beat_alignment` prepares a clip exactly as the dance evaluation does for
``protocol`` (``motionkit.evaluation.dance``: which beats are kept, which BAS
variant) and keeps every intermediate quantity: the 60-FPS speed curve whose
minima are the kinematic beats (:func:`motionkit.features.kinematic_beats`), the
music beats, and the matched pairs with their Gaussian scores
(:func:`motionkit.metrics.bas.beat_alignment_pairs`, whose mean is
:func:`motionkit.metrics.beat_align_score`).  :func:`plot_beats` draws them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from ..features.beats import aist_music_tempo, kinematic_beats, music_beats
from ..metrics.bas import beat_align_score, beat_alignment_pairs

__all__ = ["BeatAlignment", "beat_alignment", "beats_of_music_file", "find_music", "speed_curve", "plot_beats"]

Protocol = Literal["bailando", "fact", "edge"]
METRIC_FPS = 60.0
FACT_SEED_FRAMES = 120  # FACT scores frames 120 onwards (after its 2-s seed motion)
SIGMA_FRAMES = 3.0


@dataclass(frozen=True)
class BeatAlignment:
    """Every quantity behind one clip's BAS (frames at 60 FPS)."""

    protocol: str
    variant: str
    speed: np.ndarray  # the curve whose minima are the kinematic beats
    motion_beats: np.ndarray  # kept for the score
    music_beats: np.ndarray  # kept for the score
    queries: np.ndarray  # the averaged beats
    nearest: np.ndarray  # nearest beat of the other set
    scores: np.ndarray  # Gaussian score of each query
    bas: float


def speed_curve(joints_60fps, variant: str = "bailando") -> np.ndarray:
    """The speed curve of :func:`motionkit.features.kinematic_beats` (its minima are the beats).

    ``"bailando"``: mean joint speed between frames, Gaussian-smoothed (sigma 5),
    length ``T - 1``; ``"fact"``: summed joint speed with ``e[0] = 0``, length ``T``.
    """
    positions = np.asarray(joints_60fps)
    if variant == "bailando":
        from scipy.ndimage import gaussian_filter

        speed = np.mean(np.sqrt(np.sum((positions[1:] - positions[:-1]) ** 2, axis=2)), axis=1)
        return gaussian_filter(speed, 5.0)
    velocity = np.zeros_like(positions, dtype=np.float32)
    velocity[1:] = positions[1:] - positions[:-1]
    return np.sum(np.linalg.norm(velocity, axis=2), axis=1)


def beat_alignment(joints_60fps, music_beats_60fps, *, protocol: Protocol = "bailando") -> BeatAlignment:
    """The BAS of one 60-FPS clip as ``motionkit eval --protocol`` computes it, with its parts.

    ``"bailando"`` / ``"edge"``: Bailando BAS (every music beat before frame
    ``T - 1`` to its nearest kinematic beat); ``"fact"``: FACT BAS (every
    kinematic beat from frame 120 to its nearest music beat in ``[120, T)``).
    """
    if protocol not in ("bailando", "fact", "edge"):
        raise ParameterError(f"protocol must be 'bailando', 'fact' or 'edge', got {protocol!r}")
    joints = np.asarray(joints_60fps)
    beats = np.asarray(music_beats_60fps, dtype=np.float64)
    variant = "fact" if protocol == "fact" else "bailando"
    motion = kinematic_beats(joints, variant=variant)
    if variant == "fact":
        music = beats[(beats >= FACT_SEED_FRAMES) & (beats < joints.shape[0])]
        motion = motion[motion >= FACT_SEED_FRAMES]
    else:
        music = beats[beats < joints.shape[0] - 1]
    queries, nearest, scores = beat_alignment_pairs(music, motion, sigma=SIGMA_FRAMES, variant=variant)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # no music beats: NaN, shown as such
        bas = beat_align_score(music, motion, sigma=SIGMA_FRAMES, variant=variant)
    return BeatAlignment(protocol, variant, speed_curve(joints, variant), motion, music, queries, nearest, scores, bas)


def find_music(music, clip_id: str) -> Path:
    """The music of ``clip_id``: ``music`` itself if it is a file; in a folder the first of
    ``{id}.wav|.npy|.txt``, then the AIST++ music id's (5th underscore field of the id),
    the lookup of ``motionkit eval --music``."""
    root = Path(music)
    if root.is_file():
        return root
    fields = clip_id.split("_")
    stems = [clip_id] + ([fields[4]] if len(fields) > 4 else [])
    for stem in stems:
        for suffix in (".wav", ".npy", ".txt"):
            if (root / f"{stem}{suffix}").is_file():
                return root / f"{stem}{suffix}"
    raise ParameterError(f"no music for {clip_id!r} in {root} (looked for {', '.join(stems)} with .wav/.npy/.txt)")


def beats_of_music_file(path, *, protocol: Protocol = "bailando", clip_id: str = "") -> np.ndarray:
    """Music beats (60-FPS frames) of a ``.wav`` (the protocol's librosa recipe; FACT's tempo
    prior from the AIST++ music id in ``clip_id`` or the file name) or a beat file
    (``.npy`` frame indices or one-hot track, ``.txt`` frame indices)."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"music file not found: {path}")
    if path.suffix in (".npy", ".txt"):
        try:
            beats = np.loadtxt(path, ndmin=1) if path.suffix == ".txt" else np.load(path, allow_pickle=False)
        except (OSError, ValueError) as error:
            raise ParameterError(f"{path}: not a readable beat file ({error})") from None
        return np.flatnonzero(beats).astype(np.float64) if beats.dtype == bool else beats.astype(np.float64)
    import librosa

    try:
        audio, sr = librosa.load(path, sr=None, mono=True)
    except Exception as error:  # librosa / soundfile raise many types for a bad file
        raise ParameterError(f"{path}: cannot read audio ({error})") from None
    if protocol != "fact":
        return music_beats(audio, sr=sr, fps=METRIC_FPS, variant="bailando").astype(np.float64)
    start_bpm = None
    for name in (clip_id, path.stem):
        try:
            start_bpm = aist_music_tempo(name)
            break
        except ParameterError:
            continue
    return music_beats(audio, sr=sr, fps=METRIC_FPS, variant="fact", start_bpm=start_bpm).astype(np.float64)


def plot_beats(alignment: BeatAlignment, *, title: str = "", width: float = 11.0):
    """A two-row figure: the speed curve with kinematic beats (triangles) and music
    beats (dashed lines); below, each matched pair as a segment from the averaged
    beat to its nearest beat at the height of its Gaussian score.

    Artists carry gids (``"speed"``, ``"motion_beats"``, ``"music_beats"``,
    ``"pairs"``, ``"scores"``) with x data in seconds.  Returns a
    :class:`matplotlib.figure.Figure` (Agg canvas attached).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    a = alignment
    figure = Figure(figsize=(width, 4.2), dpi=100)
    FigureCanvasAgg(figure)
    top, bottom = figure.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1]})
    seconds = np.arange(a.speed.shape[0]) / METRIC_FPS
    top.plot(seconds, a.speed, color="#444444", lw=1.0, gid="speed")
    beat_index = a.motion_beats.astype(np.int64)
    top.plot(beat_index / METRIC_FPS, a.speed[beat_index], ls="none", marker="v", ms=6, color="#d62728",
             gid="motion_beats", label=f"kinematic beats ({beat_index.size})")
    music = top.vlines(a.music_beats / METRIC_FPS, 0, 1, transform=top.get_xaxis_transform(), colors="#1f77b4",
                       linestyles="dashed", lw=0.8, label=f"music beats ({a.music_beats.size})")
    music.set_gid("music_beats")
    top.set_ylabel("speed (m/frame)")
    top.legend(loc="upper right", fontsize=8, ncol=2)
    _draw_pairs(bottom, a)
    bottom.set_xlabel("time (s, 60 FPS frames / 60)")
    direction = "music → nearest motion beat" if a.variant == "bailando" else "motion → nearest music beat"
    head = f"{title} — " if title else ""
    figure.suptitle(f"{head}BAS {a.bas:.4f}\n{a.protocol} protocol, {a.variant} BAS: {direction}, σ = 3 frames",
                    fontsize=10)
    figure.subplots_adjust(left=0.08, right=0.99, top=0.86, bottom=0.12, hspace=0.08)
    return figure


def _draw_pairs(ax, a: BeatAlignment) -> None:
    from matplotlib.collections import LineCollection

    segments = np.stack([np.column_stack([a.queries, a.scores]), np.column_stack([a.nearest, a.scores])], axis=1)
    pairs = LineCollection(segments / np.array([METRIC_FPS, 1.0]), colors="#2ca02c", lw=2.0, gid="pairs")
    ax.add_collection(pairs)
    ax.plot(a.queries / METRIC_FPS, a.scores, ls="none", marker="o", ms=4, color="#2ca02c", gid="scores")
    ax.set_ylim(-0.05, 1.1)
    ax.set_ylabel("Gaussian\nscore", fontsize=8)
