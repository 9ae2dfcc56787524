"""Pins for the round-5 mutation survivors of ``motionkit.evaluation.dance`` (issue 25).

One small evaluation is compared key by key (summary, every per-clip row, the whole ``info``)
with values computed here from the public pieces the protocol must reproduce: the 60-FPS
resampling of :func:`motionkit.features.resample.resample`, the protocol features and per-clip
scores of :mod:`motionkit.evaluation.dance_protocol`, :func:`motionkit.metrics.normalize_by`,
:func:`motionkit.metrics.fid` / :func:`motionkit.metrics.diversity`, and the documented
messages.  None is computed by :mod:`motionkit.evaluation.dance` itself.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.audio.beats import music_beats
from motionkit.evaluation.dance import (
    beats_of_music,
    evaluate_dance,
    find_music,
    load_prediction,
    reference_bank,
    reference_paths,
)
from motionkit.evaluation.dance_protocol import clip_bas, clip_pfc, dance_features
from motionkit.features.resample import resample
from motionkit.features.stillness import still_note
from motionkit.metrics import diversity, fid, normalize_by

STILL = "barely moves: no kinematic beats, so its BAS means nothing"
BR = "gBR_sBM_cAll_d04_mBR0_ch01"  # 24 joints, own one-hot .npy beats
PO = "gPO_sBM_cAll_d10_mPO1_ch02"  # flat 66 (22 joints), own .txt beats
JB = "test_gJB_sBM_cAll_d08_mJB2_ch03"  # EDGE-style name: the sequence's own .txt (one beat)
HO = "gHO_sBM_cAll_d20_mHO3_ch04"  # a frozen pose, beats past its end (BAS undefined)


def _refused(message, function, *args, **kwargs):
    with pytest.raises(ParameterError, match="^" + re.escape(str(message)) + "$"):
        function(*args, **kwargs)


@pytest.fixture(scope="module")
def dance(test_data_dir, tmp_path_factory):
    features = np.load(test_data_dir / "dance" / "features.npz")
    bounce = np.load(test_data_dir / "dance" / "beats.npz")["bounce"]
    m0, m1, m2 = features["motion0"], features["motion1"], features["motion2"]
    root = tmp_path_factory.mktemp("dance5")
    gt, pred, music = root / "gt", root / "pred", root / "music"
    (gt / "joints60").mkdir(parents=True)
    pred.mkdir()
    music.mkdir()
    bank_clips = {"a": m0, "b": m1, "c": m2, "d": bounce, "e": m0[::-1].copy(), "f": bounce[::-1].copy()}
    for name, joints in bank_clips.items():
        np.save(gt / "joints60" / f"{name}.npy", joints)
    (gt / "test.txt").write_text("a\nb\n\nc\n")
    (gt / "val.txt").write_text("d\nb\n")
    files = {
        BR: (np.concatenate([m0, m1[::-1]])[::3], f"{BR}.npy"),
        PO: (np.concatenate([bounce, m2])[::3, :22].reshape(-1, 66), f"{PO}.npy"),
        JB: ((np.concatenate([m2, bounce[::-1]]) + np.float32(0.25))[::3], f"{JB}.v1.gen.npy"),
        HO: (np.repeat(m0[:1], 60, axis=0), f"{HO}.npy"),
    }
    for array, name in files.values():
        np.save(pred / name, array)
    one_hot = np.zeros(500, dtype=bool)
    one_hot[[10, 55, 100, 160, 230, 301, 350]] = True
    np.save(music / f"{BR}.npy", one_hot)
    np.save(music / "mBR0.npy", np.array([3.0, 5.0]))  # decoy: the clip's own file wins
    (music / f"{PO}.txt").write_text("12\n70.5\n130\n200\n260\n333\n")
    (music / "gJB_sBM_cAll_d08_mJB2_ch03.txt").write_text("95\n")
    np.save(music / "mJB2.npy", np.array([20.0, 40.0]))  # decoy: the sequence's file wins
    np.save(music / "mHO3.npy", np.array([500.0, 700.0]))
    beats = {BR: np.array([10.0, 55, 100, 160, 230, 301, 350]), PO: np.array([12, 70.5, 130, 200, 260, 333]),
             JB: np.array([95.0]), HO: np.array([500.0, 700.0])}
    joints60 = {clip: resample(array if array.ndim == 3 else array.reshape(array.shape[0], 22, 3), 20, 60,
                               method="linear")
                for clip, (array, _) in files.items()}
    calls = []
    result = evaluate_dance(pred, gt_dir=gt, music_dir=music, gt_split="test+val", progress=calls.append)
    return {"gt": gt, "pred": pred, "music": music, "bank_clips": bank_clips, "files": files, "beats": beats,
            "joints60": joints60, "result": result, "calls": calls, "root": root}


def test_every_row_of_the_report(dance):
    rows = dance["result"]["per_sequence"]
    music_names = {BR: f"{BR}.npy", PO: f"{PO}.txt", JB: "gJB_sBM_cAll_d08_mJB2_ch03.txt", HO: "mHO3.npy"}
    assert [row["id"] for row in rows] == sorted(music_names)
    for row in rows:
        clip = row["id"]
        joints, beats = dance["joints60"][clip], dance["beats"][clip]
        array = dance["files"][clip][0]
        assert joints.shape[0] == 3 * (array.shape[0] - 1) + 1
        expected = {"id": clip, "frames_60fps": joints.shape[0], "joints": 22 if clip == PO else 24,
                    "music": music_names[clip], "bas": clip_bas(joints, beats, "bailando"),
                    "pfc": clip_pfc(joints, "bailando"), "warnings": [STILL] if clip == HO else []}
        assert list(row) == list(expected)
        for key, value in expected.items():
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(row[key]), (clip, key)
            elif isinstance(value, float):
                assert row[key] == pytest.approx(value, rel=1e-12, abs=1e-15), (clip, key)
            else:
                assert row[key] == value, (clip, key)
    assert math.isnan(rows[[r["id"] for r in rows].index(HO)]["bas"])


def test_the_summary_against_bank_normalised_features(dance):
    summary = dance["result"]["summary"]
    bank = {name: dance["bank_clips"][name] for name in "abcd"}  # test + val, sorted, no duplicates
    gt = [dance_features(j, protocol="bailando", generated=False, num_joints=22) for j in bank.values()]
    pred = [dance_features(dance["joints60"][c], protocol="bailando", generated=True, num_joints=22)
            for c in sorted(dance["joints60"])]
    gk, pk = normalize_by(np.stack([g[0] for g in gt]), np.stack([p[0] for p in pred]))
    gg, pg = normalize_by(np.stack([g[1] for g in gt]), np.stack([p[1] for p in pred]))
    bas = [clip_bas(dance["joints60"][c], dance["beats"][c], "bailando") for c in (BR, PO, JB)]
    pfc = [clip_pfc(dance["joints60"][c], "bailando") for c in (BR, PO, JB)]  # frozen: NaN
    expected = {"fid_k": fid(pk, gk), "fid_g": fid(pg, gg), "div_k": diversity(pk), "div_g": diversity(pg),
                "bas": float(np.mean(bas)), "pfc": float(np.mean(pfc))}
    assert list(summary) == list(expected)
    for key, value in expected.items():
        assert summary[key] == pytest.approx(value, rel=1e-9), key
    # One progress call per clip: 4 predictions then 4 reference clips.
    assert dance["calls"] == [1] * 8


def test_the_whole_info(dance):
    info = dict(dance["result"]["info"])
    expected = {
        "protocol": "bailando", "predictions": 4, "prediction_fps": 20.0, "metric_fps": 60.0, "joints": 22,
        "joints_note": "predictions mix [22, 24] joints; features use the first 22",
        "reference_clips": 4, "reference_split": "test+val", "feature_frames": "first 1200", "kinetic_dim": 66,
        "kinetic_note": "kinetic features from 22 joints (66-d) and geometric y_min over 22 joints: "
                        "not comparable with published 24-joint (72-d) numbers",
        "normalisation": "z-score with reference-bank mean / std (ddof 0) + 1e-10",
        "zero_start": True,
        "bas_variant": "bailando (music -> motion)", "bas_sigma_frames": 3,
        "music_beats": "beat files (60-FPS frames, as given)",
        "pfc_frame": "30 FPS (stride 2 from 60), y-up, whole clips",
        "undefined": "bas undefined for 1 sequences (no music beats / static root), left out of the mean; "
                     "pfc undefined for 1 sequences (no music beats / static root), left out of the mean",
        "warnings": f"{HO}: {STILL}",
        "static_predictions": still_note([HO], 4),
    }
    assert info == expected
    assert isinstance(info["prediction_fps"], float)


def test_fact_protocol_with_a_wav(dance, tmp_path):
    import soundfile

    sr = 16000
    t = np.arange(int(sr * 4.5)) / sr
    clicks = np.zeros_like(t)
    for start in np.arange(0.1, 4.5, 0.37):
        idx = (t >= start) & (t < start + 0.02)
        clicks[idx] = np.sin(2 * np.pi * 1000 * t[idx])
    stereo = np.stack([clicks, 0.3 * np.roll(clicks, sr // 7)], axis=1)
    music = tmp_path / "music"
    music.mkdir()
    soundfile.write(music / f"{BR}.wav", stereo, sr)
    np.save(music / f"{PO}.npy", dance["beats"][PO])
    pred = tmp_path / "pred"
    pred.mkdir()
    for clip in (BR, PO):
        np.save(pred / f"{clip}.npy", dance["joints60"][clip])
    bank_feats = [dance_features(j, protocol="fact", generated=False, num_joints=22)
                  for j in dance["bank_clips"].values()]
    bank = {"ids": list(dance["bank_clips"]), "kinetic": np.stack([f[0] for f in bank_feats]),
            "geometric": np.stack([f[1] for f in bank_feats])}
    result = evaluate_dance(pred, gt_dir=dance["gt"], music_dir=music, fps=60, protocol="fact",
                            metrics=["fid_k", "div_g", "bas"])
    import librosa

    mono, _ = librosa.load(music / f"{BR}.wav", sr=None, mono=True)
    wav_beats = music_beats(mono, sr=sr, fps=60, variant="fact", start_bpm=80.0)
    assert wav_beats.size > 3
    assert np.array_equal(beats_of_music(music / f"{BR}.wav", "fact", BR), wav_beats.astype(np.float64))
    pred_feats = [dance_features(dance["joints60"][c], protocol="fact", generated=True, num_joints=22)
                  for c in (BR, PO)]
    gk, pk = normalize_by(bank["kinetic"], np.stack([f[0] for f in pred_feats]))
    gg, pg = normalize_by(bank["geometric"], np.stack([f[1] for f in pred_feats]))
    bas = [clip_bas(dance["joints60"][BR], wav_beats, "fact"), clip_bas(dance["joints60"][PO], dance["beats"][PO],
                                                                         "fact")]
    summary = result["summary"]
    assert list(summary) == ["fid_k", "div_g", "bas"]
    assert summary["fid_k"] == pytest.approx(fid(pk, gk), rel=1e-9)
    assert summary["div_g"] == pytest.approx(diversity(pg), rel=1e-9)
    assert summary["bas"] == pytest.approx(float(np.nanmean(bas)), rel=1e-12)
    info = result["info"]
    assert info["feature_frames"] == "120..1319"
    assert info["zero_start"] is False
    assert info["reference_split"] == "all"
    assert info["reference_clips"] == 6
    assert info["bas_variant"] == "fact (motion -> music)"
    assert info["music_beats"] == ("beat files (60-FPS frames, as given), librosa fact (raw onset, tempo prior "
                                   "from the music id, tightness 100) at 60 FPS")
    assert [row["music"] for row in result["per_sequence"]] == [f"{BR}.wav", f"{PO}.npy"]
    # Bailando's recipe of the same file, and the wording of a Bailando report of it.
    bail = music_beats(mono, sr=sr, fps=60, variant="bailando")
    assert np.array_equal(beats_of_music(music / f"{BR}.wav", "bailando", BR), bail.astype(np.float64))
    one = evaluate_dance(pred, music_dir=music, fps=60, metrics=["bas"])
    assert one["info"]["music_beats"] == ("beat files (60-FPS frames, as given), librosa bailando (HPSS "
                                          "percussive, median onset, default beat_track) at 60 FPS")
    assert one["per_sequence"][0]["bas"] == pytest.approx(clip_bas(dance["joints60"][BR], bail, "bailando"))
    # A name without an AIST++ music id gets librosa's default prior.
    default = music_beats(mono, sr=sr, fps=60, variant="fact", start_bpm=None)
    assert np.array_equal(beats_of_music(music / f"{BR}.wav", "fact", "take_01"), default.astype(np.float64))


def test_load_prediction_shapes_and_info(tmp_path):
    rng = np.random.default_rng(5)
    walk = np.cumsum(rng.normal(0, 0.01, (10, 24, 3)), axis=0).astype(np.float32)
    np.save(tmp_path / "flat72.npy", walk.reshape(10, 72))
    joints, info = load_prediction(tmp_path / "flat72.npy", fps=60, kind="joints")
    assert np.array_equal(joints, walk)
    assert info == {"kind": "joints", "joints": 24, "frames": 10, "fps": 60.0}
    np.save(tmp_path / "j22.npy", walk[:, :22])
    joints, info = load_prediction(tmp_path / "j22.npy", fps=30, kind="joints")
    assert np.allclose(joints, resample(walk[:, :22], 30, 60, method="linear"))
    assert info == {"kind": "joints", "joints": 22, "frames": 10, "fps": 30.0}
    # Default fps: 20.
    joints, info = load_prediction(tmp_path / "j22.npy")
    assert info["fps"] == 20.0 and joints.shape[0] == 28


def test_load_prediction_refusals(tmp_path):
    cases = {
        "j4.npy": np.zeros((5, 4, 3)),
        "f67.npy": np.zeros((5, 67)),
        "f73.npy": np.zeros((5, 73)),
        "j22x4.npy": np.zeros((5, 22, 4)),
        "d3.npy": np.zeros((5, 66, 1)),
    }
    for name, array in cases.items():
        np.save(tmp_path / name, array)
    for name, array in cases.items():
        path = tmp_path / name
        _refused(f"{path}: expected joints (T, 22|24, 3) or (T, 66|72), got shape {array.shape}",
                 load_prediction, path, kind="joints")
        _refused(f"{path}: cannot read shape {array.shape}; expected HumanML3D features (T, 263), "
                 "joints (T, 22|24, 3) or flat joints (T, 66|72)", load_prediction, path)
    np.save(tmp_path / "flat66.npy", np.zeros((5, 66)))
    _refused(f"{tmp_path / 'flat66.npy'}: expected HumanML3D features (T, 263), got shape (5, 66)",
             load_prediction, tmp_path / "flat66.npy", kind="hml263")
    np.save(tmp_path / "short.npy", np.zeros((2, 72)))
    _refused(f"{tmp_path / 'short.npy'}: a dance needs at least 3 frames, got 2", load_prediction,
             tmp_path / "short.npy", fps=60)
    np.save(tmp_path / "three.npy", np.zeros((3, 5, 24, 3))[:, 0])
    assert load_prediction(tmp_path / "three.npy", fps=60)[0].shape == (3, 24, 3)
    np.save(tmp_path / "nan.npy", np.full((4, 72), np.nan))
    _refused(f"{tmp_path / 'nan.npy'}: contains NaN or inf values", load_prediction, tmp_path / "nan.npy")
    np.save(tmp_path / "text.npy", np.array([["a"] * 72] * 4))
    with pytest.raises(ParameterError, match="^" + re.escape(str(tmp_path / "text.npy"))):
        load_prediction(tmp_path / "text.npy")
    _refused(f"{tmp_path / 'flat66.npy'}: input kind must be one of ('auto', 'hml263', 'joints'), got 'bvh'",
             load_prediction, tmp_path / "flat66.npy", kind="bvh")


def test_reference_refusals(tmp_path):
    gt = tmp_path / "gt"
    (gt / "joints60").mkdir(parents=True)
    walk = np.cumsum(np.full((8, 24, 3), 0.01), axis=0)
    np.save(gt / "joints60" / "a.npy", walk)
    np.save(gt / "joints60" / "b.npy", walk[:, :22])
    (gt / "test.txt").write_text("a\nz\ny\n")
    _refused(f"2 clips of split 'test' have no joints in {gt / 'joints60'} (first: z)", reference_paths, gt,
             split="test")
    (gt / "full_test.txt").write_text("b\n")
    assert list(reference_paths(gt, split="test")) == ["b"]
    bank = reference_bank({"a": gt / "joints60" / "a.npy", "b": gt / "joints60" / "b.npy"}, num_joints=22)
    assert bank["ids"] == ["a", "b"] and bank["kinetic"].shape == (2, 66)
    for name, array in {"j21": walk[:, :21], "j4": walk[..., :2], "two": walk[:2], "flat": walk.reshape(8, 72),
                        "three": walk[:3]}.items():
        np.save(tmp_path / f"{name}.npy", array)
    for name, shape in {"j21": (8, 21, 3), "j4": (8, 24, 2), "flat": (8, 72)}.items():
        path = tmp_path / f"{name}.npy"
        _refused(f"{path}: expected reference joints (T, J>=22, 3) at 60 FPS, got shape {shape}", reference_bank,
                 {name: path})
    _refused(f"{tmp_path / 'two.npy'}: a reference clip needs at least 3 frames, got 2", reference_bank,
             {"two": tmp_path / "two.npy"})
    assert reference_bank({"three": tmp_path / "three.npy"})["kinetic"].shape == (1, 72)


def test_find_music_and_beat_files(tmp_path):
    _refused(f"no music for 'gBR_sBM_cAll_d04_mBR0_ch01' in {tmp_path} (looked for gBR_sBM_cAll_d04_mBR0_ch01.wav, "
             "gBR_sBM_cAll_d04_mBR0_ch01.npy, gBR_sBM_cAll_d04_mBR0_ch01.txt, gBR_sBM_cAll_d04_mBR0_ch01.wav, "
             "gBR_sBM_cAll_d04_mBR0_ch01.npy, gBR_sBM_cAll_d04_mBR0_ch01.txt, mBR0.wav, mBR0.npy, mBR0.txt)",
             find_music, tmp_path, "gBR_sBM_cAll_d04_mBR0_ch01")
    # FACT's {sequence}_{other music}: the sequence's own file is not its music.
    (tmp_path / "gBR_sBM_cAll_d04_mBR0_ch01.npy").write_bytes(b"")
    (tmp_path / "mPO1.npy").write_bytes(b"")
    assert find_music(tmp_path, "gBR_sBM_cAll_d04_mBR0_ch01_mPO1") == tmp_path / "mPO1.npy"
    (tmp_path / "two.txt").write_text("1 2\n3 4\n")
    _refused(f"{tmp_path / 'two.txt'}: beats must be a 1-d array of 60-FPS frame indices, got shape (2, 2)",
             beats_of_music, tmp_path / "two.txt", "bailando", "x")
    (tmp_path / "bad.TXT").write_text("1\n2\n")
    with pytest.raises(ParameterError, match="bad.TXT: not a valid .npy file"):
        beats_of_music(tmp_path / "bad.TXT", "bailando", "x")
    (tmp_path / "words.txt").write_text("one\n")
    with pytest.raises(ParameterError, match="^" + re.escape(f"{tmp_path / 'words.txt'}: not a readable beat file (")):
        beats_of_music(tmp_path / "words.txt", "bailando", "x")
    np.save(tmp_path / "nan.npy", np.array([1.0, np.nan]))
    _refused(f"{tmp_path / 'nan.npy'}: beats must be finite frame indices", beats_of_music, tmp_path / "nan.npy",
             "bailando", "x")
    np.save(tmp_path / "ints.npy", np.array([4, 9]))
    got = beats_of_music(tmp_path / "ints.npy", "bailando", "x")
    assert got.dtype == np.float64 and got.tolist() == [4.0, 9.0]


def test_evaluate_dance_refusals(dance, tmp_path):
    pred, gt = dance["pred"], dance["gt"]
    _refused("protocol must be one of ('bailando', 'fact', 'edge'), got 'x'", evaluate_dance, pred, protocol="x")
    _refused("input kind must be one of ('auto', 'hml263', 'joints'), got 'x'", evaluate_dance, pred,
             input_kind="x")
    _refused("unknown dance metric 'fid'; expected one of ['fid_k', 'fid_g', 'div_k', 'div_g', 'bas', 'pfc'] "
             "or 'all'", evaluate_dance, pred, metrics=["fid"])
    _refused("fid_k: no reference folder (--gt); it needs --gt", evaluate_dance, pred, metrics="fid_k")
    one = tmp_path / "one"
    one.mkdir()
    np.save(one / f"{BR}.npy", dance["files"][BR][0])
    _refused(f"FID / Div need at least 2 predictions, found 1 in {one}", evaluate_dance, one, gt_dir=gt)
    bank = {"ids": ["a"], "kinetic": np.zeros((1, 72)), "geometric": np.zeros((1, 32))}
    _refused("reference bank has 24-joint kinetic features, predictions 22 joints", evaluate_dance, pred,
             bank=bank, metrics=["fid_k"])
    skipped = evaluate_dance(pred, metrics="all")
    assert skipped["info"]["skipped"] == ("fid_k: no reference folder (--gt); fid_g: no reference folder (--gt); "
                                          "div_k: no reference folder (--gt); div_g: no reference folder (--gt); "
                                          "bas: no music folder (--music)")
    assert list(skipped["summary"]) == ["pfc"]
    assert "static_predictions" not in skipped["info"]
    # The default prediction frame rate is 20 FPS.
    assert skipped["info"]["prediction_fps"] == 20.0
    alone = evaluate_dance(one, metrics=["pfc"])
    assert alone["per_sequence"][0]["frames_60fps"] == dance["joints60"][BR].shape[0]
    assert alone["info"] == {"protocol": "bailando", "predictions": 1, "prediction_fps": 20.0, "metric_fps": 60.0,
                             "joints": 24, "pfc_frame": "30 FPS (stride 2 from 60), y-up, whole clips"}
    _refused(f"music folder not found: {tmp_path / 'nope'}", evaluate_dance, pred, music_dir=tmp_path / "nope",
             metrics=["bas"])
    empty = tmp_path / "empty"
    empty.mkdir()
    _refused(f"no .npy predictions in {empty}", evaluate_dance, empty)


def test_a_boolean_prediction_is_refused_by_its_name(tmp_path):
    np.save(tmp_path / "mask.npy", np.zeros((5, 72), dtype=bool))
    _refused(f"{tmp_path / 'mask.npy'} must be a numeric array, got dtype bool", load_prediction,
             tmp_path / "mask.npy")


def test_constant_bank_columns_are_reported_for_both_feature_kinds(dance):
    bank = {"ids": ["a", "b"], "kinetic": np.zeros((2, 66)), "geometric": np.ones((2, 32))}
    info = evaluate_dance(dance["pred"], bank=bank, metrics=["div_k"])["info"]

    def note(count):
        return (f"ground-truth feature columns {list(range(count))} are constant; the corresponding prediction "
                "columns are scaled by 1/1e-10 and will dominate FID / diversity")

    assert info["normalisation_warning"] == f"kinetic: {note(66)}; geometric: {note(32)}"
    assert info["reference_clips"] == 2 and info["reference_split"] == "all"
    full = dance["root"] / "pred24"
    full.mkdir()
    for clip in (BR, HO):
        np.save(full / f"{clip}.npy", dance["files"][clip][0])
    bank24 = {"ids": ["a", "b"], "kinetic": np.arange(144.0).reshape(2, 72), "geometric": np.arange(64.0).reshape(2, 32)}
    info = evaluate_dance(full, bank=bank24, metrics=["div_k"])["info"]
    assert info["kinetic_dim"] == 72 and info["joints"] == 24
    assert "kinetic_note" not in info and "joints_note" not in info and "normalisation_warning" not in info


def test_hml263_features_are_decoded_in_float32(tmp_path):
    from motionkit.features import hml263_to_joints

    rng = np.random.default_rng(263)
    features = (rng.normal(0, 0.02, (6, 263))).astype(np.float32)
    np.save(tmp_path / "f.npy", features)
    joints, info = load_prediction(tmp_path / "f.npy", fps=60, kind="hml263")
    expected = hml263_to_joints(features)
    assert joints.dtype == np.float32 and expected.dtype == np.float32
    assert np.array_equal(joints, expected)
    assert info == {"kind": "hml263", "joints": 22, "frames": 6, "fps": 60.0}


def test_names_kinds_and_undefined_means(dance, tmp_path):
    twins = tmp_path / "twins"
    twins.mkdir()
    np.save(twins / f"{BR}.a.npy", dance["files"][BR][0])
    np.save(twins / f"{BR}.b.npy", dance["files"][BR][0])
    _refused(f"two predictions are named {BR!r} in {twins} (names are cut at the first dot)", evaluate_dance,
             twins, metrics=["pfc"])
    first = dance["pred"] / f"{BR}.npy"
    _refused(f"{first}: expected HumanML3D features (T, 263), got shape {dance['files'][BR][0].shape}",
             evaluate_dance, dance["pred"], input_kind="hml263", metrics=["pfc"])
    frozen = tmp_path / "frozen"
    frozen.mkdir()
    np.save(frozen / f"{HO}.npy", dance["files"][HO][0])
    np.save(frozen / "still_twin.npy", dance["files"][HO][0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = evaluate_dance(frozen, metrics=["pfc"])
    assert [str(w.message) for w in caught] == []  # an undefined mean is reported in info, not warned
    assert math.isnan(result["summary"]["pfc"])
    info = result["info"]
    assert info == {"protocol": "bailando", "predictions": 2, "prediction_fps": 20.0, "metric_fps": 60.0,
                    "joints": 24, "pfc_frame": "30 FPS (stride 2 from 60), y-up, whole clips",
                    "undefined": "pfc undefined for 2 sequences (no music beats / static root), left out of the mean",
                    "warnings": f"{HO}: {STILL}; still_twin: {STILL}"}


def test_overflow_nan_and_missing_reference_messages(tmp_path):
    features = np.zeros((6, 263), dtype=np.float32)
    features[:, 1:3] = 3e38  # finite root velocities whose integrated positions overflow float32
    np.save(tmp_path / "huge.npy", features)
    _refused(f"{tmp_path / 'huge.npy'}: finite values whose joints overflow (largest |value| 3e+38)",
             load_prediction, tmp_path / "huge.npy", fps=60)
    np.save(tmp_path / "nan32.npy", np.full((4, 72), np.nan, dtype=np.float32))
    _refused(f"{tmp_path / 'nan32.npy'}: contains NaN or inf values", load_prediction, tmp_path / "nan32.npy")
    _refused(f"reference folder not found: {tmp_path / 'nowhere'}", reference_paths, tmp_path / "nowhere")
    (tmp_path / "bare").mkdir()
    _refused(f"no .npy joint files in {tmp_path / 'bare'}", reference_paths, tmp_path / "bare")
