"""``motionkit convert humanml3d`` against the HumanML3D reference notebooks run on the same inputs.

Inputs and reference outputs: tests/data/humanml3d_build/ (README there says how
they were produced: the notebooks' own cells, the repository's vendored
human_body_prior BodyModel, synthetic SMPL-H model files).
"""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from cli.main import cli
from motionkit.convert.amass import SmplhModels, amass_joints, model_gender, read_amass
from motionkit.convert.humanml3d import IndexRow, amass_clip, clip_source_frames, read_index_csv
from motionkit.convert.runner import InputError

EYES = "Eyes_Japan_Dataset/aita/walk-01-normal-aita_poses.npz"
SSM = "SSM_synced/20160330_03333/punch_kick_sync_poses.npz"
HDM05 = "MPI_HDM05/bk/HDM_bk_01-01_01_120_poses.npz"
TRANSITIONS = "Transitions_mocap/mazen_c3d/jump_walk_poses.npz"


@pytest.fixture(scope="module")
def build_dir(test_data_dir):
    return test_data_dir / "humanml3d_build"


@pytest.fixture(scope="module")
def reference(build_dir):
    with np.load(build_dir / "reference_outputs.npz") as archive:
        return {key: archive[key] for key in archive.files}


def _inputs(build_dir, tmp_path, *, copy: bool = False):
    source = build_dir / "inputs"
    if copy:
        shutil.copytree(source, tmp_path / "inputs")
        source = tmp_path / "inputs"
    return source


def _convert(inputs, out, *extra):
    args = ["convert", "humanml3d", str(out), "--amass", str(inputs / "amass"), "--humanact12",
            str(inputs / "humanact12"), "--index", str(inputs / "index.csv"), "--texts", str(inputs / "texts"),
            "--splits", str(inputs / "splits"), "--body-models", str(inputs / "body_models"), "-j", "1", "-q",
            *extra]
    return CliRunner().invoke(cli, args)


