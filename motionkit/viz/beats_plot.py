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

from ..evaluation.dance import beats_of_music, find_music
from ..exceptions import ParameterError
from ..evaluation.dance_protocol import BAS_SIGMA_FRAMES, METRIC_FPS, PROTOCOLS, Protocol, protocol_beats
from ..features.beats import kinematic_speed
from ..features.bounds import valid_motion
from ..metrics.bas import beat_align_score, beat_alignment_pairs
from ..util import valid_choice

__all__ = ["BeatAlignment", "beat_alignment", "beats_of_music_file", "find_music", "speed_curve", "plot_beats"]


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
    return kinematic_speed(valid_motion(joints_60fps, min_frames=2), variant=variant)


def beat_alignment(joints_60fps, music_beats_60fps, *, protocol: Protocol = "bailando") -> BeatAlignment:
    """The BAS of one 60-FPS clip as ``motionkit eval --protocol`` computes it, with its parts.

    The beats kept are :func:`motionkit.evaluation.dance_protocol.protocol_beats`'s
    (``"bailando"`` / ``"edge"``: every music beat before frame ``T - 1`` to its
    nearest kinematic beat; ``"fact"``: every kinematic beat from frame 120 to its
    nearest music beat in ``[120, T)``).
    """
    from ..util import valid_finite, valid_numeric

    valid_choice(protocol, PROTOCOLS, name="protocol")
    joints = valid_motion(joints_60fps, min_frames=2)
    beats = valid_numeric(music_beats_60fps, name="music beats").astype(np.float64)
    if beats.ndim != 1:
        raise ParameterError(f"music beats must be a 1-d array of 60-FPS frames, got shape {beats.shape}")
    valid_finite(beats, "music beats")
    music, motion, variant = protocol_beats(joints, beats, protocol)
    queries, nearest, scores = beat_alignment_pairs(music, motion, sigma=BAS_SIGMA_FRAMES, variant=variant)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # no music beats: NaN, shown as such
        bas = beat_align_score(music, motion, sigma=BAS_SIGMA_FRAMES, variant=variant)
    return BeatAlignment(protocol, variant, speed_curve(joints, variant), motion, music, queries, nearest, scores, bas)


def beats_of_music_file(path, *, protocol: Protocol = "bailando", clip_id: str = "") -> np.ndarray:
    """Music beats (60-FPS frames) of a file, read as ``motionkit eval`` reads it
    (:func:`motionkit.evaluation.dance.beats_of_music`)."""
    return beats_of_music(path, protocol, clip_id or Path(path).stem)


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
