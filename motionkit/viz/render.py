"""Render motions to ``.mp4`` / ``.gif`` videos or a ``.png`` filmstrip of key frames."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Literal, Optional, Sequence

import numpy as np

from ..exceptions import ParameterError
from .scene import build_scene
from ..io import atomic_output
from .video import frame_writer, mux_audio

__all__ = ["render_motion", "render_filmstrip", "VIDEO_SUFFIXES"]

VIDEO_SUFFIXES = (".mp4", ".gif")
View = Literal["front", "back", "left", "right", "iso", "top"]


def _write_frames(scene, path: Path) -> None:
    width, height = scene.canvas.get_width_height()
    writer = frame_writer(path, (width, height), scene.fps)
    try:
        for frame in range(scene.frames):
            writer.send(scene.rgba(frame))
    finally:
        writer.close()


def render_motion(
    motions,
    path,
    *,
    fps: float = 20.0,
    view: View = "iso",
    columns: Optional[int] = None,
    panel_pixels: int = 480,
    music=None,
    music_offset: float = 0.0,
    ticks: Optional[Sequence[float]] = None,
) -> Path:
    """Render one or several motions side by side (one clock, one camera) to a video.

    Parameters
    ----------
    motions : MotionToDraw or sequence of MotionToDraw
        What to draw (:func:`motionkit.viz.load_motion`, :func:`motion_from_array`).
    path : str or Path
        ``.mp4`` (H.264, yuv420p) or ``.gif``; written atomically.
    fps : float
        Frame rate of the motions and of the video; the video has as many frames
        as the longest motion (shorter ones hold their last pose).
    view : {"front", "back", "left", "right", "iso", "top"}
        Camera preset relative to the first motion's facing on its first frame.
    columns : int, optional
        Panels per row (default: all in one row, at most 4).
    panel_pixels : int
        Side of one square panel (rounded to a multiple of 16).
    music : str or Path, optional
        Audio file (anything ffmpeg reads) muxed into an ``.mp4`` as AAC.
    music_offset : float
        Music time (s) at the first frame (positive skips the start of the music).
    ticks : sequence of float, optional
        Video times (s) of clicks mixed into the music (e.g. kinematic beats).

    Returns
    -------
    Path
        The written file.
    """
    from ..util import valid_fps

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ParameterError(f"{path}: video output must end in {' or '.join(VIDEO_SUFFIXES)}")
    if music is not None and path.suffix.lower() != ".mp4":
        raise ParameterError(f"{path}: music can only be muxed into an .mp4")
    fps = valid_fps(fps)
    if not np.isfinite(music_offset):
        raise ParameterError(f"music_offset must be a finite number of seconds, got {music_offset!r}")
    motions = [motions] if hasattr(motions, "joints") else list(motions)
    scene = build_scene(motions, fps=fps, view=view, columns=columns, panel_pixels=panel_pixels)
    with atomic_output(path) as tmp:
        if music is None:
            _write_frames(scene, tmp)
        else:
            with tempfile.TemporaryDirectory(prefix="motionkit-render-") as folder:
                silent = Path(folder) / "silent.mp4"
                _write_frames(scene, silent)
                mux_audio(silent, music, tmp, duration=scene.frames / fps, offset=music_offset, ticks=ticks)
    return path


def filmstrip_frames(frames: int, count: int) -> np.ndarray:
    """``count`` evenly spaced frame indices from the first to the last of ``frames``."""
    return np.unique(np.linspace(0, frames - 1, max(1, min(count, frames))).round().astype(np.int64))


def _crop_blank_rows(image: np.ndarray, margin: int = 6) -> np.ndarray:
    """Drop the white rows above and below the drawing (the air over a 3-D box), keeping a margin."""
    used = np.flatnonzero((image[..., :3] < 250).any(axis=(1, 2)))
    if used.size == 0:
        return image
    return image[max(0, used[0] - margin) : used[-1] + 1 + margin]


def render_filmstrip(
    motion, path=None, *, count: int = 6, fps: float = 20.0, view: View = "iso", panel_pixels: int = 240
):
    """A row of ``count`` key frames of one motion (a paper figure; the HTML thumbnails).

    Every key frame is drawn in the same scene with the same camera and limits,
    its time in the counter; blank rows above and below are cropped.  Returns the written ``.png`` path, or the
    ``(H, W, 4)`` uint8 RGBA image when ``path`` is None.
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ParameterError(f"count must be a positive int, got {count!r}")
    scene = build_scene([motion], fps=fps, view=view, panel_pixels=panel_pixels)
    scene.panels[0].title.set_text("")
    images = [np.asarray(scene.rgba(int(f))).copy() for f in filmstrip_frames(scene.frames, count)]
    strip = _crop_blank_rows(np.concatenate(images, axis=1))
    if path is None:
        return strip
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ParameterError(f"{path}: a filmstrip is written as .png")
    from matplotlib.image import imsave

    with atomic_output(path) as tmp:
        imsave(tmp, strip, format="png")
    return path
