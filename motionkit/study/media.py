"""The study's videos: two motions side by side with their music, in both left/right orders.

A pair is drawn once by motionkit's stick-figure renderer
(:func:`motionkit.viz.scene.build_scene`: one camera and one set of axis
limits for both panels); each frame goes to two encoders, the second with the
two panel halves swapped, so the ``a | b`` and ``b | a`` videos show exactly
the same pictures.  Nothing in a video names a method: no titles (the text is
on the page), no frame counter, both motions cut to the same number of frames,
and the files carry no metadata but the encoder's.

The camera is not the first motion's facing (that would favour whichever
method is drawn first): it faces the ground truth's first frame when there is
one, else the circular mean of the two motions' facings.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Optional

import numpy as np

from ..exceptions import ParameterError

__all__ = ["load_one", "load_pair", "frozen_copy", "pair_facing", "render_both_orders"]


def _cut(motion, frames: int):
    return replace(motion, joints=motion.joints[:frames], contacts=motion.contacts[:frames], title="")


def load_one(path, *, fps: float, kind: str = "auto", max_frames: Optional[int] = None):
    """One motion read for drawing, untitled, its first ``max_frames`` frames."""
    from ..viz.motion_input import load_motion

    motion = load_motion(path, fps=fps, kind=kind, title="")
    return _cut(motion, min(motion.joints.shape[0], max_frames or np.iinfo(np.int64).max))


def load_pair(left_path, right_path, *, fps: float, kind: str = "auto", max_frames: Optional[int] = None):
    """Two motions read for drawing, cut to their common length (at most ``max_frames``), untitled."""
    left = load_one(left_path, fps=fps, kind=kind, max_frames=max_frames)
    right = load_one(right_path, fps=fps, kind=kind, max_frames=max_frames)
    frames = min(left.joints.shape[0], right.joints.shape[0])
    return _cut(left, frames), _cut(right, frames)


def frozen_copy(motion):
    """``motion`` holding its first pose for as many frames (the attention check's obvious loser)."""
    frames = motion.joints.shape[0]
    return replace(motion, joints=np.repeat(motion.joints[:1], frames, axis=0),
                   contacts=np.repeat(motion.contacts[:1], frames, axis=0))


def pair_facing(left, right, reference=None) -> float:
    """Matplotlib azimuth (degrees) of the camera's front: ``reference``'s facing on its first
    frame, else the circular mean of both motions' facings (the left one's if they are opposite)."""
    from ..viz.scene import facing_azimuth

    if reference is not None:
        return facing_azimuth(reference.joints)
    angles = np.radians([facing_azimuth(left.joints), facing_azimuth(right.joints)])
    s, c = np.sin(angles).sum(), np.cos(angles).sum()
    if math.hypot(s, c) < 1e-6:
        return float(np.degrees(angles[0]))
    return float(np.degrees(np.arctan2(s, c)))


def _scene(left, right, *, fps, view, panel_pixels, facing):
    from ..viz.scene import VIEWS, build_scene

    scene = build_scene([left, right], fps=fps, view=view, panel_pixels=panel_pixels)
    elevation, offset = VIEWS[view]
    for panel in scene.panels:  # before the first draw, so the background is drawn with this camera
        panel.ax.view_init(elev=elevation, azim=facing + offset)
        panel.counter.set_visible(False)  # the page has the player's clock; text is the costliest artist
    return scene


def _encode_both(scene, straight: Path, swapped: Path) -> None:
    from ..viz.video import frame_writer

    width, height = scene.canvas.get_width_height()
    half = width // 2
    writers = [frame_writer(straight, (width, height), scene.fps), frame_writer(swapped, (width, height), scene.fps)]
    try:
        for frame in range(scene.frames):
            image = np.asarray(scene.rgba(frame))
            writers[0].send(image)
            writers[1].send(np.ascontiguousarray(np.concatenate([image[:, half:], image[:, :half]], axis=1)))
    finally:
        for writer in writers:
            writer.close()


def _mux_both(silent, outputs, music, *, duration: float, offset: float, folder: Path) -> None:
    """Mux the same music into both silent videos: decoded and cut once, one ffmpeg run for both
    (the sample handling of :func:`motionkit.viz.video.mux_audio`)."""
    from ..viz.video import AUDIO_RATE, run_ffmpeg, write_wav, decode_audio

    samples = decode_audio(music)
    start = int(round(offset * AUDIO_RATE))
    samples = samples[start:] if start >= 0 else np.concatenate([np.zeros(-start, np.float32), samples])
    samples = samples[: int(round(duration * AUDIO_RATE))].astype(np.float64)
    if samples.size == 0:
        raise ParameterError(f"{music}: no audio left after an offset of {offset} s")
    wav = folder / "music.wav"
    write_wav(wav, samples, AUDIO_RATE)
    args = ["-y", "-i", str(silent[0]), "-i", str(silent[1]), "-i", str(wav)]
    for index, out in enumerate(outputs):
        args += ["-map", f"{index}:v:0", "-map", "2:a:0", "-c:v", "copy", "-c:a", "aac", "-b:a", "160k",
                 "-map_metadata", "-1", "-f", "mp4", str(out)]
    run_ffmpeg(args, f"muxing {music}")


def render_both_orders(left, right, straight, swapped, *, fps: float = 20.0, view: str = "iso",
                       panel_pixels: int = 320, facing: float = 0.0, music=None, music_offset: float = 0.0):
    """Write ``straight`` (``left | right``) and ``swapped`` (``right | left``) ``.mp4`` videos.

    Parameters
    ----------
    left, right : MotionToDraw
        Same number of frames (:func:`load_pair`).
    straight, swapped : path
        Output ``.mp4`` files (H.264; AAC music when ``music`` is given).
    fps : float
        Frame rate of the motions and the videos.
    view : str
        Camera preset (:data:`motionkit.viz.VIEWS`), relative to ``facing``.
    panel_pixels : int
        Side of each square panel (a multiple of 16).
    facing : float
        Azimuth (degrees) the view treats as the front (:func:`pair_facing`).
    music : path, optional
        Audio muxed into both videos, cut at their end.
    music_offset : float
        Music time (s) at the first frame.
    """
    if left.joints.shape[0] != right.joints.shape[0]:
        raise ParameterError("the two motions of a study video must have the same number of frames")
    scene = _scene(left, right, fps=fps, view=view, panel_pixels=panel_pixels, facing=facing)
    outputs = (Path(straight), Path(swapped))
    with tempfile.TemporaryDirectory(prefix="motionkit-study-") as folder:
        silent = (Path(folder) / "straight.mp4", Path(folder) / "swapped.mp4")
        _encode_both(scene, *silent)
        if music is None:
            for video, out in zip(silent, outputs):
                shutil.copyfile(video, out)
        else:
            _mux_both(silent, outputs, music, duration=scene.frames / fps, offset=music_offset, folder=Path(folder))
    return outputs
