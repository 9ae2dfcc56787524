"""Issue 10 #4 / #10 / #11 on the evaluation side: frozen poses score no beats, bad files are one-line errors."""

from __future__ import annotations

import os

import numpy as np
import pytest
from click.testing import CliRunner
from numpy.lib import format as npy_format

from motionkit.evaluation.dance import evaluate_dance
from motionkit.features import kinematic_beats, resample
from motionkit.features.stillness import MIN_BEAT_SPEED_RANGE, speed_range
from motionkit.metrics import beat_align_score
from motionkit_cli.main import cli


@pytest.fixture(scope="module")
def dance_60fps(test_data_dir):
    return np.load(test_data_dir / "dance" / "features.npz")["motion1"]  # (300, 24, 3) float32


def frozen_pose_20fps(dance_60fps, frames=120):
    return np.repeat(dance_60fps[:1], frames, axis=0).astype(np.float32)


def test_a_frozen_pose_resampled_to_60_fps_has_no_kinematic_beats(dance_60fps):
    # The reproduction of issue 10 #4: float32 20 -> 60 FPS interpolation jitter made ~190 "beats".
    frozen = resample(frozen_pose_20fps(dance_60fps), 20, 60, method="linear")
    assert speed_range(frozen) < MIN_BEAT_SPEED_RANGE
    for variant in ("bailando", "fact"):
        assert kinematic_beats(frozen, variant=variant).size == 0
    music = np.arange(10, frozen.shape[0] - 1, 20)
    assert beat_align_score(music, kinematic_beats(frozen), variant="bailando") < 0.01
    # The guard is what decides, whatever the interpolation leaves behind.
    jittered = frozen + np.random.default_rng(0).normal(0, 1e-7, frozen.shape).astype(np.float32)
    assert kinematic_beats(jittered, min_speed_range=0).size > 5
    assert kinematic_beats(jittered).size == 0


def test_real_motion_keeps_its_beats(dance_60fps, test_data_dir):
    reference = np.load(test_data_dir / "dance" / "beats.npz")
    assert speed_range(dance_60fps) > 50 * MIN_BEAT_SPEED_RANGE
    np.testing.assert_array_equal(kinematic_beats(dance_60fps), reference["motion1_beats_bailando"])


@pytest.fixture
def still_folders(tmp_path, dance_60fps):
    pred, music = tmp_path / "pred", tmp_path / "music"
    pred.mkdir()
    music.mkdir()
    frozen = frozen_pose_20fps(dance_60fps)
    near = frozen + np.random.default_rng(1).normal(0, 2e-5, frozen.shape).astype(np.float32)
    clips = {"frozen": frozen, "near_static": near, "dancing": dance_60fps[::3]}
    for name, joints in clips.items():
        np.save(pred / f"{name}.npy", joints)
        np.save(music / f"{name}.npy", np.arange(8, 3 * (len(joints) - 1), 20))
    return pred, music


def test_static_and_near_static_predictions_score_zero_and_are_flagged(still_folders):
    pred, music = still_folders
    result = evaluate_dance(pred, music_dir=music, fps=20, metrics=["bas"])
    bas = {row["id"]: row["bas"] for row in result["per_sequence"]}
    assert bas["frozen"] < 0.01 and bas["near_static"] < 0.01
    assert bas["dancing"] > 0.1
    note = result["info"]["static_predictions"]
    assert note.startswith("2 of 3 predictions barely move") and "frozen" in note and "near_static" in note
    assert "dancing" not in note
    for protocol in ("fact", "edge"):
        rows = evaluate_dance(pred, music_dir=music, fps=20, metrics=["bas"], protocol=protocol)["per_sequence"]
        assert all(row["bas"] < 0.01 for row in rows if row["id"] != "dancing")


def _runner_with_stderr_apart() -> CliRunner:
    # click >= 8.2 always keeps stderr apart (and has no mix_stderr); before, it is mixed in by default.
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:
        return CliRunner()


def test_the_terminal_is_told_about_still_predictions(still_folders):
    pred, music = still_folders
    out = _runner_with_stderr_apart().invoke(cli, ["eval", "--pred", str(pred), "--music", str(music),
                                                   "--metric", "bas"])
    assert out.exit_code == 0, out.output
    assert "warning: 2 of 3 predictions barely move" in out.stderr
    assert "static_predictions" in out.stdout  # and in the info block


def _header_only(path, shape, dtype="<f4"):
    with open(path, "wb") as handle:
        npy_format.write_array_header_1_0(handle, {"descr": dtype, "fortran_order": False, "shape": shape})
        handle.write(b"\x00" * 1024)


def _bad_pred(kind, path):
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "huge_header":
        _header_only(path, (10**9, 263))
    elif kind == "object":
        np.save(path, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "huge_values":
        np.save(path, np.full((30, 22, 3), 1e30))
    elif kind == "nan_features":
        features = np.zeros((30, 263), dtype=np.float32)
        features[5, 10] = np.nan
        np.save(path, features)


@pytest.mark.parametrize(
    "kind, where, message",
    [
        ("empty", "pred", "not a valid .npy file"),
        ("empty", "gt", "not a valid .npy file"),
        ("huge_header", "pred", "header claims shape (1000000000, 263)"),
        ("object", "gt", "holds dtype '|O'"),
        ("object", "pred", "holds dtype '|O'"),
        ("fifo", "pred", "not a regular file (a FIFO)"),
        ("fifo", "gt", "not a regular file (a FIFO)"),
        ("huge_values", "pred", "coordinates up to 1e+30; expected joint positions in metres"),
        ("nan_features", "pred", "contains NaN or inf"),
    ],
)
def test_bad_eval_inputs_are_one_line_errors_naming_the_file(tmp_path, dance_60fps, kind, where, message):
    pred, gt = tmp_path / "pred", tmp_path / "gt"
    pred.mkdir()
    gt.mkdir()
    for index in range(2):
        np.save(pred / f"good{index}.npy", dance_60fps[index::3])
        np.save(gt / f"ref{index}.npy", dance_60fps[index:])
    bad = (pred if where == "pred" else gt) / "zz_bad.npy"
    _bad_pred(kind, bad)
    out = CliRunner().invoke(cli, ["eval", "--pred", str(pred), "--gt", str(gt), "--metric", "fid_k"])
    assert out.exit_code == 1
    lines = out.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.output
    assert str(bad) in lines[0] and message in lines[0]
    assert lines[0].count(str(bad)) == 1
