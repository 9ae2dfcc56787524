"""Frames and duration of a written video, read independently of motionkit (imageio-ffmpeg's probe)."""

from __future__ import annotations

import re
import subprocess


def probe(path):
    """(frames, seconds) of a video: frames decoded by imageio-ffmpeg, seconds from the container
    header (imageio-ffmpeg < 0.5 reports the last frame's start time instead)."""
    import imageio_ffmpeg

    frames = imageio_ffmpeg.count_frames_and_secs(str(path))[0]
    header = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)],
                            capture_output=True, text=True).stderr
    h, m, s = re.search(r"Duration: (\d+):(\d+):([\d.]+)", header).groups()
    return frames, 3600 * int(h) + 60 * int(m) + float(s)
