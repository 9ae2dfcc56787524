"""``motionkit convert humanml3d``: rebuild HumanML3D from AMASS + HumanAct12 (see docs/converters.md)."""

from __future__ import annotations

import click

from .convert_cmd import _run

_folder = click.Path(exists=True, file_okay=False)


@click.command("humanml3d", short_help="AMASS SMPL-H + HumanAct12 + index.csv -> HumanML3D (20 FPS, mirrors).")
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--amass", "amass_root", type=_folder, required=True,
              help="AMASS root: <sub-dataset>/<subject>/*_poses.npz (SMPL-H release).")
@click.option("--humanact12", type=_folder, help="HumanAct12 joint files (*.npy, HumanML3D's pose_data/humanact12).")
@click.option("--index", "index_csv", type=click.Path(exists=True, dir_okay=False), required=True,
              help="HumanML3D's index.csv (source_path,start_frame,end_frame,new_name).")
@click.option("--texts", "texts_dir", type=_folder, required=True, help="HumanML3D's texts/ ({name}.txt).")
@click.option("--splits", "splits_dir", type=_folder, help="Folder of train.txt / val.txt / test.txt.")
@click.option("--body-models", type=_folder, required=True,
              help="SMPL-H models: {male,female}/model.npz or SMPLH_{MALE,FEMALE}.pkl.")
@click.option("--fix-downsampling", is_flag=True,
              help="Resample to 20 FPS by time instead of the reference's poses[::int(fps / 20)].")
@click.option("--fix-gender", is_flag=True,
              help="Decode bytes genders (the reference gives b'male' files the female model).")
@click.option("--fix-hands", is_flag=True, help="Pair finger k with finger k when mirroring 52 joints.")
@click.option("--no-mirror", is_flag=True, help="Leave out the mirrored copies M{name}.")
@click.option("--raw-joints", is_flag=True, help="Also write joints/ (T, 52, 3): the reference's joints/ folder.")
@click.option("--hands", "hand_features", is_flag=True,
              help="Also write new_joint_vecs_hands/ (T, 623): the 52-joint body + hands features (Motion-X).")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, help="Worker processes (default: all cores).")
@click.option("--overwrite", is_flag=True, help="Redo finished clips instead of skipping them.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bars.")
@click.option("--allow-empty-split", is_flag=True, help="Convert even when the train, val or test list would be empty.")
def convert_humanml3d(out_dir, amass_root, humanact12, index_csv, texts_dir, splits_dir, body_models,
                      fix_downsampling, fix_gender, fix_hands, no_mirror, raw_joints, hand_features, jobs, overwrite,
                      quiet, allow_empty_split):
    """AMASS (SMPL-H) + HumanAct12 + HumanML3D's index.csv/texts/splits -> OUT_DIR.

    Reproduces raw_pose_processing, motion_representation and cal_mean_variance
    of EricGuo5513/HumanML3D, quirks included (each --fix-* removes one).
    Writes new_joints/, new_joint_vecs/, texts/, Mean.npy/Std.npy (all clips,
    as the reference), the split lists, index.csv, errors.csv, manifest.json.
    Library errors become one line (cli/entry.py).
    """
    from motionkit.convert.humanml3d import humanml3d_conversion

    conversion = humanml3d_conversion(
        amass_root, out_dir, humanact12=humanact12, index=index_csv, texts=texts_dir, splits=splits_dir,
        body_models=body_models, fix_downsampling=fix_downsampling, fix_gender=fix_gender, mirror=not no_mirror,
        raw_joints=raw_joints, hands="fixed" if fix_hands else "humanml3d", hand_features=hand_features)
    _run(conversion, jobs=jobs, overwrite=overwrite, quiet=quiet, source="humanml3d",
         allow_empty_split=allow_empty_split)
