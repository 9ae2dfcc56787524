"""``motionkit convert aist++|beat``: raw SMPL / SMPL-X datasets -> HumanML3D-layout folders."""

from __future__ import annotations

import os
import sys

import click

from motionkit.exceptions import MotionkitError


def _progress_factory(enabled: bool):
    def factory(total, label):
        if not enabled:
            from motionkit.convert.runner import _NoProgress

            return _NoProgress()
        return click.progressbar(length=total, label=f"{label:<13}", file=sys.stderr, show_pos=True)

    return factory


def report_summary(summary: dict, *, source: str) -> None:
    """Print the terminal report of a conversion (stderr) and the errors by name."""
    counts = summary["counts"]
    click.echo(
        f"{source}: {counts['ok']} converted ({summary['converted']} new, {summary['resumed']} resumed), "
        f"{counts['failed']} failed, {counts['ignored']} ignored; "
        f"train/val/test = {counts['train']}/{counts['val']}/{counts['test']} "
        f"in {summary['seconds']:.1f} s -> {summary['out']}",
        err=True,
    )
    for warning in summary.get("warnings", []):
        click.echo(f"warning: {warning}", err=True)
    if summary["errors"]:
        click.echo(f"{len(summary['errors'])} sequence(s) failed (also in errors.csv):", err=True)
        for error in summary["errors"][:50]:
            click.echo(f"  {error['id']}: {error['error']}", err=True)
        if len(summary["errors"]) > 50:
            click.echo(f"  ... and {len(summary['errors']) - 50} more", err=True)


def _common_options(function):
    options = [
        click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
                     help="Worker processes (default: all CPU cores). The output does not depend on it."),
        click.option("--overwrite", is_flag=True, help="Redo finished sequences instead of skipping them."),
        click.option("--body-model", type=click.Path(exists=True, dir_okay=False),
                     help="Official SMPL / SMPL-X model file (.pkl or .npz) for shape-aware rest joints."),
        click.option("--resample", type=click.Choice(["auto", "stride", "linear"]), default="auto",
                     show_default=True,
                     help="Frame-rate conversion to 20 FPS: stride for integer ratios (60->20), "
                          "linear interpolation of positions otherwise (30->20)."),
        click.option("--no-audio", is_flag=True, help="Do not compute audio_features/."),
        click.option("--quiet", "-q", is_flag=True, help="No progress bars."),
    ]
    for option in reversed(options):
        function = option(function)
    return function


def _run(conversion, *, jobs, overwrite, quiet, source) -> None:
    from motionkit.convert.runner import run_conversion

    jobs = jobs or max(1, os.cpu_count() or 1)
    for warning in conversion.warnings:
        click.echo(f"warning: {warning}", err=True)
    conversion.warnings = []
    summary = run_conversion(conversion, jobs=jobs, overwrite=overwrite, progress=_progress_factory(not quiet))
    report_summary(summary, source=source)
    fail_on_errors(summary)


def fail_on_errors(summary: dict) -> None:
    """Exit with status 1 (and say why) when any sequence failed."""
    if summary["errors"]:
        errors_csv = os.path.join(summary["out"], "errors.csv")
        raise click.ClickException(f"{len(summary['errors'])} sequence(s) failed; see {errors_csv}")


@click.group("convert")
def convert() -> None:
    """Convert a raw motion dataset into a HumanML3D-layout folder.

    The output holds new_joint_vecs/ (T-1, 263), new_joints/, texts/,
    audio_features/, Mean.npy/Std.npy (train split), train/val/test/all.txt,
    index.csv, errors.csv and manifest.json. Reruns skip finished sequences.
    """


@convert.command("aist++", short_help="AIST++ SMPL fits (60 FPS) -> HumanML3D layout (20 FPS).")
@click.argument("aist_root", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--music-dir", type=click.Path(exists=True, file_okay=False),
              help="Folder of the AIST music {music_id}.wav (default: AIST_ROOT/music or AIST_ROOT/wavs).")
@click.option("--split-set", default="crossmodal", show_default=True,
              help="Prefix of the split files under AIST_ROOT/splits/ (crossmodal or pose).")
@_common_options
def convert_aistpp(aist_root, out_dir, music_dir, split_set, jobs, overwrite, body_model, resample, no_audio, quiet):
    """AIST++ motions/*.pkl (SMPL, 60 FPS) -> OUT_DIR (20 FPS).

    Joints are SMPL forward kinematics with transl = smpl_trans / smpl_scaling
    on the embedded SMPL MALE zero-shape skeleton (AIST++'s fitting model), so
    no model file is needed. Also writes joints60/ (N, 24, 3) for the dance
    metrics. Splits: splits/crossmodal_*.txt minus ignore_list.txt.
    """
    from motionkit.convert.aistpp import aist_conversion

    try:
        conversion = aist_conversion(aist_root, out_dir, music_dir=music_dir, audio=not no_audio,
                                     body_model=body_model, resample=resample, split_set=split_set)
    except MotionkitError as error:
        raise click.ClickException(str(error)) from None
    try:
        _run(conversion, jobs=jobs, overwrite=overwrite, quiet=quiet, source="aist++")
    except MotionkitError as error:
        raise click.ClickException(str(error)) from None


@convert.command("beat", short_help="BEAT2 SMPL-X fits (30 FPS) -> HumanML3D layout (20 FPS).")
@click.argument("beat2_root", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=click.Path(file_okay=False))
@_common_options
def convert_beat(beat2_root, out_dir, jobs, overwrite, body_model, resample, no_audio, quiet):
    """BEAT2 smplxflame_30/*.npz (SMPL-X, 30 FPS) + wave16k/ + textgrid/ -> OUT_DIR (20 FPS).

    BEAT2_ROOT is a language folder (beat_english_v2.0.0/) or a folder of
    several. Texts are the TextGrid transcripts; splits come from
    train_test_split.csv. Pass --body-model SMPLX_NEUTRAL_2020.npz for the
    SMPL-X rest skeleton of each clip's betas (without it the embedded SMPL
    MALE skeleton is used, which HumanML3D's retargeting makes a close
    approximation).
    """
    from motionkit.convert.beat2 import beat_conversion

    try:
        conversion = beat_conversion(beat2_root, out_dir, audio=not no_audio, body_model=body_model,
                                     resample=resample)
        _run(conversion, jobs=jobs, overwrite=overwrite, quiet=quiet, source="beat2")
    except MotionkitError as error:
        raise click.ClickException(str(error)) from None
