"""``motionkit features to-hml263 | to-joints``: folder-to-folder feature conversion."""

from __future__ import annotations

import sys
from functools import partial
from pathlib import Path

import click
import numpy as np

from motionkit.features import VARIANTS, hml263_to_joints, joints_to_hml263, resample
from motionkit.folder_layout import HML_FPS
from motionkit.io import load_npy, save_npy
from motionkit.util import default_jobs


def _to_hml263(path: Path, *, variant: str, feet_threshold: float, input_fps: float) -> np.ndarray:
    joints = load_npy(path)
    if input_fps != HML_FPS:
        joints = resample(joints, input_fps, HML_FPS)
    return joints_to_hml263(joints, variant=variant, feet_threshold=feet_threshold)


def _to_joints(path: Path, *, variant: str) -> np.ndarray:
    return hml263_to_joints(load_npy(path), variant=variant)


def _job(function, task):
    source, target = task
    try:
        save_npy(target, function(source))
        return source.name, None
    except Exception as error:  # reported per file; the other files still convert
        return source.name, f"{type(error).__name__}: {error}"


def _map_folder(in_dir: str, out_dir: str, function, *, jobs: int, overwrite: bool) -> None:
    source_dir, target_dir = Path(in_dir), Path(out_dir)
    if source_dir.resolve() == target_dir.resolve():
        raise click.ClickException("OUT_DIR must differ from IN_DIR (inputs are never overwritten)")
    sources = sorted(source_dir.glob("*.npy"))
    if not sources:
        raise click.ClickException(f"no .npy files in {source_dir}")
    tasks = [(s, target_dir / s.name) for s in sources]
    pending = [t for t in tasks if overwrite or not t[1].exists()]
    skipped = len(tasks) - len(pending)
    target_dir.mkdir(parents=True, exist_ok=True)
    from motionkit.parallel import WorkerCrash, map_jobs

    def progress(total, label):
        return click.progressbar(length=total, label=label, file=sys.stderr)

    results = map_jobs(_job, pending, state=function, jobs=jobs, progress=progress, label="converting")
    failures = []
    for (source, _), result in zip(pending, results):
        if isinstance(result, WorkerCrash):
            failures.append((source.name, result.message))
        elif result[1]:
            failures.append(result)
    done = len(pending) - len(failures)
    click.echo(f"{done} converted, {skipped} already done (use --overwrite to redo), {len(failures)} failed", err=True)
    for name, error in failures:
        click.echo(f"  {name}: {error}", err=True)
    if failures:
        raise click.exceptions.Exit(1)


_jobs_option = click.option(
    "--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes (default: all CPUs)."
)
_overwrite_option = click.option("--overwrite", is_flag=True, help="Redo files that already exist in OUT_DIR.")
_variant_option = click.option(
    "--variant", type=click.Choice(VARIANTS), default="humanml3d", show_default=True,
    help="'humanml3d' reproduces the reference, quirks included; 'fixed' removes them.",
)
_dir = click.Path(file_okay=False, dir_okay=True)


@click.group("features")
def features() -> None:
    """Convert folders of arrays to and from the HumanML3D 263-dim representation."""


@features.command("to-hml263")
@click.argument("in_dir", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=_dir)
@_variant_option
@click.option("--feet-threshold", type=click.FloatRange(min=0.0, min_open=True), default=0.002,
              show_default=True, help="Squared displacement per frame (m^2) below which a foot is in contact.")
@click.option("--input-fps", type=float, default=20.0, show_default=True,
              help="Frame rate of the inputs; other rates are resampled to 20 FPS first.")
@_jobs_option
@_overwrite_option
def to_hml263(in_dir, out_dir, variant, feet_threshold, input_fps, jobs, overwrite) -> None:
    """IN_DIR of (T, J>=22, 3) joint .npy files (metres, y-up) -> OUT_DIR of (T-1, 263) features."""
    function = partial(_to_hml263, variant=variant, feet_threshold=feet_threshold, input_fps=input_fps)
    _map_folder(in_dir, out_dir, function, jobs=jobs or default_jobs(), overwrite=overwrite)


@features.command("to-joints")
@click.argument("in_dir", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=_dir)
@_variant_option
@_jobs_option
@_overwrite_option
def to_joints(in_dir, out_dir, variant, jobs, overwrite) -> None:
    """IN_DIR of (T, 263) feature .npy files -> OUT_DIR of (T, 22, 3) joints (recover_from_ric)."""
    _map_folder(in_dir, out_dir, partial(_to_joints, variant=variant), jobs=jobs or default_jobs(),
                overwrite=overwrite)


