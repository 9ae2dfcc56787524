"""The loader contract (issue 20): every clip a converter lists is one that every model repository's loader keeps.

The text loaders of T2M-GPT, momask-codes, motion-diffusion-model and
text-to-motion read ``{split}.txt`` and, for each id, ``new_joint_vecs/{id}.npy``
and ``texts/{id}.txt`` (``caption#tok/POS ...#start#end``), and drop a motion
with ``len(motion) < min_motion_len or len(motion) >= 200`` (min 40); the VQ
loaders of T2M-GPT / momask drop motions shorter than their 64-frame window.
:func:`loader_keeps` re-implements that filter (their code is never imported);
``check_contract`` asserts it, on real files, for every converter.  The table
of the real loaders run on these folders is in docs/data_reader.md.
"""

from __future__ import annotations

import csv
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit.features import joints_to_hml263
from motionkit.features.mirror import mirror_joints
from motionkit.synthetic import synthesize_dance
from motionkit_cli.main import cli

SPLITS = ("train", "val", "test")
#: The loaders' constants: text-to-motion ``min_motion_len = 40`` (t2m), ``>= 200`` dropped; the VQ window.
MIN_MOTION_LEN, MAX_MOTION_LEN, VQ_WINDOW = 40, 200, 64


def loader_keeps(rows: int, min_len: int = MIN_MOTION_LEN) -> bool:
    """``not (len(motion) < min_motion_len or len(motion) >= 200)``, the filter of every text loader."""
    return not (rows < min_len or rows >= MAX_MOTION_LEN)


def parse_text_line(line: str) -> tuple:
    """A text line as text-to-motion's ``Text2MotionDatasetV2`` reads it (``line.strip().split('#')``)."""
    caption, tokens, start, end = line.strip().split("#")
    pairs = [token.split("/") for token in tokens.split(" ")]
    assert caption and all(len(pair) == 2 and all(pair) for pair in pairs), line
    start, end = float(start), float(end)
    return caption, pairs, 0.0 if np.isnan(start) else start, 0.0 if np.isnan(end) else end


def listed(out: Path, name: str) -> list:
    return [line.strip() for line in (out / name).read_text().splitlines() if line.strip()]


def check_contract(out: Path, *, splits=SPLITS, audio: bool = True) -> dict:
    """Assert the contract on every clip of ``splits``; returns split -> clip count."""
    counts = {}
    for split in splits:
        ids = listed(out, f"{split}.txt")
        assert ids, f"{split}.txt is empty"
        for clip in ids:
            motion = np.load(out / "new_joint_vecs" / f"{clip}.npy")
            assert motion.ndim == 2 and motion.shape[1] == 263 and np.isfinite(motion).all(), clip
            assert loader_keeps(len(motion)) and len(motion) >= VQ_WINDOW, (clip, len(motion))
            lines = [line for line in (out / "texts" / f"{clip}.txt").read_text().splitlines() if line.strip()]
            assert lines, clip
            for line in lines:
                _, _, start, end = parse_text_line(line)
                if (start, end) != (0.0, 0.0):  # a caption span must itself pass the filter
                    assert loader_keeps(int(end * 20) - int(start * 20)), line
            if audio:
                assert np.load(out / "audio_features" / f"{clip}.npy").shape == (len(motion), 35), clip
        counts[split] = len(ids)
    return counts


def index_rows(out: Path) -> dict:
    with open(out / "index.csv", newline="") as handle:
        return {row["id"]: row for row in csv.DictReader(handle)}


def test_the_filter_reimplementation():
    assert [loader_keeps(n) for n in (39, 40, 199, 200, 960)] == [False, True, True, False, False]


def _write_dance(motions: Path, name: str, seconds: float, seed: int) -> None:
    motions.mkdir(parents=True, exist_ok=True)
    with open(motions / f"{name}.pkl", "wb") as handle:
        pickle.dump(synthesize_dance(int(round(seconds * 60)), bpm=100, seed=seed), handle)


def _convert(*args):
    return CliRunner().invoke(cli, ["convert", *map(str, args), "--jobs", "1", "--quiet"])


