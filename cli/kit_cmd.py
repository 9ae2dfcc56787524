"""``motionkit convert kit``: KIT-ML joint files -> KIT-ML 251-dim features (12.5 FPS, mm)."""

from __future__ import annotations

import click


@click.command("kit", short_help="KIT-ML joints (21 joints, mm, 12.5 FPS) -> 251-dim KIT-ML features.")
@click.argument("root", metavar="KIT_ROOT", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--target", type=click.Path(exists=True, dir_okay=False),
              help="Joint file of the target skeleton (default: KIT_ROOT/joints/03950_gt.npy, the reference's).")
@click.option("--overwrite", is_flag=True, help="Redo clips that already exist in OUT_DIR.")
@click.option("--quiet", "-q", is_flag=True, help="No progress output.")
def convert_kit(root, out_dir, target, overwrite, quiet) -> None:
    """KIT_ROOT/joints/*.npy (T, 21, 3) -> OUT_DIR/new_joint_vecs (T-1, 251), new_joints, Mean/Std.

    Reproduces the KIT branch of text-to-motion's scripts/motion_process.py
    (KIT's own foot / face indices, feet threshold 0.05 mm^2, millimetres,
    12.5 FPS). The frames stay at 12.5 FPS and in mm: KIT-ML is not a
    HumanML3D (263, metres, 20 FPS) folder. Library errors become one line.
    """
    from motionkit.convert.kit import convert_kit as run

    progress = None if quiet else (lambda name: click.echo(f"  {name}", err=True))
    result = run(root, out_dir, target=target, overwrite=overwrite, progress=progress)
    click.echo(f"kit: {len(result.converted)} converted, {len(result.skipped)} already done, "
               f"{len(result.failed)} failed -> {result.out}", err=True)
    for name, reason in sorted(result.failed.items()):
        click.echo(f"  {name}: {reason}", err=True)
    if result.failed:
        raise click.ClickException(f"{len(result.failed)} file(s) failed")