@pytest.fixture(scope="module")
def converted(build_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("hml") / "out"
    result = _convert(build_dir / "inputs", out, "--raw-joints")
    assert result.exit_code == 0, result.output
    return out


def test_joints_features_and_statistics_equal_the_reference(converted, reference):
    names = sorted(key.split("/")[1] for key in reference if key.startswith("new_joint_vecs/"))
    assert len(names) == 22 and "M000000" in names  # 9 AMASS + 2 HumanAct12 clips, and their mirrors
    errors = {"joints": 0.0, "new_joints": 0.0, "new_joint_vecs": 0.0}
    for name in names:
        for folder in errors:
            expected = reference[f"{folder}/{name}"]
            actual = np.load(converted / folder / f"{name}.npy")[:, : expected.shape[1]]
            assert actual.shape == expected.shape, (folder, name)
            errors[folder] = max(errors[folder], float(np.abs(actual - expected).max()))
    # float32 torch in the reference vs float64 here (docs/converters.md states the measured values)
    assert errors["joints"] < 2e-6
    assert errors["new_joints"] < 1e-5
    assert errors["new_joint_vecs"] < 1e-4
    for name in ("Mean", "Std"):
        np.testing.assert_allclose(np.load(converted / f"{name}.npy"), reference[name], rtol=0, atol=1e-5)


def test_mirrored_captions_splits_and_manifest(converted, build_dir):
    original = (build_dir / "inputs" / "texts" / "000004.txt").read_text()
    mirrored = (converted / "texts" / "M000004.txt").read_text()
    assert "turns left" in original and "turns right" in mirrored and "right/ADV" not in original
    assert mirrored.count("left") == original.count("right") and mirrored.count("right") == original.count("left")
    for split in ("train", "val", "test"):
        expected = set((build_dir / "inputs" / "splits" / f"{split}.txt").read_text().split())
        assert set((converted / f"{split}.txt").read_text().split()) == expected
    manifest = json.loads((converted / "manifest.json").read_text())
    assert manifest["statistics"]["from_split"] == "all"  # the reference uses every clip
    assert "index.csv" in manifest["inputs"] and "texts/000004.txt" in manifest["inputs"]
    assert EYES in manifest["inputs"] and "body_models/male/model.npz" in manifest["inputs"]


def test_rerun_resumes_every_clip(converted, build_dir):
    before = np.load(converted / "new_joint_vecs" / "000005.npy")
    result = _convert(build_dir / "inputs", converted, "--raw-joints")
    assert result.exit_code == 0, result.output
    assert "0 new, 22 resumed" in result.output
    np.testing.assert_array_equal(np.load(converted / "new_joint_vecs" / "000005.npy"), before)


def test_reference_downsampling_and_its_fix(build_dir):
    inputs = build_dir / "inputs"
    rows = {row.name: row for row in read_index_csv(inputs / "index.csv")}
    models = SmplhModels(inputs / "body_models")
    # 120 FPS: int(120 / 20) = 6 is exact, so the fix changes nothing.
    motion = read_amass((inputs / "amass" / HDM05).read_bytes())
    model = models.get(model_gender(motion.gender))
    np.testing.assert_allclose(amass_clip(motion, model, rows["000005"], fix_downsampling=True),
                               amass_clip(motion, model, rows["000005"]), atol=1e-12)
    # 59.94 FPS: the reference keeps every 2nd frame (29.97 FPS labelled 20 FPS).
    motion = read_amass((inputs / "amass" / SSM).read_bytes())
    model = models.get(model_gender(motion.gender))
    row = rows["000002"]
    reference = amass_clip(motion, model, row)
    fixed = amass_clip(motion, model, row, fix_downsampling=True)
    window = (row.end_frame - row.start_frame) * 2 / 59.94  # seconds the reference clip spans
    assert len(reference) == 20 and len(fixed) == round(window * 20)
    np.testing.assert_allclose(fixed[0], reference[0], atol=1e-12)  # same first instant (source frame 10)
    # every fixed frame lies on the source trajectory at t = k / 20 s: frame 3 is at source frame 10 + 3 * 2.997
    frames = clip_source_frames(row, len(motion.poses), motion.fps, fix_downsampling=True)
    np.testing.assert_allclose(frames[:2], [10.0, 10.0 + 59.94 / 20])


def test_bytes_gender_reference_rule_and_fix(build_dir, tmp_path):
    inputs = build_dir / "inputs"
    raw = (inputs / "amass" / TRANSITIONS).read_bytes()
    motion = read_amass(raw)
    assert motion.gender == b"male"
    assert model_gender(motion.gender) == "female"  # numpy: b'male' == 'male' is False
    assert model_gender(motion.gender, rule="fixed") == "male"
    assert model_gender("neutral") == "female" and model_gender(" Neutral ", rule="fixed") == "neutral"
    with pytest.raises(InputError, match="unknown gender"):
        model_gender(b"robot", rule="fixed")
    # The fixed rule gives exactly what a str 'male' file gets.
    with np.load(inputs / "amass" / TRANSITIONS) as archive:
        members = {key: archive[key] for key in archive.files}
    np.savez(tmp_path / "str_male.npz", **{**members, "gender": np.array("male")})
    as_str = read_amass(tmp_path / "str_male.npz")
    models = SmplhModels(inputs / "body_models")
    np.testing.assert_array_equal(amass_joints(motion, models.get(model_gender(motion.gender, rule="fixed"))),
                                  amass_joints(as_str, models.get(model_gender(as_str.gender))))


def test_key_spellings_of_real_files(build_dir, tmp_path):
    path = build_dir / "inputs" / "amass" / EYES
    with np.load(path) as archive:
        members = {key: archive[key] for key in archive.files}
    renamed = dict(members)
    renamed["mocap_frame_rate"] = renamed.pop("mocap_framerate")
    renamed["transl"] = renamed.pop("trans")
    np.savez(tmp_path / "renamed.npz", **renamed)
    a, b = read_amass(path), read_amass(tmp_path / "renamed.npz")
    assert a.fps == b.fps == 250.0
    np.testing.assert_array_equal(a.trans, b.trans)
    np.savez(tmp_path / "smplx.npz", **{**members, "poses": np.zeros((5, 165))})
    with pytest.raises(InputError, match="SMPL-X"):
        read_amass(tmp_path / "smplx.npz")
    np.savez(tmp_path / "nofps.npz", **{k: v for k, v in members.items() if k != "mocap_framerate"})
    with pytest.raises(InputError, match="no frame rate member"):
        read_amass(tmp_path / "nofps.npz")


def test_real_amass_files(amass_dir, build_dir):
    models = SmplhModels(build_dir / "inputs" / "body_models")  # synthetic model, real motion
    sample = read_amass(amass_dir / "amass_sample_smplh.npz")
    dmpl = read_amass((amass_dir / "dmpl_sample.npz").read_bytes())
    assert sample.gender == "female" and dmpl.gender == b"female" and dmpl.fps == pytest.approx(120.00004577636719)
    assert sample.poses.shape == (500, 156) and dmpl.poses.shape == (235, 156)
    row = IndexRow(2, "./pose_data/MPI_Limits/x.npy", 0, 19, "x")  # 1 s trim, then 19 frames
    joints = amass_clip(dmpl, models.get(model_gender(dmpl.gender)), row)
    assert joints.shape == (19, 52, 3)
    # int(120.00004 / 20) = 6: frame k of the clip is source frame 6 * (20 + k)
    direct = amass_joints(dmpl, models.get("female"), frames=[6 * 20, 6 * 38])
    direct[..., 0] *= -1
    np.testing.assert_allclose(joints[[0, -1]], direct, atol=1e-12)


def test_bad_inputs_are_named_and_the_rest_converts(build_dir, tmp_path):
    inputs = _inputs(build_dir, tmp_path, copy=True)
    (inputs / "amass" / EYES).write_bytes(b"PK\x03\x04 not really a zip")  # corrupt AMASS file
    shutil.rmtree(inputs / "body_models" / "male")  # KIT (male) clips lose their model
    lines = (inputs / "index.csv").read_text().splitlines()
    lines.append("./pose_data/CMU/99/missing_poses.npy,0,20,000011.npy")
    lines.append("./pose_data/TotalCapture/s1/acting1_poses.npy,10,400,000012.npy")
    (inputs / "index.csv").write_text("\n".join(lines) + "\n")
    (inputs / "texts" / "000011.txt").write_text("a person waits#a/DET person/NOUN wait/VERB#0.0#0.0\n")
    (inputs / "texts" / "000012.txt").write_text("a person waits#a/DET person/NOUN wait/VERB#0.0#0.0\n")
    out = tmp_path / "out"
    result = _convert(inputs, out)
    assert result.exit_code == 1
    with open(out / "errors.csv", newline="") as handle:
        errors = {row["id"]: row["error"] for row in csv.DictReader(handle)}
    assert "not a valid .npz archive" in errors["000004"] and EYES in errors["000004"]
    assert "no SMPL-H body model for gender 'male'" in errors["000000"]
    assert "source ./pose_data/CMU/99/missing_poses.npy not found" in errors["000011"]
    assert "crops frames 10:400 but the source has 24 frames" in errors["000012"]
    assert errors.keys() == {"000000", "M000000", "000001", "M000001", "000004", "M000004", "000007",
                             "M000007", "000011", "M000011", "000012", "M000012"}
    converted = {p.stem for p in (out / "new_joint_vecs").glob("*.npy")}
    assert converted == {"000002", "000003", "000005", "000006", "000008", "000009", "000010"} | {
        "M000002", "M000003", "M000005", "M000006", "M000008", "M000009", "M000010"}
    assert (out / "Mean.npy").is_file()


def test_index_csv_errors(tmp_path):
    bad = tmp_path / "index.csv"
    bad.write_text("source_path,start_frame,end_frame\nx.npy,0,1\n")
    with pytest.raises(Exception, match="missing new_name"):
        read_index_csv(bad)
    bad.write_text("source_path,start_frame,end_frame,new_name\nx.npy,0,1,../evil.npy\n")
    with pytest.raises(Exception, match="bad or duplicated new_name"):
        read_index_csv(bad)
    bad.write_text("source_path,start_frame,end_frame,new_name\nx.npy,0,a,000001.npy\n")
    with pytest.raises(Exception, match="must be integers"):
        read_index_csv(bad)


def test_real_index_csv_rows_resolve(humanml3d_dir, tmp_path):
    from motionkit.convert.humanml3d import reference_trim_frames, resolve_source

    rows = read_index_csv(humanml3d_dir / "index.csv")
    assert len(rows) == 14616 and rows[0].name == "000000"
    amass, humanact12 = tmp_path / "amass", tmp_path / "ha12"
    (amass / "KIT" / "3").mkdir(parents=True)
    (amass / "KIT" / "3" / "kick_high_left02_poses.npz").write_bytes(b"")
    humanact12.mkdir()
    (humanact12 / "P11G01R02F1812T1847A0402.npy").write_bytes(b"")
    first, second = rows[0], rows[1]
    assert resolve_source(first.source_path, amass=amass, humanact12=humanact12) == (
        amass / "KIT" / "3" / "kick_high_left02_poses.npz", "KIT/3/kick_high_left02_poses.npz")
    assert second.is_humanact12 and resolve_source(second.source_path, amass=amass, humanact12=humanact12) == (
        humanact12 / "P11G01R02F1812T1847A0402.npy", "humanact12/P11G01R02F1812T1847A0402.npy")
    assert sum(row.is_humanact12 for row in rows) == 1191
    trims = {reference_trim_frames(row.source_path) for row in rows if not row.is_humanact12}
    assert trims == {0, 10, 20, 60}  # none, Transitions_mocap 0.5 s, TotalCapture/MPI_Limits 1 s, 3 s
    assert all(row.start_frame >= 0 and (row.end_frame > row.start_frame or row.is_humanact12) for row in rows)


def test_two_workers_give_identical_files(converted, build_dir, tmp_path):
    out = tmp_path / "out2"
    args = ["convert", "humanml3d", str(out), "--amass", str(build_dir / "inputs" / "amass"), "--humanact12",
            str(build_dir / "inputs" / "humanact12"), "--index", str(build_dir / "inputs" / "index.csv"),
            "--texts", str(build_dir / "inputs" / "texts"), "--splits", str(build_dir / "inputs" / "splits"),
            "--body-models", str(build_dir / "inputs" / "body_models"), "-j", "2", "-q", "--raw-joints"]
    assert CliRunner().invoke(cli, args).exit_code == 0
    for path in sorted(converted.glob("*/*.npy")) + [converted / "Mean.npy", converted / "Std.npy"]:
        relative = path.relative_to(converted)
        assert (out / relative).read_bytes() == path.read_bytes(), relative


def test_real_amass_file_end_to_end_with_the_fixes(amass_dir, build_dir, tmp_path):
    # The real bytes-gender, 120.00004-FPS file (DMPL and marker arrays included) in an AMASS layout,
    # posed with the synthetic SMPL-H model, through the CLI with every fix on.
    amass = tmp_path / "amass" / "MPI_Limits" / "03099"
    amass.mkdir(parents=True)
    shutil.copy(amass_dir / "dmpl_sample.npz", amass / "dmpl_sample_poses.npz")
    texts = tmp_path / "texts"
    texts.mkdir()
    (texts / "000000.txt").write_text("a person stretches the left arm#a/DET person/NOUN stretch/VERB the/DET "
                                      "left/ADJ arm/NOUN#0.0#0.0\n")
    index = tmp_path / "index.csv"
    index.write_text("source_path,start_frame,end_frame,new_name\n"
                     "./pose_data/MPI_Limits/03099/dmpl_sample_poses.npy,0,18,000000.npy\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, [
        "convert", "humanml3d", str(out), "--amass", str(tmp_path / "amass"), "--index", str(index), "--texts",
        str(texts), "--body-models", str(build_dir / "inputs" / "body_models"), "-j", "1", "-q",
        "--fix-downsampling", "--fix-gender", "--fix-hands", "--allow-empty-split"])  # no --splits: no list
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"]["fix_downsampling"] and manifest["options"]["fix_gender"]
    assert manifest["options"]["hands"] == "fixed"
    features = np.load(out / "new_joint_vecs" / "000000.npy")
    assert features.shape == (17, 263) and np.all(np.isfinite(features))
    assert np.load(out / "new_joint_vecs" / "M000000.npy").shape == (17, 263)
    assert "right/ADJ" in (out / "texts" / "M000000.txt").read_text()


def test_rerun_with_another_option_redoes_every_clip(converted, build_dir, tmp_path):
    """A done clip is resumed only for the same options: --fix-downsampling changes every 59.94-FPS clip."""
    out = tmp_path / "out"
    shutil.copytree(converted, out, symlinks=True)
    result = _convert(build_dir / "inputs", out, "--raw-joints", "--fix-downsampling")
    assert result.exit_code == 0, result.output
    assert "(22 new, 0 resumed)" in result.output
    row = {row.name: row for row in read_index_csv(build_dir / "inputs" / "index.csv")}["000002"]
    window = (row.end_frame - row.start_frame) * 2 / 59.94  # seconds the 59.94-FPS reference clip spans
    before, after = np.load(converted / "joints" / "000002.npy"), np.load(out / "joints" / "000002.npy")
    assert len(before) == 20 and len(after) == round(window * 20)
    np.testing.assert_array_equal(after[0], before[0])  # the same first instant (source frame 10)
    assert json.loads((out / "manifest.json").read_text())["options"]["fix_downsampling"] is True
