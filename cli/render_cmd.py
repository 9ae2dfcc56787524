"""``motionkit render``: watch a motion (``.mp4`` / ``.gif``) or make a filmstrip (``.png``)."""

from __future__ import annotations

import os
from pathlib import Path

import click

from .options import FINITE, POSITIVE
from .output_paths import checked_output

VIEW_CHOICES = ("iso", "front", "back", "left", "right", "top")


def output_path(out: str, inputs, overwrite: bool) -> Path:
    """The output file (:func:`~motionkit_cli.output_paths.checked_output`), never one of the inputs."""
    path = Path(out)
    if not path.is_symlink() and any(Path(i).resolve() == path.resolve() for i in inputs):
        raise click.ClickException(f"output {path} is also an input; inputs are never overwritten")
    return checked_output(path, overwrite=overwrite)


def input_files(inputs, ids) -> list[Path]:
    """Motion files: the given ``.npy`` files, or ``new_joint_vecs/`` (else ``new_joints/``)
    files of the ``--id`` clips of a converted folder."""
    files = []
    for item in map(Path, inputs):
        if item.is_dir():
            if not ids:
                raise click.ClickException(f"{item} is a folder: name the clips to draw with --id")
            for clip in ids:
                candidates = [item / sub / f"{clip}.npy" for sub in ("new_joint_vecs", "new_joints")]
                found = next((c for c in candidates if os.path.lexists(c)), None)  # the reader names a FIFO
                if found is None:
                    raise click.ClickException(f"no {clip}.npy in {item}/new_joint_vecs or {item}/new_joints")
                files.append(found)
        elif item.exists():  # files; a special file is refused by name when it is read
            files.append(item)
        else:
            raise click.ClickException(f"input not found: {item}")
    if not files:
        raise click.ClickException("nothing to render: give .npy files or a converted folder with --id")
    return files


def motion_ticks(motion, fps: float) -> list[float]:
    """Kinematic beats (Bailando variant at 60 FPS) of a motion, in seconds."""
    from motionkit.features import kinematic_beats, resample

    joints = motion.joints if fps == 60 else resample(motion.joints, fps, 60.0, method="linear")
    return list(kinematic_beats(joints, variant="bailando") / 60.0)


@click.command("render")
@click.argument("inputs", nargs=-1, required=True, type=click.Path())
@click.option("--out", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output: .mp4 (H.264), .gif, or .png (filmstrip of --frames key frames).")
@click.option("--id", "ids", multiple=True, help="Clip id in a converted folder (repeatable).")
@click.option("--fps", type=POSITIVE, default=20.0, show_default=True, help="Frame rate of the inputs (and the video).")
@click.option("--input", "input_kind", type=click.Choice(["auto", "hml263", "joints"]), default="auto",
              show_default=True, help="What the files hold (auto: by shape).")
@click.option("--view", type=click.Choice(VIEW_CHOICES), default="iso", show_default=True,
              help="Camera, relative to the first motion's facing on frame 0.")
@click.option("--grid", "columns", type=click.IntRange(min=1), default=None,
              help="Panels per row when several motions are drawn side by side (default: one row, at most 4).")
@click.option("--size", "panel_pixels", type=click.IntRange(64, 2048), default=None,
              help="Pixels per square panel, a multiple of 16 (default: 480 for videos, 240 per filmstrip frame).")
@click.option("--music", type=click.Path(dir_okay=False), help="Audio muxed into the .mp4 (any format ffmpeg reads).")
@click.option("--music-offset", type=FINITE, default=0.0, show_default=True,
              help="Music time (s) at the first frame; negative delays the music.")
@click.option("--ticks", is_flag=True, help="Mix a click at every kinematic beat of the first motion into the music.")
@click.option("--overlay", type=click.Path(dir_okay=False),
              help="Points drawn over the first motion: .npy (T, K, 3) metres or AIST++ keypoints3d .pkl (cm).")
@click.option("--overlay-scale", type=FINITE, default=1.0, show_default=True,
              help="Factor on the overlay points (0.01: cm to m; 1/smpl_scaling puts AIST++ keypoints on "
                   "converted joints).")
@click.option("--title", "titles", multiple=True,
              help="Panel title (repeatable; default: caption from texts/ or file name).")
@click.option("--frames", "strip_frames", type=click.IntRange(1, 32), default=6, show_default=True,
              help="Key frames of a .png filmstrip.")
@click.option("--overwrite", is_flag=True, help="Replace OUT if it exists.")
def render(inputs, out, ids, fps, input_kind, view, columns, panel_pixels, music, music_offset, ticks, overlay,
           overlay_scale, titles, strip_frames, overwrite):
    """Draw motions as a y-up stick figure: video, GIF or filmstrip.

    \b
    motionkit render pred.npy gt.npy -o compare.mp4 --music mBR0.wav
    motionkit render converted/ --id gBR_sBM_cAll_d04_mBR0_ch01 -o clip.mp4 --view front
    motionkit render motion.npy -o strip.png --frames 8
    """
    from motionkit.viz import load_motion, render_filmstrip, render_motion
    from motionkit.viz.motion_input import read_keypoints

    files = input_files(inputs, ids)
    path = output_path(out, files, overwrite)
    motions = [load_motion(f, fps=fps, kind=input_kind, title=(titles[i] if i < len(titles) else None))
               for i, f in enumerate(files)]
    if overlay is not None:
        from dataclasses import replace

        motions[0] = replace(motions[0], overlay=read_keypoints(overlay, scale=overlay_scale))
    if path.suffix.lower() == ".png":
        if len(motions) > 1 or music:
            raise click.ClickException("a .png filmstrip shows one motion and no music")
        render_filmstrip(motions[0], path, count=strip_frames, fps=fps, view=view, panel_pixels=panel_pixels or 240)
    else:
        tick_seconds = motion_ticks(motions[0], fps) if ticks and music else None
        if ticks and not music:
            raise click.ClickException("--ticks are mixed into the music: give --music too")
        render_motion(motions, path, fps=fps, view=view, columns=columns, panel_pixels=panel_pixels or 480,
                      music=music, music_offset=music_offset, ticks=tick_seconds)
    click.echo(f"wrote {path}", err=True)


def demo_media(out_dir: Path, music_dir: Path, dest_dir: Path, *, seconds: float = 6.0,
               max_sequences: int = 2) -> tuple[Path, Path]:
    """What ``motionkit demo`` ends with: ``DEST/demo.mp4`` (the first converted dance, its
    first ``seconds``, with its music) and ``DEST/report.html`` (``eval --format html`` of the
    converted dances of ``out_dir`` against themselves and the music)."""
    from dataclasses import replace

    from motionkit.evaluation.dance import evaluate_dance
    from motionkit.viz import load_motion, render_motion
    from motionkit.viz.beats_plot import find_music
    from motionkit.viz.html_report import write_html_report

    features_dir = out_dir / "new_joint_vecs"
    first = sorted(features_dir.glob("*.npy"))[0]
    motion = load_motion(first)
    motion = replace(motion, joints=motion.joints[: int(seconds * 20)], contacts=motion.contacts[: int(seconds * 20)])
    video = render_motion(motion, dest_dir / "demo.mp4", music=find_music(music_dir, first.stem), view="iso")
    result = evaluate_dance(features_dir, gt_dir=out_dir, music_dir=music_dir)
    report = write_html_report(dest_dir / "report.html", result, pred_dir=features_dir, music_dir=music_dir,
                               max_sequences=max_sequences,
                               title="motionkit demo: converted dances scored as predictions")
    return video, report
