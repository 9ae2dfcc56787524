"""``motionkit export bvh | mesh``: a motion as a BVH file or as meshes (trimesh)."""

from __future__ import annotations

from pathlib import Path

import click

from .options import POSITIVE
from .output_paths import checked_output

_PARAM_SUFFIXES = (".pkl", ".npz")


@click.group()
def export() -> None:
    """Export motions to BVH or meshes."""


def _rest_and_params(motion: Path, body_model):
    """SMPL parameters of a .pkl/.npz and the rest joints of the body they pose."""
    from motionkit.body import SMPL_MALE_REST_JOINTS
    from motionkit.export import load_smpl_params
    from motionkit.export.motion_files import load_model_file

    params = load_smpl_params(motion)
    if body_model is None:
        return params, SMPL_MALE_REST_JOINTS
    model = load_model_file(body_model, skinning=False, num_pose_joints=params.poses.shape[1] // 3)
    return params, model.rest_joints(params.betas if len(params.betas) else None)


def _rate(motion: Path, option, recorded) -> float:
    """--fps, else the file's frame rate, else 20 FPS -- said on stderr, not silently."""
    if option is not None or recorded is not None:
        return option if option is not None else recorded
    click.echo(f"{motion.name}: no frame rate recorded; using 20 FPS (set --fps)", err=True)
    return 20.0


def _rotations_of_joints(motion: Path, variant: str, rotations: str):
    """Poses, translation and rest joints of a joint motion (.npy joints or 263)."""
    from motionkit.body import SMPL_MALE_REST_JOINTS, fit_smpl
    from motionkit.body.warm_start import hml263_warm_start
    from motionkit.export.motion_files import load_joint_motion

    joints = load_joint_motion(motion, variant=variant)
    if rotations == "ik":
        poses, trans = hml263_warm_start(joints, SMPL_MALE_REST_JOINTS)
        return poses, trans, SMPL_MALE_REST_JOINTS
    result = fit_smpl(joints, rest_joints=SMPL_MALE_REST_JOINTS)
    return result.poses, result.translation, result.rest_joints


@export.command("bvh")
@click.argument("motion", type=click.Path(dir_okay=False))
@click.argument("output", type=click.Path(dir_okay=False))
@click.option("--fps", type=POSITIVE, default=None,
              help="Frame rate (default: the file's, else 20 for joints / 263 features).")
@click.option("--rotations", type=click.Choice(["fit", "ik"]), default="fit", show_default=True,
              help="For joints / 263 input: fit SMPL, or the 263's IK rotations (swing only: no twist, "
                   "FK misses the joints by centimetres).")
@click.option("--variant", type=click.Choice(["humanml3d", "fixed"]), default="humanml3d", show_default=True)
@click.option("--body-model", type=click.Path(dir_okay=False),
              help="Model file for the offsets of SMPL parameters' shape.")
@click.option("--overwrite", is_flag=True)
def export_bvh(motion, output, fps, rotations, variant, body_model, overwrite):
    """Write MOTION (SMPL parameters .pkl/.npz, or joints / 263 .npy) as a 22-joint SMPL BVH."""
    from motionkit.export import write_bvh

    output = checked_output(output, overwrite=overwrite)
    motion = Path(motion)
    if motion.suffix in _PARAM_SUFFIXES:
        params, rest = _rest_and_params(motion, body_model)
        poses, trans, rate = params.poses, params.translation, _rate(motion, fps, params.fps)
    else:
        poses, trans, rest = _rotations_of_joints(motion, variant, rotations)
        rate = fps or 20.0
    write_bvh(output, poses, trans, rest, rate)
    click.echo(f"{motion.name}: {len(poses)} frames at {rate:g} FPS -> {output}", err=True)


@export.command("mesh")
@click.argument("motion", type=click.Path(dir_okay=False))
@click.argument("output", type=click.Path())
@click.option("--body-model", type=click.Path(dir_okay=False),
              help="SMPL / SMPL-H / SMPL-X file (.pkl/.npz) for body meshes; without it a skeleton mesh.")
@click.option("--format", "file_format", type=click.Choice(["glb", "obj", "ply"]), default="glb", show_default=True,
              help="glb: OUTPUT is one scene file (one node per frame); obj/ply: OUTPUT is a folder of frames.")
@click.option("--fps", type=POSITIVE, default=None, help="Frame rate (default: the file's, else 20).")
@click.option("--variant", type=click.Choice(["humanml3d", "fixed"]), default="humanml3d", show_default=True)
@click.option("--overwrite", is_flag=True)
def export_mesh(motion, output, body_model, file_format, fps, variant, overwrite):
    """Write meshes of MOTION: SMPL bodies from parameters + --body-model, else capsules and spheres."""
    from motionkit.export.mesh import write_glb, write_mesh_sequence

    motion = Path(motion)
    vertices, faces, rate = _meshes_of(motion, body_model, variant, fps)
    if file_format == "glb":
        write_glb(checked_output(output, overwrite=overwrite), vertices, faces, fps=rate)
    else:
        folder = Path(output)
        if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
            raise click.ClickException(f"{folder} must be a folder (not a file or a link)")
        for frame in range(len(vertices)):
            checked_output(folder / f"{motion.stem}_{frame:05d}.{file_format}", overwrite=overwrite)
        write_mesh_sequence(folder, motion.stem, vertices, faces, file_format=file_format)
    click.echo(f"{motion.name}: {len(vertices)} frames, {vertices.shape[1]} vertices each -> {output}", err=True)


def _meshes_of(motion: Path, body_model, variant: str, fps):
    """Vertices (T, V, 3), faces and frame rate of the meshes to write."""
    from motionkit.body import SMPL_MALE_REST_JOINTS, smplx_body_joints
    from motionkit.export import load_smpl_params
    from motionkit.export.mesh import body_meshes, skeleton_meshes
    from motionkit.export.motion_files import load_joint_motion, load_model_file

    if motion.suffix in _PARAM_SUFFIXES:
        params = load_smpl_params(motion)
        rate = _rate(motion, fps, params.fps)
        if body_model is None:  # the first 22 joints of any SMPL-family pose, on the SMPL MALE skeleton
            joints = smplx_body_joints(params.poses, rest_joints=SMPL_MALE_REST_JOINTS, translation=params.translation)
            return (*skeleton_meshes(joints), rate)
        model = load_model_file(body_model, skinning=True, num_pose_joints=params.poses.shape[1] // 3)
        vertices, faces = body_meshes(model, params.poses, betas=params.betas, translation=params.translation)
        return vertices, faces, rate
    if body_model is not None:
        raise click.ClickException(
            "--body-model needs SMPL parameters (.pkl/.npz); fit joints first: motionkit fit smpl")
    return (*skeleton_meshes(load_joint_motion(motion, variant=variant)), fps or 20.0)
