"""`motionkit features to-hml263 / to-joints` on real folders."""

import numpy as np
import pytest
from click.testing import CliRunner

import synthetic_motions
from motionkit.features import hml263_to_joints, joints_to_hml263, resample
from motionkit_cli.main import cli


@pytest.fixture
def joints_dir(tmp_path):
    folder = tmp_path / "joints"
    folder.mkdir()
    for name, motion in [("walk", synthetic_motions.walking()), ("jump", synthetic_motions.jumping())]:
        np.save(folder / f"{name}.npy", motion.astype(np.float32))
    return folder


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_to_hml263_and_back(tmp_path, joints_dir, jobs):
    runner = CliRunner()
    result = runner.invoke(cli, ["features", "to-hml263", str(joints_dir), str(tmp_path / "vecs"), "--jobs", jobs])
    assert result.exit_code == 0, result.output
    for name in ("walk", "jump"):
        expected = joints_to_hml263(np.load(joints_dir / f"{name}.npy"))
        np.testing.assert_array_equal(np.load(tmp_path / "vecs" / f"{name}.npy"), expected)
    result = runner.invoke(cli, ["features", "to-joints", str(tmp_path / "vecs"), str(tmp_path / "back")])
    assert result.exit_code == 0, result.output
    np.testing.assert_array_equal(
        np.load(tmp_path / "back" / "walk.npy"), hml263_to_joints(np.load(tmp_path / "vecs" / "walk.npy"))
    )
    assert not list((tmp_path / "vecs").glob(".*tmp"))  # no temporary files left behind


def test_resume_skips_existing_and_overwrite_redoes(tmp_path, joints_dir):
    runner = CliRunner()
    out = tmp_path / "vecs"
    runner.invoke(cli, ["features", "to-hml263", str(joints_dir), str(out), "-j", "1"])
    (out / "walk.npy").write_bytes(b"user data")
    result = runner.invoke(cli, ["features", "to-hml263", str(joints_dir), str(out), "-j", "1"])
    assert result.exit_code == 0 and "0 converted, 2 already done" in result.output
    assert (out / "walk.npy").read_bytes() == b"user data"
    result = runner.invoke(cli, ["features", "to-hml263", str(joints_dir), str(out), "-j", "1", "--overwrite"])
    assert "2 converted" in result.output
    assert np.load(out / "walk.npy").shape == (119, 263)


def test_input_fps_resamples_to_20(tmp_path, joints_dir):
    motion = synthetic_motions.walking(n_frames=121)
    np.save(joints_dir / "walk.npy", resample(motion, 20, 60))
    result = CliRunner().invoke(
        cli, ["features", "to-hml263", str(joints_dir), str(tmp_path / "v"), "--input-fps", "60", "-j", "1"]
    )
    assert result.exit_code == 0, result.output
    np.testing.assert_allclose(np.load(tmp_path / "v" / "walk.npy"), joints_to_hml263(motion), atol=1e-5)


def test_bad_files_are_reported_and_the_rest_converts(tmp_path, joints_dir):
    np.save(joints_dir / "cm.npy", synthetic_motions.walking() * 100)
    (joints_dir / "broken.npy").write_bytes(b"not an array")
    result = CliRunner().invoke(cli, ["features", "to-hml263", str(joints_dir), str(tmp_path / "v"), "-j", "1"])
    assert result.exit_code == 1
    assert "cm.npy" in result.output and "centimetres" in result.output and "broken.npy" in result.output
    assert sorted(p.name for p in (tmp_path / "v").glob("*.npy")) == ["jump.npy", "walk.npy"]


def test_refuses_to_write_into_the_input_folder(joints_dir):
    result = CliRunner().invoke(cli, ["features", "to-hml263", str(joints_dir), str(joints_dir)])
    assert result.exit_code != 0 and "must differ" in result.output


def test_console_entry_point_exits_non_zero_on_failures(tmp_path, joints_dir):
    from motionkit_cli.main import main

    np.save(joints_dir / "flat.npy", np.zeros((3, 4)))
    with pytest.raises(SystemExit) as excinfo:
        main(["features", "to-hml263", str(joints_dir), str(tmp_path / "v"), "-j", "1"])
    assert excinfo.value.code == 1


@pytest.mark.parametrize("threshold", ["-1", "0"])
def test_a_threshold_that_is_not_positive_is_a_usage_error_before_any_file(tmp_path, joints_dir, threshold):
    result = CliRunner().invoke(cli, ["features", "to-hml263", str(joints_dir), str(tmp_path / "vecs"),
                                      "--feet-threshold", threshold])
    assert result.exit_code == 2
    assert f"Invalid value for '--feet-threshold': {float(threshold)} is not in the range x>0.0." in result.output
    assert not (tmp_path / "vecs").exists()
