"""``motionkit convert aist++`` on a synthetic AIST++ folder, checked value by value."""

import csv
import hashlib
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit.body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24
from motionkit.aist_names import music_tempo as music_bpm, parse_sequence_name
from motionkit.audio import audio_features
from motionkit.convert.aistpp import aist_conversion
from motionkit.synthetic import make_aist_corpus, synthesize_dance
from motionkit.convert.runner import OutputFolderError, run_conversion
from motionkit.data import parse_caption_line
from motionkit.features import hml263_to_joints, joints_to_hml263, mean_std
from motionkit_cli.main import cli
from independent_fk import reference_fk

DURATIONS = (3.4, 3.5, 3.6, 4.0, 3.4, 3.8)  # >= 3.25 s: each has a training slice
MUSIC = ("mBR0", "mHO3")

BAD_INPUTS = {
    "gBR_sBM_cAll_d11_mBR0_ch11": "unreadable",
    "gBR_sBM_cAll_d12_mBR0_ch12": "missing keys",
    "gBR_sBM_cAll_d13_mBR0_ch13": "nan",
    "gBR_sBM_cAll_d14_mBR0_ch14": "wrong shape",
    "gBR_sBM_cAll_d15_mBR0_ch15": "zero frames",
    "gKR_sBM_cAll_d16_mKR1_ch16": "missing music",
    "gBR_sBM_cAll_d17_mBR0_ch17": "executes code",
}


class _Exploit:
    def __init__(self, target):
        self.target = target

    def __reduce__(self):
        return (os.system, (f"touch {self.target}",))


def write_bad_inputs(root: Path, sentinel: Path) -> None:
    motions = root / "motions"
    good = synthesize_dance(120, bpm=80, seed=99)
    (motions / "gBR_sBM_cAll_d11_mBR0_ch11.pkl").write_bytes(b"\x80\x04this is not a pickle")
    with open(motions / "gBR_sBM_cAll_d12_mBR0_ch12.pkl", "wb") as handle:
        pickle.dump({"smpl_poses": good["smpl_poses"], "smpl_scaling": good["smpl_scaling"]}, handle)
    nan = dict(good, smpl_poses=good["smpl_poses"].copy())
    nan["smpl_poses"][7, 5] = np.nan
    with open(motions / "gBR_sBM_cAll_d13_mBR0_ch13.pkl", "wb") as handle:
        pickle.dump(nan, handle)
    with open(motions / "gBR_sBM_cAll_d14_mBR0_ch14.pkl", "wb") as handle:
        pickle.dump(dict(good, smpl_poses=good["smpl_poses"][:, :70]), handle)
    with open(motions / "gBR_sBM_cAll_d15_mBR0_ch15.pkl", "wb") as handle:
        pickle.dump({"smpl_poses": np.zeros((0, 72)), "smpl_trans": np.zeros((0, 3)),
                     "smpl_scaling": np.ones(1)}, handle)
    with open(motions / "gKR_sBM_cAll_d16_mKR1_ch16.pkl", "wb") as handle:
        pickle.dump(good, handle)  # no music/mKR1.wav
    with open(motions / "gBR_sBM_cAll_d17_mBR0_ch17.pkl", "wb") as handle:
        pickle.dump({**good, "smpl_loss": _Exploit(sentinel)}, handle)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("aist") / "aist"
    info = make_aist_corpus(root, durations=DURATIONS, music_ids=MUSIC, seed=3)
    sentinel = root.parent / "pwned"
    write_bad_inputs(root, sentinel)
    return root, info, sentinel


@pytest.fixture(scope="module")
def converted(corpus, tmp_path_factory):
    root, info, _ = corpus
    out = tmp_path_factory.mktemp("out1") / "out"
    result = CliRunner().invoke(cli, ["convert", "aist++", str(root), str(out), "--jobs", "1", "--quiet"])
    return out, result


def read_index(out: Path) -> dict:
    with open(out / "index.csv", newline="") as handle:
        return {row["id"]: row for row in csv.DictReader(handle)}


