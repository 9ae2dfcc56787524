"""The Bailando protocol as one call (evaluate_dance) and the `motionkit eval` command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit import ParameterError
from motionkit.evaluation.dance import (
    dance_features,
    evaluate_dance,
    load_prediction,
    reference_bank,
    reference_paths,
    zero_start,
)
from motionkit.features import geometric_features, kinetic_features
from motionkit.metrics import diversity, fid, normalize_by
from motionkit_cli.main import cli


@pytest.fixture(scope="module")
def clips(test_data_dir):
    features = np.load(test_data_dir / "dance" / "features.npz")
    beats = np.load(test_data_dir / "dance" / "beats.npz")
    return {
        "motion0": features["motion0"],
        "motion1": features["motion1"],
        "motion2": features["motion2"],
        "bounce": beats["bounce"],
    }


def bank_clips(clips):
    """Reference bank of the protocol parity data: each stored clip and its time reversal."""
    out = {}
    for name, joints in clips.items():
        out[name] = joints
        out[name + "_rev"] = np.ascontiguousarray(joints[::-1])
    return out


def pred_clips(clips):
    """Generated set of the parity data: concatenations of stored clips (1081-1441 frames at 60 FPS)."""
    m0, m1, m2, b = clips["motion0"], clips["motion1"], clips["motion2"], clips["bounce"]
    return {
        "gBR_sBM_cAll_d04_mBR0_ch01": np.concatenate([m0, m1[::-1], m2, b, m0[::-1]]),
        "gPO_sBM_cAll_d10_mPO1_ch02": np.concatenate([b, m2[::-1], m1, m0, b[::-1]]),
        "gJB_sBM_cAll_d08_mJB2_ch03": np.concatenate([m1, m0, m2[::-1], b[::-1]]) + np.float32(0.25),
        "gHO_sBM_cAll_d20_mHO3_ch04": np.concatenate([m2, b, m1[::-1], m0, m2[::-1]]),
    }


@pytest.fixture(scope="module")
def protocol_ref(test_data_dir):
    return dict(np.load(test_data_dir / "dance" / "protocol.npz"))


@pytest.fixture
def folders(tmp_path, clips, protocol_ref):
    """A converted-AIST++-like reference folder, 60-FPS predictions and 60-FPS beat files."""
    gt, pred, music = tmp_path / "gt", tmp_path / "pred", tmp_path / "music"
    (gt / "joints60").mkdir(parents=True)
    pred.mkdir()
    music.mkdir()
    for name, joints in bank_clips(clips).items():
        np.save(gt / "joints60" / f"{name}.npy", joints)
    (gt / "test.txt").write_text("motion0\nmotion1\nbounce\n")
    for name, joints in pred_clips(clips).items():
        np.save(pred / f"{name}.npy", joints)
        np.save(music / f"{name}.npy", protocol_ref[f"{name}_music_beats"])
    return gt, pred, music


def test_bailando_protocol_matches_reference_pipeline(folders, clips, protocol_ref):
    gt, pred, music = folders
    result = evaluate_dance(pred, gt_dir=gt, music_dir=music, fps=60, protocol="bailando")
    summary = result["summary"]
    # Bailando computed these with its own scripts (metrics_new.py, beat_align_score.py) in float32.
    for ours, theirs in [("fid_k", "fid_k"), ("fid_g", "fid_m"), ("div_k", "div_k"), ("div_g", "div_m")]:
        assert summary[ours] == pytest.approx(float(protocol_ref[theirs]), rel=1e-6)
    assert summary["bas"] == pytest.approx(float(protocol_ref["bas"]), abs=1e-12)
    assert result["info"]["bas_variant"].startswith("bailando")
    assert result["info"]["reference_clips"] == 8 and result["info"]["joints"] == 24
    assert [row["id"] for row in result["per_sequence"]] == sorted(pred_clips(clips))


def test_protocol_equals_hand_composition(folders, clips):
    gt, pred, music = folders
    result = evaluate_dance(pred, gt_dir=gt, metrics=["fid_k", "div_g"], fps=60)
    bank = bank_clips(clips)
    bank_k = np.stack([kinetic_features(zero_start(j)) for j in bank.values()])
    bank_g = np.stack([geometric_features(zero_start(j)) for j in bank.values()])
    preds = pred_clips(clips).values()
    pred_k = np.stack([kinetic_features(zero_start(j[:1200])) for j in preds])
    pred_g = np.stack([geometric_features(zero_start(j[:1200])) for j in preds])
    gk, pk = normalize_by(bank_k, pred_k)
    _, pg = normalize_by(bank_g, pred_g)
    # Only the summation order differs (the library sorts the bank by id).
    assert result["summary"] == pytest.approx({"fid_k": fid(pk, gk), "div_g": diversity(pg)}, rel=1e-9)


def test_fact_protocol_skips_seed_frames_and_zero_start(clips):
    joints = pred_clips(clips)["gPO_sBM_cAll_d10_mPO1_ch02"]
    kinetic, _ = dance_features(joints, protocol="fact")
    np.testing.assert_array_equal(kinetic, kinetic_features(joints[120:1320]))
    kinetic_b, _ = dance_features(joints, protocol="bailando")
    np.testing.assert_array_equal(kinetic_b, kinetic_features(zero_start(joints[:1200])))


def test_gt_split_and_bank(folders):
    gt, _, _ = folders
    assert list(reference_paths(gt, split="test")) == ["bounce", "motion0", "motion1"]
    bank = reference_bank(gt)
    assert bank["kinetic"].shape == (8, 72) and bank["geometric"].shape == (8, 32)
    with pytest.raises(ParameterError, match="split list"):
        reference_paths(gt, split="val")


def test_20fps_predictions_are_upsampled_time_exactly(tmp_path, clips):
    joints_60 = pred_clips(clips)["gBR_sBM_cAll_d04_mBR0_ch01"]
    np.save(tmp_path / "a.npy", joints_60[::3])
    loaded, info = load_prediction(tmp_path / "a.npy", fps=20)
    assert info == {"kind": "joints", "joints": 24, "frames": len(joints_60[::3]), "fps": 20.0}
    assert loaded.shape[0] == 3 * (len(joints_60[::3]) - 1) + 1
    np.testing.assert_array_equal(loaded[::3], joints_60[::3])


def test_hml263_predictions_become_22_joints(tmp_path, clips):
    features = pytest.importorskip("motionkit.features")
    if not hasattr(features, "joints_to_hml263"):
        pytest.skip("HumanML3D features not available")
    joints_20 = clips["motion1"][::3, :22]
    np.save(tmp_path / "x.npy", features.joints_to_hml263(joints_20))
    loaded, info = load_prediction(tmp_path / "x.npy", fps=20)
    assert info["kind"] == "hml263" and loaded.shape[1:] == (22, 3)
    with pytest.raises(ParameterError, match="263"):
        np.save(tmp_path / "y.npy", joints_20)
        load_prediction(tmp_path / "y.npy", kind="hml263")


def test_22_joint_predictions_use_22_joint_bank_and_say_so(folders, tmp_path, clips):
    gt, _, _ = folders
    pred = tmp_path / "pred22"
    pred.mkdir()
    for name, joints in pred_clips(clips).items():
        np.save(pred / f"{name}.npy", joints[:, :22])
    result = evaluate_dance(pred, gt_dir=gt, metrics=["fid_k"], fps=60)
    assert result["info"]["kinetic_dim"] == 66 and "not comparable" in result["info"]["kinetic_note"]


def test_all_skips_metrics_without_inputs(folders):
    _, pred, _ = folders
    result = evaluate_dance(pred, fps=60)
    assert set(result["summary"]) == {"pfc"}
    assert "fid_k" in result["info"]["skipped"] and "bas" in result["info"]["skipped"]


def run_cli(*args):
    return CliRunner().invoke(cli, ["eval", *map(str, args)])


def test_cli_json_matches_library(folders):
    gt, pred, music = folders
    out = run_cli("--pred", pred, "--gt", gt, "--music", music, "--fps", 60, "--format", "json")
    assert out.exit_code == 0, out.output
    result = json.loads(out.output)
    library = evaluate_dance(pred, gt_dir=gt, music_dir=music, fps=60)
    assert result["summary"] == pytest.approx(library["summary"], rel=1e-12)
    assert len(result["per_sequence"]) == 4 and result["info"]["protocol"] == "bailando"


def test_cli_table_and_csv(folders):
    _, pred, music = folders
    table = run_cli("--pred", pred, "--music", music, "--fps", 60, "--metric", "bas", "--protocol", "fact")
    assert table.exit_code == 0 and "bas" in table.output and "fact (motion -> music)" in table.output
    csv = run_cli("--pred", pred, "--fps", 60, "--metric", "pfc", "--format", "csv")
    assert csv.exit_code == 0 and csv.output.splitlines()[0] == "metric,value"


@pytest.mark.parametrize(
    "make_args, message",
    [
        (lambda gt, pred, music, tmp: ["--pred", tmp / "missing"], "not found"),
        (lambda gt, pred, music, tmp: ["--pred", pred, "--music", tmp, "--metric", "bas"], "no music for"),
        (lambda gt, pred, music, tmp: ["--pred", pred, "--metric", "fid_k"], "--gt"),
        (lambda gt, pred, music, tmp: ["--pred", tmp / "bad"], "cannot read shape"),
        (lambda gt, pred, music, tmp: ["--metric", "r_precision"], "--embeddings"),
        (lambda gt, pred, music, tmp: ["--metric", "bas", "--metric", "fid"], "either"),
        (lambda gt, pred, music, tmp: ["--pred", pred, "--embeddings", tmp / "e.npz"], "either"),
    ],
)
def test_cli_errors_are_one_line(folders, tmp_path, make_args, message):
    gt, pred, music = folders
    bad = tmp_path / "bad"
    bad.mkdir()
    np.save(bad / "x.npy", np.zeros((10, 5)))
    out = run_cli(*make_args(gt, pred, music, tmp_path))
    assert out.exit_code != 0
    assert message in out.output and "Traceback" not in out.output
    assert len(out.output.strip().splitlines()) == 1


def test_cli_embeddings_are_scored_by_the_t2m_evaluator(tmp_path):
    t2m = pytest.importorskip("motionkit.evaluation.t2m")
    rng = np.random.default_rng(3)
    path = tmp_path / "emb.npz"
    np.savez(path, text=rng.normal(size=(64, 8)), motion=rng.normal(size=(64, 8)), gt_motion=rng.normal(size=(80, 8)))
    out = run_cli(
        "--embeddings", path, "--metric", "fid", "--metric", "matching_score", "--seed", 5, "--format", "json"
    )
    assert out.exit_code == 0, out.output
    expected = t2m.evaluate_embeddings(path, metrics=["fid", "matching_score"], seed=5)
    assert json.loads(out.output)["summary"] == pytest.approx(expected["summary"])


def test_wav_music_matched_by_aist_music_id(tmp_path, clips):
    pytest.importorskip("librosa")
    from scipy.io import wavfile

    from motionkit.features import kinematic_beats, music_beats
    from motionkit.metrics import beat_align_score

    from test_dance_beats import click_track

    pred, music = tmp_path / "pred", tmp_path / "music"
    pred.mkdir()
    music.mkdir()
    joints = pred_clips(clips)["gBR_sBM_cAll_d04_mBR0_ch01"][:480]
    np.save(pred / "gBR_sBM_cAll_d04_mBR0_ch01.npy", joints[::3])  # 20 FPS prediction
    audio = click_track(seed=0, bpm=100.0, seconds=8.0, sr=22050)
    wavfile.write(music / "mBR0.wav", 22050, audio)
    result = evaluate_dance(pred, music_dir=music, metrics=["bas"], fps=20)
    row = result["per_sequence"][0]
    assert row["music"] == "mBR0.wav"
    joints_60 = load_prediction(pred / "gBR_sBM_cAll_d04_mBR0_ch01.npy", fps=20)[0]
    beats = music_beats(wavfile.read(music / "mBR0.wav")[1], sr=22050)
    expected = beat_align_score(beats[beats < len(joints_60) - 1], kinematic_beats(joints_60))
    assert row["bas"] == pytest.approx(expected, abs=1e-12)
    assert "librosa bailando" in result["info"]["music_beats"]


def test_converted_aist_folder_end_to_end(tmp_path):
    """motionkit's own AIST++ converter output is a valid --gt; a set scored against itself has FID 0."""
    from motionkit.convert.aistpp import aist_conversion
    from motionkit.synthetic import make_aist_corpus
    from motionkit.convert.runner import run_conversion

    corpus, out = tmp_path / "aist", tmp_path / "out"
    make_aist_corpus(corpus, durations=[8.0, 8.5, 9.0, 9.5], seed=3)
    run_conversion(aist_conversion(corpus, out), jobs=1)
    converted = sorted(p.stem for p in (out / "joints60").glob("*.npy"))
    assert len(converted) >= 3
    # The clips are shorter than 1200 frames, so the "generated" set equals the bank.
    same = evaluate_dance(out / "joints60", gt_dir=out, metrics=["fid_k", "fid_g"], fps=60)
    assert abs(same["summary"]["fid_k"]) < 1e-6 and abs(same["summary"]["fid_g"]) < 1e-6
    assert same["info"]["reference_clips"] == len(converted)
    # 20-FPS HumanML3D features with the corpus's wav music, matched by music id.
    result = evaluate_dance(out / "new_joint_vecs", gt_dir=out, music_dir=corpus / "music", fps=20)
    assert set(result["summary"]) == {"fid_k", "fid_g", "div_k", "div_g", "bas", "pfc"}
    assert all(row["music"] == row["id"].split("_")[4] + ".wav" for row in result["per_sequence"])
    assert result["info"]["joints"] == 22 and result["info"]["kinetic_dim"] == 66


def test_constant_bank_column_is_reported(tmp_path, clips):
    gt, pred = tmp_path / "gt", tmp_path / "pred"
    gt.mkdir()
    pred.mkdir()
    # A bank of two identical clips has zero spread in every feature.
    for name in ("a", "b"):
        np.save(gt / f"{name}.npy", clips["motion0"])
    for name, joints in list(pred_clips(clips).items())[:2]:
        np.save(pred / f"{name}.npy", joints)
    result = evaluate_dance(pred, gt_dir=gt, metrics=["div_k"], fps=60)
    assert "constant" in result["info"]["normalisation_warning"]