# ---------------------------------------------------------------------------------------------- the demo
def test_demo_folder(demo_folder):
    out = demo_folder / "out"
    counts = check_contract(out)
    assert [len(listed(out, f"full_{s}.txt")) for s in SPLITS] == [1, 1, 1]  # -n 4: one ignored
    slices = [row for row in index_rows(out).values() if row["kind"] == "slice"]
    assert counts == {split: sum(row["split"] == split for row in slices) for split in SPLITS}
    for row in slices:  # 8-12 s dances: one or two 10-s slices, each within its sequence
        whole = listed(out, "full_all.txt")
        assert row["sequence"] in whole and int(row["frame_end"]) - int(row["frame_start"]) == int(row["frames"])


# ---------------------------------------------------------------------------------------------- AIST++
@pytest.fixture(scope="module")
def long_aist(tmp_path_factory):
    """One 23-s train dance (several slices), two short val/test ones; no audio."""
    root = tmp_path_factory.mktemp("long") / "aist"
    names = {"gPO_sBM_cAll_d10_mPO2_ch08": 23.0, "gBR_sBM_cAll_d04_mBR0_ch01": 5.0, "gBR_sBM_cAll_d04_mBR0_ch02": 4.0}
    for seed, (name, seconds) in enumerate(names.items()):
        _write_dance(root / "motions", name, seconds, seed)
    (root / "ignore_list.txt").write_text("")
    return root


@pytest.mark.parametrize("preset, expected", [
    ("default", [(0, 200), (100, 300), (200, 400), (260, 460)]),  # 10-s windows every 5 s + one ending at 460
    ("mcm", [(k, k + 200) for k in range(0, 261, 20)]),  # MCM: every 1 s while the window fits
])
def test_aist_slices_are_the_cut_joints_converted(long_aist, tmp_path, preset, expected):
    out = tmp_path / "out"
    result = _convert("aist++", long_aist, out, "--no-audio", "--mirror", "--slices", preset)
    assert result.exit_code == 0, result.output
    check_contract(out, audio=False)
    rows = index_rows(out)
    joints60 = np.load(out / "joints60" / "gPO_sBM_cAll_d10_mPO2_ch08.npy")
    for prefix, joints in (("", joints60), ("M", mirror_joints(joints60))):
        sequence = f"{prefix}gPO_sBM_cAll_d10_mPO2_ch08"
        slices = [row for row in rows.values() if row["kind"] == "slice" and row["sequence"] == sequence]
        ranges = [(int(row["frame_start"]), int(row["frame_end"]) + 1) for row in slices]
        assert ranges == expected
        joints20 = joints[::3, :22].astype(np.float64)  # the converter's 60 -> 20 FPS stride
        for k, (start, end) in enumerate(expected[:3]):
            features = np.load(out / "new_joint_vecs" / f"{sequence}_slice{k}.npy")
            np.testing.assert_allclose(features, joints_to_hml263(joints20[start:end]), atol=1e-4)
        assert all(row["split"] == "train" for row in slices)
    # the short dances are one slice each, of their whole length (MCM's _slice0)
    assert listed(out, "val.txt") == ["MgBR_sBM_cAll_d04_mBR0_ch01_slice0", "gBR_sBM_cAll_d04_mBR0_ch01_slice0"]
    whole = np.load(out / "new_joint_vecs" / "gBR_sBM_cAll_d04_mBR0_ch01.npy")
    np.testing.assert_array_equal(np.load(out / "new_joint_vecs" / "gBR_sBM_cAll_d04_mBR0_ch01_slice0.npy"), whole)
    # Mean/Std: over the train slices, i.e. what the loaders see
    train = [np.load(out / "new_joint_vecs" / f"{clip}.npy") for clip in listed(out, "train.txt")]
    stacked = np.concatenate(train).astype(np.float64)
    assert abs(np.load(out / "Mean.npy")[100] - stacked[:, 100].mean()) < 1e-5
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"]["slices"]["name"] == preset and manifest["counts"]["train_slices"] == 2 * len(expected)


