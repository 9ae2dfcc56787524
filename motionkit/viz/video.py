"""Frames to files through the ffmpeg that ships in the ``imageio-ffmpeg`` wheel.

Frames are piped as raw RGBA (``canvas.buffer_rgba()``, no copy, no PNG
round-trip).  Every output is written to a temporary file beside the target and
renamed into place, so a reader never sees half a video; a symlink target is
refused.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..exceptions import MissingDependencyError, ParameterError
from ..io import atomic_output

__all__ = ["ffmpeg_exe", "frame_writer", "mux_audio", "decode_audio", "audio_duration", "run_ffmpeg", "write_wav"]

AUDIO_RATE = 44100


def ffmpeg_exe() -> str:
    """Path of imageio-ffmpeg's bundled ffmpeg."""
    try:
        import imageio_ffmpeg
    except ImportError:  # pragma: no cover - a core dependency
        raise MissingDependencyError("video output needs imageio-ffmpeg: pip install imageio-ffmpeg") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def frame_writer(path: Path, size: tuple[int, int], fps: float):
    """A primed imageio-ffmpeg generator taking RGBA frames: H.264 for ``.mp4``, a
    palette-optimised GIF for ``.gif``.  ``send`` frames, then ``close``."""
    import imageio_ffmpeg

    common = dict(pix_fmt_in="rgba", fps=fps, macro_block_size=16, ffmpeg_log_level="error")
    if path.suffix.lower() == ".gif":
        palette = "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer"
        writer = imageio_ffmpeg.write_frames(
            str(path), size, codec="gif", pix_fmt_out="pal8", output_params=["-vf", palette, "-f", "gif"], **common
        )
    else:
        writer = imageio_ffmpeg.write_frames(
            str(path), size, codec="libx264", pix_fmt_out="yuv420p", quality=None, bitrate=None,
            output_params=["-crf", "20", "-preset", "veryfast", "-movflags", "+faststart"], **common,
        )
    writer.send(None)
    return writer


def run_ffmpeg(args: list, what: str) -> bytes:
    """Run imageio-ffmpeg's ffmpeg with ``args``; its stdout, or a ``ParameterError`` naming ``what``
    with ffmpeg's last line of stderr."""
    result = subprocess.run([ffmpeg_exe(), "-nostdin", "-hide_banner", *args], capture_output=True)
    if result.returncode != 0:
        message = result.stderr.decode("utf-8", "replace").strip().splitlines()
        raise ParameterError(f"{what}: ffmpeg failed ({message[-1] if message else 'no message'})")
    return result.stdout


def decode_audio(path, *, rate: int = AUDIO_RATE, offset: float = 0.0, duration=None) -> np.ndarray:
    """Audio of a file ffmpeg reads, as float32 mono samples at ``rate`` Hz.

    Only ``[offset, offset + duration)`` seconds are decoded (ffmpeg seeks
    before decoding), so a 10-s video of a 2-h track costs 10 s of samples.
    Without ``duration`` the whole track is decoded, up to the audio limit
    (:func:`motionkit.io.max_audio_seconds`, ``MOTIONKIT_MAX_AUDIO_SECONDS``):
    a longer track is refused, not decoded into gigabytes.

    Raises
    ------
    motionkit.ParameterError
        Missing file; not a regular file (a FIFO, a device, a folder: named
        so); over the byte or duration limit; ffmpeg cannot decode it.
    """
    from ..io import check_regular_file, max_audio_seconds

    path = Path(path)
    if not os.path.lexists(path):
        raise ParameterError(f"music file not found: {path}")
    try:
        check_regular_file(path)
    except OSError as error:
        raise ParameterError(f"{path}: cannot read ({error.strerror or error})") from None
    limit = max_audio_seconds()
    # A span is what a video shows (its length bounded by its motion's frames); a whole track
    # is decoded one second past the limit, to tell "longer than the limit" from "exactly it".
    span = limit + 1.0 if duration is None else float(duration)
    raw = run_ffmpeg(["-ss", f"{max(float(offset), 0.0):.6f}", "-t", f"{span:.6f}", "-i", str(path), "-vn", "-f", "f32le",
                "-ac", "1", "-ar", str(rate), "-"], f"{path}")
    samples = np.frombuffer(raw, dtype=np.float32)
    if duration is None and samples.shape[0] > limit * rate:
        raise ParameterError(f"{path}: more than {limit} s of audio (raise the limit with MOTIONKIT_MAX_AUDIO_SECONDS)")
    return samples


def audio_duration(path) -> float:
    """Seconds of the (first) audio stream of a media file, decoded by ffmpeg."""
    return decode_audio(path).shape[0] / AUDIO_RATE


def write_wav(path: Path, samples: np.ndarray, rate: int) -> None:
    """Write ``samples`` (N,) or (N, channels), clipped to [-1, 1], as a float32 WAV at ``rate`` Hz."""
    from scipy.io import wavfile

    wavfile.write(str(path), rate, np.clip(samples, -1.0, 1.0).astype(np.float32))


def tick_track(length: int, tick_seconds, *, rate: int = AUDIO_RATE) -> np.ndarray:
    """Short 1.5-kHz clicks (30 ms, exponential decay) at ``tick_seconds``, ``length`` samples."""
    click_length = int(0.03 * rate)
    t = np.arange(click_length) / rate
    click = 0.6 * np.sin(2 * np.pi * 1500.0 * t) * np.exp(-t / 0.008)
    track = np.zeros(length + click_length, dtype=np.float64)
    starts = np.round(np.asarray(tick_seconds, dtype=np.float64) * rate).astype(np.int64)
    starts = starts[(starts >= 0) & (starts < length)]
    np.add.at(track, starts[:, None] + np.arange(click_length)[None, :], click[None, :])
    return track[:length]


def mux_audio(video: Path, music, out: Path, *, duration: float, offset: float = 0.0, ticks=None) -> None:
    """Mux ``music`` into ``video`` (stream copy of the picture) as AAC, written to ``out``.

    ``offset`` (seconds): the music time shown on the first frame; positive skips
    the start of the music, negative delays it.  The audio is cut at the
    video's ``duration``.  ``ticks``: seconds (video time) of clicks mixed in.
    """
    # Decode only what the video shows: a negative offset delays the music (silence first).
    delay = max(-float(offset), 0.0)
    shown = max(float(duration) - delay, 1.0 / AUDIO_RATE)
    heard = decode_audio(music, offset=max(float(offset), 0.0), duration=shown)
    if heard.size == 0:
        raise ParameterError(f"{music}: no audio left after an offset of {offset} s")
    samples = np.concatenate([np.zeros(int(round(delay * AUDIO_RATE)), np.float32), heard]) if delay else heard
    samples = samples[: int(round(duration * AUDIO_RATE))].astype(np.float64)
    if ticks is not None and len(ticks):
        samples = 0.7 * samples + tick_track(samples.shape[0], ticks)
    with tempfile.TemporaryDirectory(prefix="motionkit-audio-") as folder:
        wav = Path(folder) / "audio.wav"
        write_wav(wav, samples, AUDIO_RATE)
        run_ffmpeg(["-y", "-i", str(video), "-i", str(wav), "-map", "0:v:0", "-map", "1:a:0", "-c:v", "copy",
              "-c:a", "aac", "-b:a", "160k", "-f", "mp4", str(out)], f"muxing {music}")
