"""``motionkit convert aist++|beat``: raw SMPL / SMPL-X datasets -> HumanML3D-layout folders.

One command per dataset module (:data:`motionkit.convert.DATASETS`), built by
:func:`dataset_command`: a new dataset is one module plus one
``convert.add_command(dataset_command(...))`` line here.
"""

from __future__ import annotations

import os
import sys

import click

from motionkit import MotionkitError


def _progress_factory(enabled: bool):
    from motionkit.parallel import no_progress

    def factory(total, label):
        if not enabled:
            return no_progress(total, label)
        return click.progressbar(length=total, label=f"{label:<13}", file=sys.stderr, show_pos=True)

    return factory


def report_summary(summary, *, source: str) -> None:
    """Print the terminal report of a conversion (stderr) and the errors by name."""
    counts = summary.counts
    click.echo(
        f"{source}: {counts.ok} converted ({summary.converted} new, {summary.resumed} resumed), "
        f"{counts.failed} failed, {counts.ignored} ignored; "
        f"train/val/test = {counts.train}/{counts.val}/{counts.test} sequences"
        + (f", {counts.train_slices}/{counts.val_slices}/{counts.test_slices} training slices" if counts.slices else "")
        + f" in {summary.seconds:.1f} s -> {summary.out}",
        err=True,
    )
    for warning in summary.warnings:
        click.echo(f"warning: {warning}", err=True)
    if summary.errors:
        click.echo(f"{len(summary.errors)} sequence(s) failed (also in errors.csv):", err=True)
        for error in summary.errors[:50]:
            click.echo(f"  {error.id}: {error.error}", err=True)
        if len(summary.errors) > 50:
            click.echo(f"  ... and {len(summary.errors) - 50} more", err=True)


_COMMON_OPTIONS = [
    click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
                 help="Worker processes (default: all CPU cores). The output does not depend on it."),
    click.option("--overwrite", is_flag=True, help="Redo finished sequences instead of skipping them."),
    click.option("--body-model", type=click.Path(exists=True, dir_okay=False),
                 help="Official SMPL / SMPL-X model file (.pkl or .npz) for shape-aware rest joints."),
    click.option("--resample", type=click.Choice(["auto", "stride", "linear"]), default="auto",
                 show_default=True,
                 help="Frame-rate conversion to 20 FPS: stride for integer ratios (60->20), "
                      "linear interpolation of positions otherwise (30->20)."),
    click.option("--no-audio", "no_audio", is_flag=True, help="Do not compute audio_features/."),
    click.option("--quiet", "-q", is_flag=True, help="No progress bars."),
    click.option("--mirror", is_flag=True, help="Also write a mirrored copy M{id} of every clip (HumanML3D's "
                                                "swap_left_right; same music and split)."),
    click.option("--slices", type=click.Choice(["default", "mcm", "none"]), default="default", show_default=True,
                 help="Training slices {id}_slice{k} listed in train/val/test.txt (the whole sequences are in "
                      "full_*.txt): default = 10-s windows every 5 s plus one ending at the last frame; mcm = "
                      "MCM's 10-s windows every 1 s; none = list whole sequences."),
    click.option("--slice-window", type=float, default=None, metavar="SECONDS",
                 help="Slice length (3.25-10 s: 64-199 feature rows, what every loader keeps)."),
    click.option("--slice-stride", type=float, default=None, metavar="SECONDS", help="Seconds between slice starts."),
    click.option("--allow-empty-split", is_flag=True,
                 help="Convert even when the train, val or test list would be empty (else exit 1 before any work)."),
]


def _run(conversion, *, jobs, overwrite, quiet, source, allow_empty_split=False) -> None:
    from motionkit.convert import run_conversion
    from motionkit.parallel import default_jobs

    for warning in conversion.warnings:
        click.echo(f"warning: {warning}", err=True)
    conversion.scan.warnings = []
    summary = run_conversion(conversion, jobs=jobs or default_jobs(), overwrite=overwrite,
                             progress=_progress_factory(not quiet), allow_empty_split=allow_empty_split)
    if "hands" in conversion.scan.options:  # --hands: the body + hands statistics beside Mean.npy
        from motionkit.convert.hands import hands_statistics

        hands_statistics(summary.out, conversion.scan.statistics_split)
    report_summary(summary, source=source)
    fail_on_errors(summary)


def fail_on_errors(summary) -> None:
    """Exit with status 1 (and say why) when any sequence failed."""
    if summary.errors:
        errors_csv = os.path.join(summary.out, "errors.csv")
        raise click.ClickException(f"{len(summary.errors)} sequence(s) failed; see {errors_csv}")


