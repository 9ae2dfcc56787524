"""``evaluate_speech`` / ``motionkit eval --task speech``: the BEAT2 protocol against PantoMatrix's loop.

The reference numbers (``tests/data/speech/reference.json``, README there) come from
``evaluation_fn``'s steps run on the BEAT2-layout folder that :func:`make_beat2_corpus`
builds here, with the random SMPL-X-layout model and the random encoder weights.
"""

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit import ParameterError
from motionkit.body.face import face_vertices, load_face_model
from motionkit.body.lbs import lbs_vertices, load_skinning_model
from motionkit.evaluation.speech import evaluate_speech
from motionkit.evaluation.speech_inputs import read_joints, semantic_weights
from motionkit.synthetic import beat2_motion, gesture_positions, make_beat2_corpus, synthetic_smplx_model
from motionkit_cli.main import cli
from speech_cases import (PIPELINE_CLIPS, PREDICTION_EXTRA_FRAMES, PREDICTION_SEED_OFFSET, REFERENCE_JSON, SPEECH_WAV,
                          mean_speeds)

torch = pytest.importorskip("torch")


@pytest.fixture(scope="module")
def reference():
    with open(REFERENCE_JSON) as handle:
        return json.load(handle)


@pytest.fixture(scope="module")
def beat2(tmp_path_factory):
    """The reference run's folders: BEAT2 ground truth, SMPL-X predictions, model, mean speeds, FGD weights."""
    from speech_random_encoder import load_layout, random_state

    from motionkit.skeleton import SMPLX_PARENTS
    from motionkit.speech.networks import SkeletonEncoder

    root = tmp_path_factory.mktemp("beat2")
    make_beat2_corpus(root / "gt", PIPELINE_CLIPS, SPEECH_WAV)
    (root / "pred").mkdir()
    for name, seed, frames in PIPELINE_CLIPS:
        np.savez(root / "pred" / f"{name}.npz", **beat2_motion(seed + PREDICTION_SEED_OFFSET,
                                                                 frames + PREDICTION_EXTRA_FRAMES))
    np.savez(root / "SMPLX_NEUTRAL_2020.npz", **synthetic_smplx_model())
    np.save(root / "mean_vel.npy", mean_speeds())
    fixed = {f"encoder.{k}": v.numpy() for k, v in SkeletonEncoder(SMPLX_PARENTS).state_dict().items()}
    state = random_state(load_layout(), fixed)
    torch.save({"model_state": {f"module.{k}": torch.from_numpy(v) for k, v in state.items()}},
               root / "AESKConv_240_100.bin")
    return root


def _inputs(beat2, **extra):
    return dict(gt_dir=beat2 / "gt", body_model=beat2 / "SMPLX_NEUTRAL_2020.npz",
                fgd_weights=beat2 / "AESKConv_240_100.bin", **extra)


@pytest.fixture(scope="module")
def results(beat2):
    torch.set_num_threads(1)
    return {"file": evaluate_speech(beat2 / "pred", mean_velocity=beat2 / "mean_vel.npy", **_inputs(beat2)),
            "max": evaluate_speech(beat2 / "pred", details=True, **_inputs(beat2))}


@pytest.mark.parametrize("mode", ["file", "max"])
def test_the_beat2_protocol_equals_the_reference(results, reference, mode):
    summary, expected = results[mode]["summary"], reference[f"pipeline_{mode}"]
    assert list(summary) == ["fgd", "bc", "l1div", "srgr", "face_mse", "face_lvd"]
    # BC and SRGR depend on beat frames and threshold tests only: equal. The reference poses SMPL-X in
    # float32 (ours: float64), which moves positions and vertices by ~1e-7 relative.
    tolerances = {"bc": 1e-9, "srgr": 1e-9, "l1div": 1e-6, "face_mse": 1e-6, "face_lvd": 1e-6, "fgd": 1e-6}
    for name, tolerance in tolerances.items():
        assert abs(summary[name] - expected["summary"][name]) <= tolerance * abs(expected["summary"][name]), name
    for row in results[mode]["per_sequence"]:
        clip = expected["clips"][row["id"]]
        assert (row["frames"], row["onsets"], row["motion_beats"]) == (clip["frames"], clip["onsets"],
                                                                       clip["motion_beats"])
        assert abs(row["bc"] - clip["bc"]) <= 1e-9 * clip["bc"]
        assert abs(row["srgr"] - clip["srgr"]) <= 1e-9 * clip["srgr"]