def test_aist_real_fits(aistpp_dir, tmp_path):
    """The two real fits (9.6 s each: one slice of 191 rows); a 2-sequence download has no test split."""
    root = tmp_path / "aist"
    (root / "motions").mkdir(parents=True)
    for source in sorted((aistpp_dir / "motions").glob("*.pkl")):
        (root / "motions" / source.name).write_bytes(source.read_bytes())
    (root / "splits").mkdir()
    (root / "splits" / "crossmodal_train.txt").write_text("gBR_sBM_cAll_d04_mBR2_ch08\n")
    (root / "splits" / "crossmodal_val.txt").write_text("gJS_sBM_cAll_d03_mJS2_ch07\n")
    (root / "ignore_list.txt").write_text("")
    refused = _convert("aist++", root, tmp_path / "refused", "--no-audio")
    assert refused.exit_code == 1
    assert "the test split would be empty (2 sequences: 1 train, 1 val, 0 test" in refused.output
    assert "--allow-empty-split" in refused.output and "Traceback" not in refused.output
    assert not (tmp_path / "refused").exists()  # stopped before any work
    out = tmp_path / "out"
    result = _convert("aist++", root, out, "--no-audio", "--allow-empty-split")
    assert result.exit_code == 0, result.output
    assert check_contract(out, splits=("train", "val"), audio=False) == {"train": 1, "val": 1}
    assert listed(out, "test.txt") == []
    assert np.load(out / "new_joint_vecs" / "gBR_sBM_cAll_d04_mBR2_ch08_slice0.npy").shape == (191, 263)


# ---------------------------------------------------------------------------------------------- splits
def test_no_split_files_use_the_released_crossmodal_rule(tmp_path):
    root = tmp_path / "aist"
    names = ["gBR_sBM_cAll_d04_mBR0_ch01", "gBR_sBM_cAll_d04_mBR0_ch02", "gBR_sBM_cAll_d04_mBR2_ch08",
             "gBR_sFM_cAll_d04_mBR0_ch05"]  # val, test, train, in no crossmodal list
    for seed, name in enumerate(names):
        _write_dance(root / "motions", name, 3.4, seed)
    out = tmp_path / "out"
    result = _convert("aist++", root, out, "--no-audio")
    assert result.exit_code == 0, result.output
    assert "ignore_list.txt: the 45 badly reconstructed" in result.output  # loud: nothing is left out
    assert [listed(out, f"full_{split}.txt") for split in SPLITS] == [[names[2]], [names[0]], [names[1]]]
    check_contract(out, audio=False)
    sources = json.loads((out / "manifest.json").read_text())["options"]["split_sources"]
    assert sources["val"].startswith("the released crossmodal rule") and sources["ignore"].startswith("absent")


def test_edge_split_folder_train_is_everything_else(tmp_path):
    """EDGE's data/splits/: train, test and ignore lists, no val."""
    root = tmp_path / "aist"
    names = ["gBR_sBM_cAll_d04_mBR0_ch01", "gBR_sBM_cAll_d04_mBR0_ch02", "gBR_sBM_cAll_d04_mBR2_ch08",
             "gBR_sFM_cAll_d04_mBR0_ch05", "gWA_sBM_cAll_d27_mWA4_ch08"]
    for seed, name in enumerate(names):
        _write_dance(root / "motions", name, 3.4, seed)
    (root / "splits").mkdir()
    (root / "splits" / "crossmodal_train.txt").write_text(names[2] + "\n")
    (root / "splits" / "crossmodal_test.txt").write_text(names[1] + "\n")
    (root / "ignore_list.txt").write_text(names[4] + " \n")
    out = tmp_path / "out"
    result = _convert("aist++", root, out, "--no-audio")
    assert result.exit_code == 0, result.output
    assert listed(out, "full_val.txt") == [names[0]]  # the rule
    assert listed(out, "full_test.txt") == [names[1]]  # the list
    assert listed(out, "full_train.txt") == sorted([names[2], names[3]])  # the rest, without the ignored
    check_contract(out, audio=False)