def dataset_command(dataset_name: str, command_name: str, *, short_help: str, doc: str, root_metavar: str,
                    extra_options=()):
    """A ``convert`` sub-command for one dataset module: ROOT OUT_DIR + the common and its own options.

    Every option whose name is a field of the dataset's options dataclass is
    passed to its ``scan``; errors are :class:`motionkit.MotionkitError` and
    become one line in :mod:`.entry`.
    """

    def command(root, out_dir, jobs, overwrite, quiet, mirror, slices, slice_window, slice_stride, allow_empty_split,
                **options):
        import dataclasses

        from motionkit.convert import DATASETS
        from motionkit.convert.mirroring import with_mirrors
        from motionkit.convert.slicing import slice_spec

        try:
            spec = slice_spec(slices, window_s=slice_window, stride_s=slice_stride)
        except MotionkitError as error:
            raise click.UsageError(str(error)) from None
        dataset = DATASETS[dataset_name]
        fields = {f.name for f in dataclasses.fields(dataset.options)}
        options["audio"] = not options.pop("no_audio")
        conversion = dataset.conversion(root, out_dir, **{k: v for k, v in options.items() if k in fields})
        conversion.scan = dataclasses.replace(conversion.scan, slicing=spec)
        if mirror:
            conversion.scan = with_mirrors(conversion.scan)
        _run(conversion, jobs=jobs, overwrite=overwrite, quiet=quiet, source=dataset_name,
             allow_empty_split=allow_empty_split)

    command.__doc__ = doc
    for option in reversed([*extra_options, *_COMMON_OPTIONS]):
        command = option(command)
    command = click.argument("out_dir", type=click.Path(file_okay=False))(command)
    command = click.argument("root", metavar=root_metavar, type=click.Path(exists=True, file_okay=False))(command)
    return click.command(command_name, short_help=short_help)(command)


@click.group("convert")
def convert() -> None:
    """Convert a raw motion dataset into a HumanML3D-layout folder.

    The output holds new_joint_vecs/ (T-1, 263), new_joints/, texts/,
    audio_features/, Mean.npy/Std.npy (train slices), train/val/test/all.txt
    (training slices {id}_slice{k}, what model repositories read),
    full_train/full_val/full_test/full_all.txt (whole sequences, what
    motionkit eval scores), index.csv, errors.csv and manifest.json. Reruns
    skip finished sequences.
    """


convert.add_command(dataset_command(
    "aist++", "aist++", root_metavar="AIST_ROOT",
    short_help="AIST++ SMPL fits (60 FPS) -> HumanML3D layout (20 FPS).",
    doc="""AIST++ motions/*.pkl (SMPL, 60 FPS) -> OUT_DIR (20 FPS).

    Joints are SMPL forward kinematics with transl = smpl_trans / smpl_scaling
    on the embedded SMPL MALE zero-shape skeleton (AIST++'s fitting model), so
    no model file is needed. Also writes joints60/ (N, 24, 3) for the dance
    metrics. Splits: splits/crossmodal_*.txt minus ignore_list.txt; without
    splits/ the released crossmodal rule; with only some lists (EDGE's
    data/splits/) val/test from the list or the rule, train = the rest.
    """,
    extra_options=[
        click.option("--music-dir", type=click.Path(exists=True, file_okay=False),
                     help="Folder of the AIST music {music_id}.wav (default: AIST_ROOT/music or AIST_ROOT/wavs)."),
        click.option("--split-set", default="crossmodal", show_default=True,
                     help="Prefix of the split files under AIST_ROOT/splits/ (crossmodal or pose)."),
    ]))

convert.add_command(dataset_command(
    "beat2", "beat", root_metavar="BEAT2_ROOT",
    short_help="BEAT2 SMPL-X fits (30 FPS) -> HumanML3D layout (20 FPS).",
    doc="""BEAT2 smplxflame_30/*.npz (SMPL-X, 30 FPS) + wave16k/ + textgrid/ -> OUT_DIR (20 FPS).

    BEAT2_ROOT is a language folder (beat_english_v2.0.0/) or a folder of
    several. Texts are the TextGrid transcripts; splits come from
    train_test_split.csv. Pass --body-model SMPLX_NEUTRAL_2020.npz for the
    SMPL-X rest skeleton of each clip's betas. Without it the embedded SMPL
    MALE skeleton is used: measured on a real BEAT2 clip, new_joints then
    differ by 2.7 cm on average and 10 cm at worst (left elbow).
    --hands (with --body-model) also writes the 52-joint body + hands
    features new_joint_vecs_hands/ (T, 623) and new_joints_hands/.
    """,
    extra_options=[
        click.option("--hands", is_flag=True,
                     help="Also write new_joint_vecs_hands/ (T, 623): body + hands features (needs --body-model)."),
    ]))
