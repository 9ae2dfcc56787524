"""``motionkit fit smpl``: SMPL parameters of a joint motion (or of 263 features)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .options import NON_NEGATIVE, POSITIVE
from .output_paths import checked_output

#: AIST++ pickles hold 60 FPS motion (``motionkit convert aist++`` expects it).
_AIST_FPS = 60.0
#: Frames with a joint further off than this are counted and listed in every report (mm).
GLITCH_MM = 10.0
#: Frame ranges listed on the terminal (the JSON report lists them all).
_SHOWN_RANGES = 8


def _ranges_text(ranges) -> str:
    shown = [f"{a}-{b}" if a != b else f"{a}" for a, b in ranges[:_SHOWN_RANGES]]
    more = f", ... ({len(ranges) - _SHOWN_RANGES} more)" if len(ranges) > _SHOWN_RANGES else ""
    return ", ".join(shown) + more


def _report(result, *, motion, output, fps, out_fps, max_error, written: bool) -> dict:
    """The JSON report of one fit (errors at the fitted frames, which are MOTION's frames)."""
    from motionkit.body import frame_ranges
    from motionkit.skeleton import HML_JOINT_NAMES as names

    frame, joint = result.worst
    above = result.frames_above(GLITCH_MM)
    return {
        "motion": str(motion), "output": str(output), "written": written, "frames": len(result.poses),
        "fps": fps, "output_fps": out_fps,
        "worst_error_mm": result.worst_error_mm, "worst_frame": frame, "worst_joint": names[joint],
        "mean_error_mm": result.mean_error_mm,
        f"frames_above_{GLITCH_MM:g}mm": int(len(above)),
        f"ranges_above_{GLITCH_MM:g}mm": [list(r) for r in frame_ranges(above)],
        "max_error_mm": max_error,
        "per_joint_mean_mm": dict(zip(names, map(float, result.joint_error_mm))),
        "per_joint_worst_mm": dict(zip(names, map(float, result.errors_mm.max(axis=0)))),
        "refined_frames": result.refined_frames, "frames_per_second": result.frames_per_second,
        "betas": [float(b) for b in result.betas],
    }


def _echo_summary(report: dict) -> None:
    key = f"{GLITCH_MM:g}mm"
    ranges = report[f"ranges_above_{key}"]
    click.echo(
        f"{Path(report['motion']).name}: {report['frames']} frames at {report['fps']:g} FPS, worst frame-joint "
        f"error {report['worst_error_mm']:.2f} mm (frame {report['worst_frame']}, {report['worst_joint']}), "
        f"mean joint error {report['mean_error_mm']:.3f} mm, {report[f'frames_above_{key}']} frames above "
        f"{GLITCH_MM:g} mm{' (' + _ranges_text(ranges) + ')' if ranges else ''}, "
        f"{report['frames_per_second']:.0f} frames/s "
        f"{'-> ' + report['output'] if report['written'] else '(' + report['output'] + ' not written)'}", err=True)
    click.echo("per-joint mean / worst error (mm): " + " ".join(
        f"{name}={mean:.2f}/{report['per_joint_worst_mm'][name]:.2f}"
        for name, mean in report["per_joint_mean_mm"].items()), err=True)


def _warn_or_fail(report: dict, max_error) -> None:
    key = f"{GLITCH_MM:g}mm"
    count, ranges = report[f"frames_above_{key}"], report[f"ranges_above_{key}"]
    where = f"worst {report['worst_error_mm']:.1f} mm at frame {report['worst_frame']} ({report['worst_joint']})"
    if max_error is not None and report["worst_error_mm"] > max_error:
        raise click.ClickException(
            f"{where} exceeds --max-error {max_error:g} mm ({count} frames above {GLITCH_MM:g} mm"
            f"{': ' + _ranges_text(ranges) if ranges else ''}); {report['output']} was not written")
    if count:
        hint = "" if report["betas"] else " (a body of other proportions? --body-model with --num-betas fits the shape)"
        click.echo(f"warning: {count} frames have a joint more than {GLITCH_MM:g} mm off the input "
                   f"(frames {_ranges_text(ranges)}); {where}{hint}", err=True)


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
@click.option("--smoothness", type=NON_NEGATIVE, default=None,
              help="Deprecated, no effect: the fit is per frame (docs/export.md).")
@click.option("--max-evaluations", type=click.IntRange(min=0), default=10, show_default=True,
              help="Newton steps at most on each frame the closed-form IK leaves more than 0.01 mm off.")
@click.option("--max-error", type=NON_NEGATIVE, default=None,
              help="Fail (exit 1, OUTPUT not written) when a frame-joint error exceeds this many mm.")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True,
              help="json: the report (worst frame-joint error, frames above 10 mm and their ranges, ...) "
                   "on stdout.")
@click.option("--backend", type=click.Choice(["numpy", "torch", "scipy"]), default="numpy", show_default=True,
              help="numpy: closed-form IK + batched Newton steps; torch: the same on torch tensors "
                   "(--device cuda for a GPU); scipy: former name of numpy.")
@click.option("--device", default="cpu", show_default=True, help="torch device for --backend torch.")
@click.option("--overwrite", is_flag=True, help="Replace OUTPUT if it exists.")
def fit_smpl_command(motion, output, fps, variant, body_model, num_betas, smoothness, max_evaluations, max_error,
                     fmt, backend, device, overwrite):
    """Fit SMPL to MOTION (.npy joints (T, 22, 3) or 263 features) and write OUTPUT.

    OUTPUT ``.pkl``: the AIST++ layout (smpl_poses, smpl_trans, smpl_scaling) at
    60 FPS (the fit at MOTION's rate, its rotations slerped to 60 FPS),
    readable by ``motionkit convert aist++``; ``.npz``: the same keys at
    MOTION's rate plus betas and fps.  Errors are reported at MOTION's frames;
    a warning lists the frames with a joint more than 10 mm off.
    """
    from motionkit.body import SMPL_MALE_REST_JOINTS, fit_smpl
    from motionkit.body.pose_resample import resample_smpl_params
    from motionkit.export import SmplParams, save_smpl_params
    from motionkit.export.motion_files import load_joint_motion, load_model_file

    output = checked_output(output, overwrite=overwrite)
    if output.suffix not in (".pkl", ".npz"):
        raise click.ClickException(f"OUTPUT must end in .pkl (AIST++) or .npz, got {output.name}")
    if smoothness is not None:
        click.echo("warning: --smoothness has no effect any more: the fit is per frame (docs/export.md)", err=True)
    joints = load_joint_motion(motion, variant=variant)
    model = None if body_model is None else load_model_file(body_model, skinning=False)
    result = fit_smpl(joints, rest_joints=SMPL_MALE_REST_JOINTS, body_model=model, num_betas=num_betas,
                      max_evaluations=max_evaluations, backend=backend, device=device)
    out_fps = _AIST_FPS if output.suffix == ".pkl" else fps
    failed = max_error is not None and result.worst_error_mm > max_error
    report = _report(result, motion=motion, output=output, fps=fps, out_fps=out_fps, max_error=max_error,
                     written=not failed)
    if fmt == "json":
        click.echo(json.dumps(report, indent=2))
    else:
        _echo_summary(report)
    _warn_or_fail(report, max_error)
    poses, translation = result.poses, result.translation
    if out_fps != fps:
        poses, translation = resample_smpl_params(poses, translation, fps, out_fps)
    save_smpl_params(output, SmplParams(poses, translation, result.betas, out_fps))