def test_an_empty_split_is_a_named_error(tmp_path):
    root = tmp_path / "aist"
    _write_dance(root / "motions", "gBR_sBM_cAll_d04_mBR2_ch08", 3.4, 0)
    result = _convert("aist++", root, tmp_path / "out", "--no-audio", "--split-set", "pose")
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert "the train/val/test splits would be empty (1 sequences: 0 train, 0 val, 0 test" in result.output
    too_short = tmp_path / "short"
    _write_dance(too_short / "motions", "gBR_sBM_cAll_d04_mBR0_ch01", 3.0, 1)  # 60 frames: under the VQ window
    _write_dance(too_short / "motions", "gBR_sBM_cAll_d04_mBR0_ch02", 3.4, 2)
    _write_dance(too_short / "motions", "gBR_sBM_cAll_d04_mBR2_ch08", 3.4, 3)
    result = _convert("aist++", too_short, tmp_path / "out2", "--no-audio")
    assert result.exit_code == 1 and "val.txt list no training slice" in result.output
    assert listed(tmp_path / "out2", "full_val.txt") == ["gBR_sBM_cAll_d04_mBR0_ch01"]


def test_a_changed_split_file_moves_resumed_clips(tmp_path):
    """Issue 21 #5: a rerun into the same folder after the split files changed = a fresh run of the new inputs."""
    root = tmp_path / "aist"
    names = ["gBR_sBM_cAll_d04_mBR0_ch01", "gBR_sBM_cAll_d04_mBR0_ch02", "gBR_sBM_cAll_d04_mBR2_ch08",
             "gBR_sBM_cAll_d05_mBR2_ch09", "gBR_sBM_cAll_d06_mBR3_ch03"]
    for seed, name in enumerate(names):
        _write_dance(root / "motions", name, 3.3 + 0.2 * seed, seed)
    (root / "splits").mkdir()
    (root / "splits" / "crossmodal_val.txt").write_text(names[0] + "\n")
    (root / "splits" / "crossmodal_test.txt").write_text(names[1] + "\n")
    (root / "splits" / "crossmodal_train.txt").write_text("".join(n + "\n" for n in names[2:]))
    (root / "ignore_list.txt").write_text("")
    rerun = tmp_path / "rerun"
    assert _convert("aist++", root, rerun, "--no-audio").exit_code == 0
    (root / "splits" / "crossmodal_train.txt").write_text(names[3] + "\n")  # shrank to one name
    second = _convert("aist++", root, rerun, "--no-audio")
    assert second.exit_code == 0 and "0 new, 5 resumed" in second.output, second.output
    fresh = tmp_path / "fresh"
    assert _convert("aist++", root, fresh, "--no-audio").exit_code == 0
    assert listed(rerun, "full_train.txt") == [names[3]]
    for name in ("train.txt", "full_train.txt", "all.txt", "full_all.txt", "Mean.npy", "Std.npy", "index.csv"):
        assert (rerun / name).read_bytes() == (fresh / name).read_bytes(), name