def test_name_and_tempo_rules():
    assert parse_sequence_name("gBR_sBM_cAll_d04_mBR0_ch01").music_id == "mBR0"
    assert parse_sequence_name("not_a_name") is None
    assert music_bpm("mBR0") == 80 and music_bpm("mJB5") == 130
    assert music_bpm("mHO0") == 110 and music_bpm("mHO5") == 135
    assert music_bpm("mXX1") is None


def test_features_equal_hml263_of_independent_fk(corpus, converted):
    root, info, _ = corpus
    out, _ = converted
    good = [n for n in info["names"] if n not in info["ignored"]]
    for name in good:
        with open(root / "motions" / f"{name}.pkl", "rb") as handle:
            data = pickle.load(handle)  # our own file: trusted
        poses = data["smpl_poses"].astype(np.float64).reshape(-1, 24, 3)
        transl = data["smpl_trans"].astype(np.float64) / float(data["smpl_scaling"][0])
        joints60 = reference_fk(poses, SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24, transl)
        np.testing.assert_allclose(np.load(out / "joints60" / f"{name}.npy"), joints60, atol=2e-6)
        features = np.load(out / "new_joint_vecs" / f"{name}.npy")
        expected = joints_to_hml263(joints60[::3, :22])  # 60 -> 20 FPS: frames 0, 3, 6, ...
        assert features.dtype == np.float32 and features.shape == (len(joints60[::3]) - 1, 263)
        np.testing.assert_allclose(features, expected, atol=1e-4)
        new_joints = np.load(out / "new_joints" / f"{name}.npy")
        np.testing.assert_allclose(new_joints, hml263_to_joints(features), atol=1e-5)
        assert new_joints.shape == (len(features), 22, 3)


def test_splits_ignore_list_and_failures(corpus, converted):
    root, info, _ = corpus
    out, _ = converted
    ignored = set(info["ignored"])
    assert ignored  # the corpus lists one name with a trailing space
    assert (root / "ignore_list.txt").read_text().splitlines()[0].endswith(" ")
    for split in ("train", "val", "test"):
        expected = [n for n in info["names"] if info["splits"][n] == split and n not in ignored]
        assert (out / f"full_{split}.txt").read_text().split() == expected  # whole sequences
        # the training lists: each listed sequence's slices (issue 20), nothing else
        slices = (out / f"{split}.txt").read_text().split()
        assert sorted({name.rsplit("_slice", 1)[0] for name in slices}) == expected
    all_ids = (out / "full_all.txt").read_text().split()
    assert all_ids == [n for n in info["names"] if n not in ignored]
    assert not set(all_ids) & set(BAD_INPUTS)
    for name in ignored | set(BAD_INPUTS):
        assert not (out / "new_joint_vecs" / f"{name}.npy").exists()


def test_every_bad_input_is_reported_by_name(corpus, converted):
    _, _, sentinel = corpus
    out, result = converted
    assert result.exit_code == 1
    with open(out / "errors.csv", newline="") as handle:
        errors = {row["id"]: row["error"] for row in csv.DictReader(handle)}
    assert set(errors) == set(BAD_INPUTS)
    assert "unreadable pickle" in errors["gBR_sBM_cAll_d11_mBR0_ch11"]
    assert "missing keys: smpl_trans" in errors["gBR_sBM_cAll_d12_mBR0_ch12"]
    assert "NaN" in errors["gBR_sBM_cAll_d13_mBR0_ch13"]
    assert "(N, 72)" in errors["gBR_sBM_cAll_d14_mBR0_ch14"]
    assert "zero frames" in errors["gBR_sBM_cAll_d15_mBR0_ch15"]
    assert "mKR1.wav" in errors["gKR_sBM_cAll_d16_mKR1_ch16"]
    assert "unsafe pickle refused" in errors["gBR_sBM_cAll_d17_mBR0_ch17"]
    assert not sentinel.exists(), "the malicious pickle's code ran"
    for name in BAD_INPUTS:  # also on the terminal
        assert name in result.output