def test_protocol_info_says_what_was_done(results):
    info = results["max"]["info"]
    assert info["clips"] == 3 and info["metric_fps"] == 30.0  # the train clip is not scored
    assert "first clip (2_scott_0_1_1" in info["bc_speed_scale"]
    assert "mean-velocity file" in results["file"]["info"]["bc_speed_scale"]
    assert "cut to a multiple of 32 frames, 30 / 30 feature rows" in info["fgd"]
    assert "body frame" in info["positions"]
    details = results["max"]["details"]["2_scott_0_1_1"]
    assert details["start"] == 60 and details["scored"] == 186 - 120 and len(details["motion_beats"]) == 13


def test_fixes_remove_quirks_and_are_reported(beat2, results):
    fixed = evaluate_speech(beat2 / "pred", metrics=["bc", "face_lvd"], fixes=["clip-max-speed", "lvd-differences"],
                            **_inputs(beat2))
    reference_run = results["max"]["summary"]
    assert fixed["summary"]["bc"] != reference_run["bc"]  # each clip normalised by its own largest speed
    frames = [row["frames"] for row in fixed["per_sequence"]]
    # LVD per difference: the same sum over (T - 1) C instead of T C.
    assert fixed["summary"]["face_lvd"] == pytest.approx(reference_run["face_lvd"] * sum(frames)
                                                         / (sum(frames) - len(frames)), rel=1e-12)
    assert "clip-max-speed: removes" in fixed["info"]["fixes"]
    assert "each clip's own largest joint speed" in fixed["info"]["bc_speed_scale"]


def test_face_vertices_equal_linear_blend_skinning_of_the_jaw_pose(beat2, rng):
    path = beat2 / "SMPLX_NEUTRAL_2020.npz"
    face, skinning = load_face_model(path), load_skinning_model(path)
    assert face.num_expressions == 100
    poses = np.zeros((5, 55, 3))
    poses[:, 22] = rng.normal(0, 0.3, (5, 3))
    betas = rng.normal(0, 1, 300)
    expected, _ = lbs_vertices(skinning, poses, betas=betas)
    np.testing.assert_allclose(face_vertices(face, poses[:, 22], np.zeros((5, 100)), betas=betas), expected,
                               rtol=0, atol=1e-12)
    # An expression is a shape direction that changes per frame: constant, it equals LBS with the extended shape.
    expression = rng.normal(0, 1, 100)
    extended = dataclasses.replace(
        skinning, shapedirs=np.concatenate([skinning.shapedirs, face.expression_dirs], axis=2),
        joints_model=dataclasses.replace(skinning.joints_model, joint_shapedirs=np.concatenate(
            [skinning.joints_model.joint_shapedirs, np.einsum("jv,vck->jck", skinning.j_regressor,
                                                              face.expression_dirs)], axis=2)))
    expected, _ = lbs_vertices(extended, poses, betas=np.concatenate([betas, expression]))
    np.testing.assert_allclose(face_vertices(face, poses[:, 22], np.tile(expression, (5, 1)), betas=betas), expected,
                               rtol=0, atol=1e-12)


