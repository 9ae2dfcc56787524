"""``motionkit plot beats | features``: the pictures behind a BAS, and the 263 channels at a glance."""

from __future__ import annotations

from pathlib import Path

import click

from .options import POSITIVE
from .render_cmd import output_path


def save_figure(figure, path: Path) -> None:
    """Write a matplotlib figure atomically (format from the suffix)."""
    from motionkit.io import atomic_output

    with atomic_output(path) as tmp:
        figure.savefig(tmp, format=path.suffix.lstrip(".").lower() or "png")


@click.group("plot")
def plot() -> None:
    """Static plots: beat alignment of a dance, the 263 feature channels."""


@plot.command("beats")
@click.argument("motion", type=click.Path(exists=True, dir_okay=False))
@click.option("--music", required=True, type=click.Path(exists=True),
              help="Music (.wav) or 60-FPS beat file (.npy/.txt), or a folder searched like eval --music.")
@click.option("--out", "-o", required=True, type=click.Path(dir_okay=False), help="Image (.png, .svg, .pdf).")
@click.option("--fps", type=POSITIVE, default=20.0, show_default=True, help="Frame rate of MOTION.")
@click.option("--protocol", type=click.Choice(["bailando", "fact", "edge"]), default="bailando", show_default=True,
              help="Dance protocol (as motionkit eval): BAS variant and the beats kept.")
@click.option("--input", "input_kind", type=click.Choice(["auto", "hml263", "joints"]), default="auto",
              show_default=True)
@click.option("--overwrite", is_flag=True, help="Replace OUT if it exists.")
def plot_beats_command(motion, music, out, fps, protocol, input_kind, overwrite):
    """Speed curve, kinematic and music beats, matched pairs and BAS of one dance."""
    from motionkit.evaluation.dance import load_prediction
    from motionkit.viz import beat_alignment, plot_beats
    from motionkit.viz.beats_plot import beats_of_music_file, find_music

    path = output_path(out, [motion], overwrite)
    clip_id = Path(motion).name.split(".", 1)[0]
    joints, _ = load_prediction(motion, fps=fps, kind=input_kind)
    beats = beats_of_music_file(find_music(music, clip_id), protocol=protocol, clip_id=clip_id)
    alignment = beat_alignment(joints, beats, protocol=protocol)
    save_figure(plot_beats(alignment, title=clip_id), path)
    click.echo(f"BAS {alignment.bas:.4f} ({alignment.variant}); wrote {path}", err=True)


@plot.command("features")
@click.argument("features_file", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", "-o", required=True, type=click.Path(dir_okay=False), help="Image (.png, .svg, .pdf).")
@click.option("--stats", type=click.Path(exists=True, file_okay=False),
              help="Folder with Mean.npy and Std.npy (z-score against the corpus); default: per channel over the clip.")
@click.option("--fps", type=POSITIVE, default=20.0, show_default=True)
@click.option("--overwrite", is_flag=True, help="Replace OUT if it exists.")
def plot_features_command(features_file, out, stats, fps, overwrite):
    """The 263 HumanML3D channels as a heat map, one band per layout group."""
    from motionkit.io import load_npy
    from motionkit.util import valid_features
    from motionkit.viz import plot_features

    path = output_path(out, [features_file], overwrite)
    mean = std = None
    if stats is not None:
        mean, std = load_npy(Path(stats) / "Mean.npy"), load_npy(Path(stats) / "Std.npy")
    # NaN / inf features are a broken file: an error, not a picture with black bands and exit 0
    # (plot_features itself still draws them, for looking into one from Python).
    features = valid_features(load_npy(features_file), name=str(features_file), batched=False)
    figure = plot_features(features, mean=mean, std=std, fps=fps, title=Path(features_file).stem)
    save_figure(figure, path)
    click.echo(f"wrote {path}", err=True)
