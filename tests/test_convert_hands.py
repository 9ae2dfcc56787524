"""``convert humanml3d --hands`` and ``convert beat --hands``: the 623 body + hands features beside the 263."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit.features import body_channels, joints_to_features, mean_std, resample
from motionkit.features.mirror import mirror_features, mirror_joints
from motionkit.skeleton_spec import BODY_HANDS52
from motionkit_cli.main import cli
from independent_fk import reference_fk
from test_convert_beat2 import CLIPS, beat_root, smplx_model_file  # noqa: F401  (fixtures)


@pytest.fixture(scope="module")
def hml_hands(test_data_dir, tmp_path_factory):
    inputs = test_data_dir / "humanml3d_build" / "inputs"
    out = tmp_path_factory.mktemp("hands") / "out"
    args = ["convert", "humanml3d", str(out), "--amass", str(inputs / "amass"), "--index", str(inputs / "index.csv"),
            "--texts", str(inputs / "texts"), "--splits", str(inputs / "splits"), "--body-models",
            str(inputs / "body_models"), "-j", "1", "-q", "--raw-joints", "--hands"]
    result = CliRunner().invoke(cli, args)
    return out, result


def test_humanml3d_hands_are_the_623_of_the_52_joints_and_their_body_is_the_263(hml_hands):
    out, result = hml_hands
    names = sorted(p.stem for p in (out / "new_joint_vecs_hands").glob("*.npy"))
    originals = [n for n in names if not n.startswith("M")]
    assert originals and len(names) == 2 * len(originals), result.output
    for name in originals:
        hands = np.load(out / "new_joint_vecs_hands" / f"{name}.npy")
        raw = np.load(out / "joints" / f"{name}.npy")  # (T, 52, 3): the reference's joints/, stored as float32
        np.testing.assert_allclose(hands, joints_to_features(raw, BODY_HANDS52), atol=5e-4, rtol=0)
        np.testing.assert_array_equal(hands[:, body_channels(BODY_HANDS52)],
                                      np.load(out / "new_joint_vecs" / f"{name}.npy"))
        assert np.load(out / "new_joints_hands" / f"{name}.npy").shape == (len(hands), 52, 3)
        # The mirror's hands pair finger k with finger k, whatever --fix-hands says about joints/.
        mirrored = np.load(out / "new_joint_vecs_hands" / f"M{name}.npy")
        np.testing.assert_allclose(mirrored, joints_to_features(mirror_joints(raw, hands="fixed"), BODY_HANDS52),
                                   atol=5e-4, rtol=0)
        np.testing.assert_array_equal(mirrored[:, body_channels(BODY_HANDS52)],
                                      np.load(out / "new_joint_vecs" / f"M{name}.npy"))
    manifest = json.loads((out / "manifest.json").read_text())
    assert "BODY_HANDS52" in json.dumps(manifest)


def test_the_data_reader_reads_the_hands_folder_with_its_own_statistics(hml_hands):
    from motionkit.data import ConvertedFolder, MotionWindows, training_std
    from motionkit.features import mean_std

    out, _ = hml_hands
    names = sorted(p.stem for p in (out / "new_joint_vecs_hands").glob("*.npy"))
    mean, std = mean_std([np.load(out / "new_joint_vecs_hands" / f"{n}.npy") for n in names], spec=BODY_HANDS52)
    np.testing.assert_array_equal(np.load(out / "Mean_hands.npy"), mean)  # HumanML3D: every clip
    np.testing.assert_array_equal(np.load(out / "Std_hands.npy"), std)
    folder = ConvertedFolder(out, hands=True)
    assert folder.dim == 623 and folder.skeleton is BODY_HANDS52
    assert folder.load_joints(names[0]).shape[1:] == (52, 3)
    windows = MotionWindows(folder, split="all", feat_bias=5.0, allow_missing_text=True)
    window = windows.item(0, np.random.default_rng(0))
    assert window.motion.shape == (196, 623)
    biased = training_std(std, feat_bias=5.0)
    np.testing.assert_array_equal(biased[[0, 3, 619, 622]], std[[0, 3, 619, 622]] / np.float32(5.0))
    np.testing.assert_array_equal(biased[4:619], std[4:619])
    # The 263 of the same folder is read as before.
    assert ConvertedFolder(out).dim == 263


def test_beat_hands_need_the_smplx_model(beat_root, tmp_path):  # noqa: F811
    result = CliRunner().invoke(cli, ["convert", "beat", str(beat_root), str(tmp_path / "out"), "-j", "1", "-q",
                                      "--no-audio", "--hands"])
    assert result.exit_code == 1
    assert "--hands needs --body-model" in result.output and "Traceback" not in result.output


def test_beat_hands_are_smplx_fk_of_all_55_joints(beat_root, smplx_model_file, tmp_path):  # noqa: F811
    path, model = smplx_model_file
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["convert", "beat", str(beat_root), str(out), "-j", "1", "-q", "--no-audio",
                                      "--body-model", str(path), "--hands", "--mirror"])
    # The fixture's broken files fail by name (exit 1); every good clip is checked below.
    assert result.exit_code in (0, 1) and "Traceback" not in result.output, result.output
    rest = model["J_regressor"] @ model["v_template"]
    parents = model["kintree_table"][0].astype(np.int64)
    parents[0] = -1
    with open(out / "index.csv", newline="") as handle:
        index = list(csv.DictReader(handle))
    for clip in CLIPS:
        data = np.load(beat_root / "smplxflame_30" / f"{clip}.npz")
        betas = data["betas"]
        shaped = model["J_regressor"] @ (model["v_template"] + model["shapedirs"][:, :, :300] @ betas)
        joints55 = reference_fk(data["poses"].reshape(-1, 55, 3), shaped if betas.size else rest, parents, data["trans"])
        joints52 = np.concatenate([joints55[:, :22], joints55[:, 25:]], axis=1)
        hands = np.load(out / "new_joint_vecs_hands" / f"{clip}.npy")
        np.testing.assert_allclose(hands, joints_to_features(resample(joints52, 30, 20), BODY_HANDS52), atol=2e-4)
        np.testing.assert_array_equal(hands[:, body_channels(BODY_HANDS52)],
                                      np.load(out / "new_joint_vecs" / f"{clip}.npy"))
        np.testing.assert_array_equal(np.load(out / "new_joint_vecs_hands" / f"M{clip}.npy"),
                                      mirror_features(hands, BODY_HANDS52))
        joints52_20 = resample(joints52, 30, 20)
        slices = [row for row in index if row["sequence"] == clip and row["kind"] == "slice"]
        assert slices, f"{clip}: no training slice"
        for row in slices:  # each slice's hands are its own frames' representation, like its 263
            start, end = int(row["frame_start"]), int(row["frame_end"])
            sliced = np.load(out / "new_joint_vecs_hands" / f"{row['id']}.npy")
            np.testing.assert_allclose(sliced, joints_to_features(joints52_20[start:end + 1], BODY_HANDS52),
                                       atol=2e-4)
            np.testing.assert_array_equal(sliced[:, body_channels(BODY_HANDS52)],
                                          np.load(out / "new_joint_vecs" / f"{row['id']}.npy"))
            np.testing.assert_array_equal(np.load(out / "new_joint_vecs_hands" / f"M{row['id']}.npy"),
                                          mirror_features(sliced, BODY_HANDS52))
    # The hand statistics are those of the clips the training loaders read, as Mean.npy's are.
    train = (out / "train.txt").read_text().split()
    assert train and all("_slice" in clip_id for clip_id in train)
    mean, std = mean_std([np.load(out / "new_joint_vecs_hands" / f"{clip_id}.npy") for clip_id in train],
                         spec=BODY_HANDS52)
    np.testing.assert_array_equal(np.load(out / "Mean_hands.npy"), mean)
    np.testing.assert_array_equal(np.load(out / "Std_hands.npy"), std)


def test_convert_kit_reproduces_text_to_motion_and_refuses_a_missing_target(tmp_path, humanml3d_dir):
    from skeleton_motions import kit_motions

    from motionkit.features import features_to_joints, mean_std
    from motionkit.skeleton_spec import KIT21, with_target

    motions = kit_motions(np.load(humanml3d_dir / "joints" / "000021.npy"))
    root = tmp_path / "kit_mocap_dataset"
    (root / "joints").mkdir(parents=True)
    np.save(root / "joints" / "03950_gt.npy", motions["kit000021"].astype(np.float32))
    np.save(root / "joints" / "00012_gt.npy", motions["kit_turning"].astype(np.float32))
    np.save(root / "joints" / "00013_gt.npy", motions["kit_turning"][:, :20])  # too few joints
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["convert", "kit", str(root), str(out), "-q"])
    assert result.exit_code == 1 and "00013_gt.npy: expected KIT joints (T, 21, 3)" in result.output
    spec = with_target(KIT21, motions["kit000021"].astype(np.float32))
    features = np.load(out / "new_joint_vecs" / "00012.npy")
    np.testing.assert_array_equal(features, joints_to_features(motions["kit_turning"].astype(np.float32), spec))
    assert features.shape[1] == 251
    np.testing.assert_allclose(np.load(out / "new_joints" / "00012.npy"), features_to_joints(features, spec),
                               rtol=0, atol=1e-3)
    mean, std = mean_std([np.load(out / "new_joint_vecs" / f"{n}.npy") for n in ("00012", "03950")], spec=spec)
    np.testing.assert_array_equal(np.load(out / "Mean.npy"), mean)
    np.testing.assert_array_equal(np.load(out / "Std.npy"), std)
    from motionkit.data import ConvertedFolder

    folder = ConvertedFolder(out, fps=12.5)  # KIT-ML: 251 channels, 21 joints in mm, 12.5 FPS
    assert folder.dim == 251 and folder.load_joints("00012").shape[1:] == (21, 3)
    assert folder.split_ids("all") == ["00012", "03950"]
    # A rerun keeps what is there; without 03950_gt the target must be named.
    again = CliRunner().invoke(cli, ["convert", "kit", str(root), str(out), "-q"])
    assert "0 converted, 2 already done" in again.output
    (root / "joints" / "03950_gt.npy").unlink()
    missing = CliRunner().invoke(cli, ["convert", "kit", str(root), str(tmp_path / "out2"), "-q"])
    assert missing.exit_code == 1 and "--target FILE" in missing.output and "Traceback" not in missing.output