def test_texts_describe_genre_situation_and_tempo(corpus, converted):
    root, info, _ = corpus
    out, _ = converted
    for name in (out / "all.txt").read_text().split() + (out / "full_all.txt").read_text().split():
        fields = parse_sequence_name(name.rsplit("_slice", 1)[0])
        lines = (out / "texts" / f"{name}.txt").read_text().splitlines()
        assert len(lines) == 3
        parsed = [parse_caption_line(line) for line in lines]
        assert all(p.whole_clip for p in parsed)
        assert all(all("/" in token for token in p.tokens) for p in parsed)
        genre = {"gBR": "break", "gHO": "house"}[fields.genre]
        situation = {"sBM": "basic", "sFM": "advanced"}[fields.situation]
        bpm = music_bpm(fields.music_id)
        assert f"{situation} {genre} dance" in parsed[0].text
        assert f"{bpm:g} bpm" in parsed[0].text
        assert f"{bpm:g}/NUM" in parsed[0].tokens


def test_audio_rows_one_per_feature_frame_from_the_right_track(corpus, converted):
    root, info, _ = corpus
    out, _ = converted
    tracks = {}
    for name in (out / "full_all.txt").read_text().split():
        music_id = info["music_ids"][name]
        if music_id not in tracks:
            tracks[music_id] = audio_features(root / "music" / f"{music_id}.wav", fps=20, start_bpm=music_bpm(music_id))
        rows = np.load(out / "audio_features" / f"{name}.npy")
        features = np.load(out / "new_joint_vecs" / f"{name}.npy")
        assert rows.shape == (len(features), 35) and rows.dtype == np.float32
        # Equal up to BLAS summation order (the converter runs BLAS single-threaded).
        np.testing.assert_allclose(rows, tracks[music_id][: len(features)], rtol=1e-5, atol=1e-4)
    for music_id, track in tracks.items():
        # The click track's beats: the beat one-hot fires at the music id's tempo.
        beats = np.flatnonzero(track[:, 34])
        period_s = np.median(np.diff(beats)) / 20.0
        assert period_s == pytest.approx(60.0 / music_bpm(music_id), abs=0.06)
    assert len(list((out / ".motionkit" / "audio").glob("*.npy"))) == len(tracks)  # each track once


def test_index_manifest_and_statistics(corpus, converted):
    root, info, _ = corpus
    out, _ = converted
    index = {name: row for name, row in read_index(out).items() if row["kind"] != "slice"}
    assert set(index) == set(info["names"]) | set(BAD_INPUTS)
    for name in info["names"]:
        row = index[name]
        if name in info["ignored"]:
            assert row["status"] == "ignored"
            continue
        assert row["status"] == "ok" and row["source"] == "aist++" and row["split"] == info["splits"][name]
        assert row["music_id"] == info["music_ids"][name]
        assert float(row["bpm"]) == music_bpm(row["music_id"])
        assert int(row["frames_in"]) == info["frames"][name]
        assert int(row["frames"]) == len(np.load(out / "new_joint_vecs" / f"{name}.npy"))
        assert float(row["seconds"]) == pytest.approx(info["frames"][name] / 60.0)
    assert all(index[name]["status"] == "failed" for name in BAD_INPUTS)

    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["source"] == "aist++" and manifest["fps"] == 20.0
    assert manifest["options"]["resample_60_to_20"] == "stride"
    assert "SMPL MALE" in manifest["options"]["body_model"]["model"]
    for relative in ("motions/" + info["names"][0] + ".pkl", "music/mBR0.wav", "splits/crossmodal_train.txt",
                     "ignore_list.txt"):
        source = root / relative
        assert manifest["inputs"][relative] == hashlib.sha256(source.read_bytes()).hexdigest()

    train = (out / "train.txt").read_text().split()
    mean, std = mean_std([np.load(out / "new_joint_vecs" / f"{name}.npy") for name in train])
    np.testing.assert_array_equal(np.load(out / "Mean.npy"), mean.astype(np.float32))
    np.testing.assert_array_equal(np.load(out / "Std.npy"), std.astype(np.float32))