def test_only_the_vertices_the_jaw_or_expressions_move_are_computed(beat2, rng):
    model = load_face_model(beat2 / "SMPLX_NEUTRAL_2020.npz")
    still = np.arange(0, model.num_vertices, 3)  # a head on a third of the vertices: the rest never move
    head = dataclasses.replace(model, expression_dirs=model.expression_dirs.copy(),
                               jaw_posedirs=model.jaw_posedirs.copy(), jaw_weights=model.jaw_weights.copy(),
                               other_weights=model.other_weights + model.jaw_weights * np.isin(
                                   np.arange(model.num_vertices), still))
    for array in (head.expression_dirs, head.jaw_posedirs, head.jaw_weights):
        array[still] = 0.0
    moving = head.moving_vertices
    assert len(moving) == model.num_vertices - len(still)
    jaw, betas = rng.normal(0, 0.3, (40, 3)), rng.normal(0, 1, 300)
    pred = face_vertices(head, jaw, rng.normal(0, 1, (40, 100)), betas=betas)
    gt = face_vertices(head, jaw[::-1], rng.normal(0, 1, (40, 100)), betas=betas)
    np.testing.assert_array_equal(pred[:, still], gt[:, still])
    from motionkit.metrics.face import FaceTotals, face_lvd, face_mse

    totals = FaceTotals()
    totals.add(pred[:, moving], gt[:, moving], coordinates=3 * model.num_vertices)
    assert totals.mse() == pytest.approx(face_mse([pred], [gt]), rel=1e-12)
    assert totals.lvd() == pytest.approx(face_lvd([pred], [gt]), rel=1e-12)


def test_joint_predictions_are_resampled_20_to_30_fps(tmp_path):
    line = np.zeros((121, 22, 3))
    line[:, :, 0] = np.arange(121)[:, None] / 20.0  # x = t (s)
    np.save(tmp_path / "clip.npy", line)
    motion = read_joints(tmp_path / "clip.npy", fps=20.0)
    assert motion.frames == 181  # 6 s at 30 FPS, time-aligned
    np.testing.assert_allclose(motion.joints[:, 0, 0], np.arange(181) / 30.0, atol=1e-12)


def test_joint_predictions_against_a_converted_folder(tmp_path):
    converted, pred = tmp_path / "converted", tmp_path / "pred"
    for folder in (converted / "new_joints", converted / "sem", pred, tmp_path / "audio"):
        folder.mkdir(parents=True)
    clips = ["a_1", "b_2"]
    # As `convert beat` writes it: test.txt lists the training slices, full_test.txt the sequences scored.
    (converted / "test.txt").write_text("".join(f"{clip}_slice0\n" for clip in clips))
    (converted / "full_test.txt").write_text("\n".join(clips) + "\n")
    for index, clip in enumerate(clips):
        positions = gesture_positions(40 + index, 124, joints=22, fps=20.0)
        np.save(converted / "new_joints" / f"{clip}.npy", positions.astype(np.float32))
        np.save(pred / f"{clip}.npy", (positions + 0.03).astype(np.float32))  # a shifted copy, 20 FPS
        (converted / "sem" / f"{clip}.txt").write_text("x\t0.0\t9.0\t9.0\t0.33\tword\n")
        (tmp_path / "audio" / f"{clip}.wav").write_bytes(SPEECH_WAV.read_bytes())
    result = evaluate_speech(pred, gt_dir=converted, audio_dir=tmp_path / "audio", semantic_dir=converted / "sem")
    assert list(result["summary"]) == ["bc", "l1div", "srgr"]
    assert [row["id"] for row in result["per_sequence"]] == clips
    assert result["summary"]["srgr"] == pytest.approx(0.33 / 0.165)  # every joint within 0.1 m, weight 0.33
    assert result["per_sequence"][0]["frames"] == 185 and result["per_sequence"][0]["joints"] == 22
    assert "20 -> 30 FPS" in result["info"]["resampling"] and "J = [22]" in result["info"]["l1div_note"]
    assert "fgd needs a BEAT2 ground-truth folder" in result["info"]["skipped"]


def test_semantic_labels_take_the_first_interval_per_frame(tmp_path):
    path = tmp_path / "sem.txt"
    path.write_text("a\t0.0\t0.1\t0.1\t0.5\tx\nb\t0.05\t0.2\t0.15\t0.9\ty\n")
    np.testing.assert_allclose(semantic_weights(path, 8), [0.5, 0.5, 0.5, 0.5, 0.9, 0.9, 0.9, 0.0])


