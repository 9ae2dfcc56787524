"""``motionkit fit smpl``: SMPL parameters of a joint motion (or of 263 features)."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from .options import NON_NEGATIVE, POSITIVE
from .output_paths import checked_output

#: AIST++ pickles hold 60 FPS motion (``motionkit convert aist++`` expects it).
_AIST_FPS = 60.0


@click.group()
def fit() -> None:
    """Fit body models to joint motions."""


@fit.command("smpl")
@click.argument("motion", type=click.Path(dir_okay=False))
@click.argument("output", type=click.Path(dir_okay=False))
@click.option("--fps", type=POSITIVE, default=20.0, show_default=True,
              help="Frame rate of MOTION (HumanML3D: 20).")
@click.option("--variant", type=click.Choice(["humanml3d", "fixed"]), default="humanml3d", show_default=True,
              help="Variant of 263 features (ignored for joints).")
@click.option("--body-model", type=click.Path(dir_okay=False),
              help="SMPL model file (.pkl/.npz): rest joints and shape.")
@click.option("--num-betas", type=click.IntRange(min=0), default=0, show_default=True,
              help="Shape coefficients to fit (needs --body-model).")
@click.option("--smoothness", type=NON_NEGATIVE, default=0.01, show_default=True)
@click.option("--max-evaluations", type=click.IntRange(min=1), default=10, show_default=True)
@click.option("--backend", type=click.Choice(["scipy", "torch"]), default="scipy", show_default=True,
              help="scipy: sparse least squares; torch: L-BFGS on the same residual (--device cuda for a GPU).")
@click.option("--device", default="cpu", show_default=True, help="torch device for --backend torch.")
@click.option("--overwrite", is_flag=True, help="Replace OUTPUT if it exists.")
def fit_smpl_command(motion, output, fps, variant, body_model, num_betas, smoothness, max_evaluations, backend,
                     device, overwrite):
    """Fit SMPL to MOTION (.npy joints (T, 22, 3) or 263 features) and write OUTPUT.

    OUTPUT ``.pkl``: the AIST++ layout (smpl_poses, smpl_trans, smpl_scaling) at
    60 FPS (MOTION is resampled first), readable by ``motionkit convert aist++``;
    ``.npz``: the same keys at MOTION's rate plus betas and fps.
    """
    from motionkit.body import SMPL_MALE_REST_JOINTS, fit_smpl
    from motionkit.export import SmplParams, save_smpl_params
    from motionkit.export.motion_files import load_joint_motion, load_model_file
    from motionkit.features import resample
    from motionkit.skeleton import HML_JOINT_NAMES as names

    output = checked_output(output, overwrite=overwrite)
    if output.suffix not in (".pkl", ".npz"):
        raise click.ClickException(f"OUTPUT must end in .pkl (AIST++) or .npz, got {output.name}")
    joints = load_joint_motion(motion, variant=variant)
    model = None if body_model is None else load_model_file(body_model, skinning=False)
    out_fps = _AIST_FPS if output.suffix == ".pkl" else fps
    if out_fps != fps:
        joints = resample(joints, fps, out_fps, method="linear")
    result = fit_smpl(joints, rest_joints=SMPL_MALE_REST_JOINTS, body_model=model, num_betas=num_betas,
                      smoothness=smoothness, max_evaluations=max_evaluations, backend=backend, device=device)
    save_smpl_params(output, SmplParams(result.poses, result.translation, result.betas, out_fps))
    worst = int(np.argmax(result.joint_error_mm))
    click.echo(
        f"{Path(motion).name}: {len(joints)} frames at {out_fps:g} FPS, mean joint error "
        f"{result.mean_error_mm:.2f} mm (worst {names[worst]} {result.joint_error_mm[worst]:.2f} mm), "
        f"{result.frames_per_second:.0f} frames/s -> {output}", err=True)
    click.echo("per-joint error (mm): " + " ".join(f"{n}={e:.2f}" for n, e in zip(names, result.joint_error_mm)),
               err=True)