def _tree(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_jobs_one_and_two_give_identical_output(corpus, converted, tmp_path):
    root, _, _ = corpus
    out, _ = converted
    out2 = tmp_path / "out2"
    summary = run_conversion(aist_conversion(root, out2), jobs=2)
    assert summary.counts.failed == len(BAD_INPUTS)
    first, second = _tree(out), _tree(out2)
    assert first.keys() == second.keys()
    different = [name for name in first if first[name] != second[name]]
    assert different == []


def test_interrupted_run_resumes(corpus, converted, tmp_path):
    root, _, _ = corpus
    reference, _ = converted
    out = tmp_path / "out"
    conversion = aist_conversion(root, out)
    original = conversion.scan.loader
    calls = []

    def interrupted(clip, raw):
        calls.append(clip.seq_id)
        if len(calls) == 3:
            raise KeyboardInterrupt  # as if the user pressed Ctrl-C here
        return original(clip, raw)

    conversion.scan.loader = interrupted
    with pytest.raises(KeyboardInterrupt):
        run_conversion(conversion, jobs=1)
    done = sorted(p.stem for p in (out / ".motionkit" / "done").glob("*.json"))
    assert len(done) == 2
    assert not list(out.rglob("*.tmp"))  # nothing half-written
    # A damaged array of a finished sequence is redone, not trusted.
    damaged = out / "new_joint_vecs" / f"{done[0]}.npy"
    damaged.write_bytes(damaged.read_bytes()[:100])

    summary = run_conversion(aist_conversion(root, out), jobs=1)
    assert summary.resumed == 1
    assert summary.converted == summary.counts.ok - 1
    first, second = _tree(reference), _tree(out)
    assert first.keys() == second.keys()
    assert [name for name in first if first[name] != second[name]] == []

    again = run_conversion(aist_conversion(root, out), jobs=1)
    assert again.resumed == again.counts.ok and again.converted == 0
    redone = run_conversion(aist_conversion(root, out), jobs=1, overwrite=True)
    assert redone.resumed == 0 and redone.converted == redone.counts.ok


def test_refuses_foreign_output_folders_and_input_folders(corpus, tmp_path):
    root, _, _ = corpus
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    result = CliRunner().invoke(cli, ["convert", "aist++", str(root), str(foreign), "--quiet"])
    assert result.exit_code != 0 and "not a motionkit output" in result.output
    assert (foreign / "notes.txt").read_text() == "mine" and len(list(foreign.iterdir())) == 1
    with pytest.raises(OutputFolderError, match="inside the input folder"):
        run_conversion(aist_conversion(root, root / "out"), jobs=1)
    assert not (root / "out").exists()
    with pytest.raises(OutputFolderError, match="inside the output folder"):
        run_conversion(aist_conversion(root, root.parent), jobs=1)


def test_no_music_folder_is_one_clear_error(tmp_path):
    root = tmp_path / "aist"
    make_aist_corpus(root, durations=(4.0, 4.0, 4.0), music=False, num_ignored=0)
    result = CliRunner().invoke(cli, ["convert", "aist++", str(root), str(tmp_path / "out"), "--quiet"])
    assert result.exit_code != 0 and "--music-dir" in result.output
    result = CliRunner().invoke(cli, ["convert", "aist++", str(root), str(tmp_path / "out"), "--quiet", "--no-audio"])
    assert result.exit_code == 0, result.output
    assert not (tmp_path / "out" / "audio_features").exists()
    assert len((tmp_path / "out" / "full_all.txt").read_text().split()) == 3


def test_console_entry_point_exits_non_zero_when_anything_failed(corpus, converted, capsys):
    from motionkit_cli.main import main

    root, _, _ = corpus
    out, _ = converted
    with pytest.raises(SystemExit) as exit_info:
        main(["convert", "aist++", str(root), str(out), "--jobs", "1", "--quiet"])
    assert exit_info.value.code == 1
    assert "sequence(s) failed" in capsys.readouterr().err


def test_a_fifo_as_a_music_track_is_named_not_reported_missing(tmp_path):
    """Issue 21 #11: a FIFO where a music file is expected fails its clips as a FIFO, without hanging."""
    import os

    root = tmp_path / "aist"
    info = make_aist_corpus(root, durations=(4.0, 4.0, 4.0), music=False, num_ignored=0)
    music = tmp_path / "music"
    music.mkdir()
    for music_id in set(info["music_ids"].values()):
        os.mkfifo(music / f"{music_id}.wav")
    result = CliRunner().invoke(cli, ["convert", "aist++", str(root), str(tmp_path / "out"), "--quiet", "-j", "1",
                                      "--music-dir", str(music)])
    assert result.exit_code == 1, result.output
    assert "not a regular file (a FIFO)" in result.output and "missing audio file" not in result.output