# ---------------------------------------------------------------------------------------------- BEAT2
def test_beat2_slices_carry_the_words_of_their_span(tmp_path):
    from test_convert_beat2 import beat_motion, long_textgrid

    from motionkit.synthetic import write_wav

    root = tmp_path / "beat_english_v2.0.0"
    for folder in ("smplxflame_30", "wave16k", "textgrid"):
        (root / folder).mkdir(parents=True)
    clips = {"2_scott_0_1_1": (375, "train", ["one", "two", "three", "four", "five"]),  # 12.5 s: 2 slices
             "2_scott_0_2_2": (110, "val", ["hello"]), "4_lawrence_0_3_3": (100, "test", ["bye"])}
    rng = np.random.default_rng(0)
    for seed, (clip, (frames, _, words)) in enumerate(clips.items()):
        np.savez(root / "smplxflame_30" / f"{clip}.npz", **beat_motion(frames, seed))
        write_wav(root / "wave16k" / f"{clip}.wav", 0.1 * rng.standard_normal(int(16000 * frames / 30)), 16000)
        (root / "textgrid" / f"{clip}.TextGrid").write_text(long_textgrid(words, frames / 30.0))
    (root / "train_test_split.csv").write_text("id,type\n" + "".join(f"{c},{v[1]}\n" for c, v in clips.items()))
    out = tmp_path / "out"
    result = _convert("beat", root, out)
    assert result.exit_code == 0, result.output
    assert check_contract(out) == {"train": 2, "val": 1, "test": 1}
    # words at midpoints 1.70, 3.98, 6.25, 8.52, 10.80 s; slices [0, 10) s and [2.5, 12.5) s
    captions = [parse_text_line((out / "texts" / f"2_scott_0_1_1_slice{k}.txt").read_text())[0] for k in (0, 1)]
    assert captions == ['a person says "one two three four"', 'a person says "two three four five"']
    rows = index_rows(out)
    assert (rows["2_scott_0_1_1_slice1"]["frame_start"], rows["2_scott_0_1_1_slice1"]["frame_end"]) == ("50", "249")
    whole_audio = np.load(out / "audio_features" / "2_scott_0_1_1.npy")
    np.testing.assert_array_equal(np.load(out / "audio_features" / "2_scott_0_1_1_slice1.npy"), whole_audio[50:249])


# ---------------------------------------------------------------------------------------------- HumanML3D
def test_humanml3d_from_amass(test_data_dir, tmp_path):
    """HumanML3D's clips are its index crops (not sliced); crops of 41+ frames of the synthetic AMASS files,
    and their mirrors, are kept by every loader.  (The fixture's own index crops 20-27 frames: below 40 by
    construction, like HumanML3D's own short clips, which the reference loaders drop too.)"""
    inputs = test_data_dir / "humanml3d_build" / "inputs"
    index = tmp_path / "index.csv"
    index.write_text("source_path,start_frame,end_frame,new_name\n"
                     "./pose_data/KIT/3/walk_fast_poses.npy,0,60,000000.npy\n"
                     "./pose_data/KIT/3/walk_fast_poses.npy,5,50,000001.npy\n"
                     "./pose_data/KIT/3/walk_fast_poses.npy,10,55,000002.npy\n")
    splits = tmp_path / "splits"
    splits.mkdir()
    for split, clip in zip(SPLITS, ("000000", "000001", "000002")):
        (splits / f"{split}.txt").write_text(f"{clip}\nM{clip}\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, [
        "convert", "humanml3d", str(out), "--amass", str(inputs / "amass"), "--humanact12", str(inputs / "humanact12"),
        "--index", str(index), "--texts", str(inputs / "texts"), "--splits", str(splits), "--body-models",
        str(inputs / "body_models"), "-j", "1", "-q"])
    assert result.exit_code == 0, result.output
    counts = {split: listed(out, f"{split}.txt") for split in SPLITS}
    assert counts == {split: [clip, f"M{clip}"] for split, clip in zip(SPLITS, ("000000", "000001", "000002"))}
    for split in SPLITS:
        for clip in counts[split]:
            rows = len(np.load(out / "new_joint_vecs" / f"{clip}.npy"))
            assert loader_keeps(rows), (clip, rows)
            for line in (out / "texts" / f"{clip}.txt").read_text().splitlines():
                parse_text_line(line)
    assert len(np.load(out / "new_joint_vecs" / "000000.npy")) == 59  # 60 frames: HumanML3D's T - 1


def test_slice_options_are_usage_errors(tmp_path):
    for args, message in ((["--slice-window", "12"], "the slice window must be 3.25 to 10 s"),
                          (["--slice-stride", "0"], "the slice stride must be at least 0.05 s"),
                          (["--slices", "none", "--slice-window", "5"], "need slices")):
        result = CliRunner().invoke(cli, ["convert", "aist++", str(tmp_path), str(tmp_path / "out"), *args])
        assert result.exit_code == 2 and message in result.output, result.output
    assert not (tmp_path / "out").exists()