def test_missing_inputs_and_bad_files_are_clear_errors(beat2, tmp_path):
    with pytest.raises(ParameterError, match="fgd needs .*--fgd-weights"):
        evaluate_speech(beat2 / "pred", gt_dir=beat2 / "gt", metrics=["fgd"])
    with pytest.raises(ParameterError, match="no co-speech metric can be computed"):
        evaluate_speech(beat2 / "pred")  # .npz predictions, no body model, no gt
    (tmp_path / "pred").mkdir()
    np.savez(tmp_path / "pred" / "2_scott_0_1_1.npz", **{**beat2_motion(1, 40), "mocap_frame_rate": np.array(20)})
    with pytest.raises(ParameterError, match="3 clips|2 clips"):
        evaluate_speech(tmp_path / "pred", **_inputs(beat2))
    with pytest.raises(ParameterError, match="mocap_frame_rate is 20"):
        evaluate_speech(tmp_path / "pred", body_model=beat2 / "SMPLX_NEUTRAL_2020.npz", metrics=["l1div"])
    with pytest.raises(ParameterError, match="unknown fix"):
        evaluate_speech(beat2 / "pred", fixes=["everything"], **_inputs(beat2))


def _invoke(*args):
    return CliRunner().invoke(cli, [str(arg) for arg in args], catch_exceptions=False)


def test_cli_json_csv_and_usage_errors(beat2):
    args = ("eval", "--task", "speech", "--pred", beat2 / "pred", "--gt", beat2 / "gt", "--body-model",
            beat2 / "SMPLX_NEUTRAL_2020.npz")
    result = _invoke(*args, "--metric", "bc", "--metric", "srgr", "--format", "json")
    assert result.exit_code == 0, result.output
    assert list(json.loads(result.output)["summary"]) == ["bc", "srgr"]
    csv_out = _invoke(*args, "--metric", "l1div", "--format", "csv")
    assert csv_out.exit_code == 0 and "l1div" in csv_out.output
    assert _invoke(*args, "--metric", "fid").exit_code == 2  # a text-to-motion metric
    missing = _invoke(*args, "--metric", "fgd")
    assert missing.exit_code == 1 and "--fgd-weights" in missing.output
    assert _invoke("eval", "--pred", beat2 / "pred", "--fgd-weights", "x.bin").exit_code == 2
    assert _invoke("eval", "--pred", beat2 / "pred", "--metric", "bc").exit_code == 2
    assert _invoke(*args, "--fix", "nothing").exit_code == 2
    assert "--audio DIR" in _invoke(*args, "--music", beat2).output  # the dance option, by mistake


def test_cli_html_report_has_a_beat_plot_per_clip(beat2, tmp_path):
    out = tmp_path / "report.html"
    result = _invoke("eval", "--task", "speech", "--pred", beat2 / "pred", "--gt", beat2 / "gt", "--body-model",
                     beat2 / "SMPLX_NEUTRAL_2020.npz", "--metric", "bc", "--format", "html", "--out", out)
    assert result.exit_code == 0, result.output
    text = out.read_text()
    assert text.count('<img class="beats"') == 3 and "co-speech evaluation report" in text
    assert 'id="beats-2_scott_0_2_2"' in text


def test_worked_example_prints_the_numbers_of_the_docs(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("cospeech_example", root / "scripts" / "cospeech_example.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    example.main(tmp_path)
    docs = (root / "docs" / "cospeech_metrics.md").read_text()
    for line in capsys.readouterr().out.splitlines():
        name, _, bc, _, l1div, _, onsets, _, _, beats = line.split()
        assert f"| {bc} | {l1div} | {onsets} | {beats} |" in docs, line
    assert (tmp_path / "on_beat_beats.png").stat().st_size > 10_000
