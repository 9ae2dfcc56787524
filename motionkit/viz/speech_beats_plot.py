"""The picture behind one clip's co-speech BC: speech onsets against the motion beats of each joint.

:func:`plot_speech_beats` draws what :func:`motionkit.evaluation.speech.evaluate_speech`
(``details=True``) keeps per clip (``result["details"][clip]``): the onsets of the
scored speech (dashed lines) and, one row per scored joint, its motion beats
(triangles), in seconds of the clip (the 2 s the protocol leaves out at the
start are added back).  Each onset is joined to its nearest beat on every
joint's row -- the distance whose Gaussian (sigma 0.3 s) BC averages.
"""

from __future__ import annotations

import numpy as np

from ..skeleton import SMPL_JOINT_NAMES

__all__ = ["plot_speech_beats"]


def _joint_name(joint: int) -> str:
    return SMPL_JOINT_NAMES[joint] if joint < 22 else f"joint {joint}"


def plot_speech_beats(detail: dict, *, title: str = "", fps: float = 30.0, width: float = 11.0):
    """A figure of one clip's onsets and per-joint motion beats (``detail``: see the module docstring).

    Artists carry gids (``"onsets"``, ``"motion_beats"``, ``"nearest"``) with x data
    in seconds.  Returns a :class:`matplotlib.figure.Figure` (Agg canvas attached).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    offset = detail["start"] / fps
    onsets = np.asarray(detail["onsets"], dtype=np.float64) + offset
    joints = list(detail["joints"])
    figure = Figure(figsize=(width, 1.5 + 0.28 * len(joints)), dpi=100)
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    lines = ax.vlines(onsets, -0.6, len(joints) - 0.4, colors="#1f77b4", linestyles="dashed", lw=0.8,
                      label=f"speech onsets ({onsets.size})")
    lines.set_gid("onsets")
    segments, xs, ys = [], [], []
    for row, beats in enumerate(detail["motion_beats"]):
        times = np.asarray(beats, dtype=np.float64) / fps + offset
        xs += times.tolist()
        ys += [row] * times.size
        if times.size and onsets.size:
            nearest = times[np.abs(onsets[:, None] - times[None, :]).argmin(axis=1)]
            segments += [[(onset, row), (beat, row)] for onset, beat in zip(onsets, nearest)]
    ax.add_collection(LineCollection(segments, colors="#2ca02c", lw=2.0, alpha=0.6, gid="nearest"))
    ax.plot(xs, ys, ls="none", marker="v", ms=6, color="#d62728", gid="motion_beats",
            label=f"motion beats ({len(xs)})")
    ax.set_yticks(range(len(joints)), [_joint_name(joint) for joint in joints], fontsize=8)
    ax.set_ylim(-0.8, len(joints) - 0.2)
    ax.set_xlim(offset - 0.1, offset + detail["scored"] / fps + 0.1)
    ax.set_xlabel("time in the clip (s); green: each onset to the joint's nearest motion beat")
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncol=2, frameon=False, borderaxespad=0.2)
    head = f"{title} — " if title else ""
    figure.suptitle(f"{head}BC {detail['bc']:.4f} (speech onset → nearest motion beat, σ = 0.3 s, "
                    f"{len(joints)} joints)", fontsize=10, x=0.01, y=1 - 0.08 / figure.get_figheight(), ha="left",
                    va="top")
    figure.subplots_adjust(left=0.14, right=0.99, top=1 - 0.7 / figure.get_figheight(),
                           bottom=0.55 / figure.get_figheight())
    return figure
