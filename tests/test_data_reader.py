"""motionkit.data: the numpy reader of converted folders (HumanML3D layout)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.data import (
    Caption,
    ConvertedFolder,
    MotionWindows,
    audio_mean_std,
    denormalize,
    normalize,
    parse_caption_line,
    training_std,
)

AUDIO_DIM = 35


def make_folder(root, clips, *, captions=None, audio=True, audio_extra_rows=0, seed=0):
    """Write a synthetic converted folder.

    ``clips`` maps id -> frame count.  Feature channel 5 and audio column 0 both
    hold the frame index, so alignment can be read back from the values.
    """
    rng = np.random.default_rng(seed)
    (root / "new_joint_vecs").mkdir(parents=True)
    (root / "new_joints").mkdir()
    (root / "texts").mkdir()
    if audio:
        (root / "audio_features").mkdir()
    for clip_id, n_frames in clips.items():
        features = rng.normal(size=(n_frames, 263)).astype(np.float32)
        features[:, 5] = np.arange(n_frames)
        np.save(root / "new_joint_vecs" / f"{clip_id}.npy", features)
        np.save(root / "new_joints" / f"{clip_id}.npy", rng.normal(size=(n_frames + 1, 22, 3)).astype(np.float32))
        lines = (captions or {}).get(clip_id, [f"a person moves {clip_id}#a/DET person/NOUN move/VERB#0.0#0.0"])
        (root / "texts" / f"{clip_id}.txt").write_text("\n".join(lines) + "\n")
        if audio:
            rows = rng.normal(size=(n_frames + audio_extra_rows, AUDIO_DIM)).astype(np.float32)
            rows[:, 0] = np.arange(n_frames + audio_extra_rows)
            np.save(root / "audio_features" / f"{clip_id}.npy", rows)
    mean = rng.normal(size=263).astype(np.float32)
    std = rng.uniform(0.5, 2.0, size=263).astype(np.float32)
    np.save(root / "Mean.npy", mean)
    np.save(root / "Std.npy", std)
    ids = list(clips)
    (root / "train.txt").write_text("\n".join(ids) + "\n")
    (root / "all.txt").write_text("\n".join(ids) + "\n")
    (root / "manifest.json").write_text(json.dumps({"fps": 20}))
    return root


@pytest.fixture
def folder_dir(tmp_path):
    return make_folder(tmp_path / "conv", {"c0": 250, "c1": 80, "c2": 30, "c3": 10})


# -- folder checks ------------------------------------------------------------


def test_not_a_folder(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        ConvertedFolder(tmp_path / "nope")
    with pytest.raises(ParameterError, match="not a converted folder.*new_joint_vecs.*Mean.npy"):
        ConvertedFolder(tmp_path)


def test_missing_split_and_stats(folder_dir):
    for name in ("train.txt", "all.txt"):
        (folder_dir / name).unlink()
    with pytest.raises(ParameterError, match="no split list"):
        ConvertedFolder(folder_dir)
    (folder_dir / "train.txt").write_text("c0\n")
    np.save(folder_dir / "Std.npy", np.ones(262, dtype=np.float32))
    with pytest.raises(ParameterError, match=r"Std.npy.*\(263,\)"):
        ConvertedFolder(folder_dir)
    std = np.ones(263, dtype=np.float32)
    std[7] = 0.0
    np.save(folder_dir / "Std.npy", std)
    with pytest.raises(ParameterError, match="channel 7"):
        ConvertedFolder(folder_dir)


def test_split_ids(folder_dir):
    folder = ConvertedFolder(folder_dir)
    assert folder.available_splits() == ["all", "train"]
    assert folder.split_ids("train") == ["c0", "c1", "c2", "c3"]
    with pytest.raises(ParameterError, match="available splits"):
        folder.split_ids("test")
    (folder_dir / "test.txt").write_text("c0\n\nc1\nc0\n")
    with pytest.raises(ParameterError, match="'c0' is listed more than once"):
        folder.split_ids("test")


def test_shape_mismatch_and_missing_files(folder_dir):
    np.save(folder_dir / "new_joint_vecs" / "c1.npy", np.zeros((80, 262), dtype=np.float32))
    with pytest.raises(ParameterError, match=r"c1.npy must have shape \(T, 263\), got \(80, 262\)"):
        MotionWindows(folder_dir, min_frames=20)
    np.save(folder_dir / "new_joint_vecs" / "c1.npy", np.zeros((80, 263), dtype=np.float32))
    (folder_dir / "audio_features" / "c2.npy").unlink()
    with pytest.raises(ParameterError, match="audio features of clip 'c2' not found"):
        MotionWindows(folder_dir, min_frames=20)
    # Without audio, the missing audio file does not matter.
    assert len(MotionWindows(folder_dir, min_frames=20, audio=False)) == 3
    (folder_dir / "texts" / "c0.txt").unlink()
    with pytest.raises(ParameterError, match="captions of clip 'c0' not found"):
        MotionWindows(folder_dir, min_frames=20, audio=False)
    windows = MotionWindows(folder_dir, min_frames=20, audio=False, allow_missing_text=True)
    assert windows.item(0, np.random.default_rng(0))["caption"] == ""


def test_manifest_fps_must_agree(folder_dir):
    with pytest.raises(ParameterError, match="fps=20"):
        ConvertedFolder(folder_dir, fps=30)


# -- captions -----------------------------------------------------------------


def test_parse_caption_line():
    caption = parse_caption_line("a man kicks.#a/DET man/NOUN kick/VERB#1.5#3.0\n")
    assert caption == Caption("a man kicks.", ("a/DET", "man/NOUN", "kick/VERB"), 1.5, 3.0)
    assert caption.frame_span(100) == (30, 60)
    assert caption.frame_span(50) == (30, 50)
    whole = parse_caption_line("someone walks#someone/PRON walk/VERB#0.0#0.0")
    assert whole.whole_clip and whole.frame_span(77) == (0, 77)
    # text-to-motion reads NaN spans as the whole clip.
    assert parse_caption_line("x#x/X#nan#nan").whole_clip
    assert parse_caption_line("only text").tokens == ()
    with pytest.raises(ParameterError, match="4 '#'-separated fields"):
        parse_caption_line("a#b")
    with pytest.raises(ParameterError, match="seconds"):
        parse_caption_line("a#b/X#one#two")


# -- normalisation --------------------------------------------------------------


def test_training_std_divides_root_and_contacts_only(rng):
    std = rng.uniform(0.1, 1.0, size=263).astype(np.float32)
    biased = training_std(std, feat_bias=25.0)
    expected = std.copy()
    expected[[0, 1, 2, 3, 259, 260, 261, 262]] /= np.float32(25.0)
    np.testing.assert_array_equal(biased, expected)
    np.testing.assert_array_equal(training_std(std), std)
    assert biased is not std
    with pytest.raises(ParameterError, match="feat_bias"):
        training_std(std, feat_bias=0)


def test_normalize_roundtrip_and_feat_bias_amplification(rng):
    features = rng.normal(size=(2, 40, 263)).astype(np.float32)
    mean = rng.normal(size=263).astype(np.float32)
    std = rng.uniform(0.2, 2.0, size=263).astype(np.float32)
    plain = normalize(features, mean, std)
    np.testing.assert_allclose(plain, (features - mean) / std, rtol=1e-6)
    np.testing.assert_allclose(denormalize(plain, mean, std), features, atol=1e-5)
    biased = normalize(features, mean, training_std(std, feat_bias=5.0))
    np.testing.assert_allclose(biased[..., :4], 5.0 * plain[..., :4], rtol=1e-5)
    np.testing.assert_allclose(biased[..., 259:], 5.0 * plain[..., 259:], rtol=1e-5)
    np.testing.assert_array_equal(biased[..., 4:259], plain[..., 4:259])
    with pytest.raises(ParameterError, match="263"):
        normalize(features[..., :262], mean, std)


# -- windows --------------------------------------------------------------------


def test_windows_values_masks_and_alignment(folder_dir):
    windows = MotionWindows(folder_dir, max_frames=64, min_frames=24)
    assert windows.ids == ["c0", "c1", "c2"]
    assert windows.skipped.keys() == {"c3"} and "min_frames=24" in windows.skipped["c3"]
    assert windows.audio_dim == AUDIO_DIM
    folder = ConvertedFolder(folder_dir)
    batch = windows.batch([0, 1, 2, 0], np.random.default_rng(3))
    assert batch["motion"].shape == (4, 64, 263) and batch["motion"].dtype == np.float32
    assert batch["audio"].shape == (4, 64, AUDIO_DIM)
    np.testing.assert_array_equal(batch["length"], [64, 64, 30, 64])
    for row, clip_id in enumerate(batch["id"]):
        length, start = int(batch["length"][row]), int(batch["start"][row])
        raw = folder.load_features(clip_id)
        assert 0 <= start <= raw.shape[0] - length
        np.testing.assert_array_equal(batch["mask"][row], np.arange(64) < length)
        np.testing.assert_allclose(
            batch["motion"][row, :length], (raw[start : start + length] - folder.mean) / folder.std, rtol=1e-6
        )
        assert not batch["motion"][row, length:].any() and not batch["audio"][row, length:].any()
        # Audio column 0 holds the audio row index: the rows are the motion's frames.
        np.testing.assert_array_equal(batch["audio"][row, :length, 0], start + np.arange(length))
        assert batch["caption"][row] == f"a person moves {clip_id}"
        assert batch["tokens"][row] == ["a/DET", "person/NOUN", "move/VERB"]


def test_windows_are_deterministic_given_the_generator(folder_dir):
    windows = MotionWindows(folder_dir, max_frames=64)
    first = windows.random_batch(8, np.random.default_rng(11))
    again = windows.random_batch(8, np.random.default_rng(11))
    other = windows.random_batch(8, np.random.default_rng(12))
    for key in ("motion", "mask", "length", "start", "audio"):
        np.testing.assert_array_equal(first[key], again[key])
    assert first["id"] == again["id"]
    assert not (np.array_equal(first["start"], other["start"]) and first["id"] == other["id"])
    with pytest.raises(ParameterError, match="numpy.random.Generator"):
        windows.random_batch(2, 11)


def test_caption_spans_bound_the_window(tmp_path):
    lines = [
        "walks then kicks#walk/VERB#0.0#0.0",
        "kicks#kick/VERB#2.0#4.0",  # frames [40, 80)
    ]
    root = make_folder(tmp_path / "spans", {"a": 300}, captions={"a": lines})
    windows = MotionWindows(root, max_frames=196, min_frames=24)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(40):
        item = windows.item(0, rng)
        seen.add(item["caption"])
        if item["caption"] == "kicks":
            assert item["length"] == 40 and item["start"] == 40
            assert item["motion"][0, 5] == pytest.approx((40 - windows.mean[5]) / windows.std[5], rel=1e-6)
        else:
            assert item["length"] == 196 and 0 <= item["start"] <= 104
    assert seen == {"walks then kicks", "kicks"}
    # A span shorter than min_frames is not usable; the whole-clip caption still is.
    short = MotionWindows(root, min_frames=41)
    assert [c.text for c, _, _ in short._clips[0].captions] == ["walks then kicks"]


def test_unit_length_and_feat_bias(folder_dir):
    windows = MotionWindows(folder_dir, max_frames=62, min_frames=24, unit_length=4, feat_bias=25.0, audio=False)
    batch = windows.batch([0, 2], np.random.default_rng(0))
    np.testing.assert_array_equal(batch["length"], [60, 28])
    assert batch["audio"] is None
    folder = ConvertedFolder(folder_dir)
    np.testing.assert_allclose(windows.std[:4], folder.std[:4] / 25.0, rtol=1e-6)
    raw = folder.load_features("c0")[batch["start"][0]]
    np.testing.assert_allclose(batch["motion"][0, 0, :4], 25.0 * (raw[:4] - folder.mean[:4]) / folder.std[:4], rtol=1e-4)


def test_audio_row_mismatch(tmp_path):
    ok = make_folder(tmp_path / "ok", {"a": 50}, audio_extra_rows=2)
    windows = MotionWindows(ok)
    assert windows.lengths.tolist() == [50]
    bad = make_folder(tmp_path / "bad", {"a": 50}, audio_extra_rows=3)
    with pytest.raises(ParameterError, match="50 feature frames but 53 audio rows"):
        MotionWindows(bad)
    assert MotionWindows(bad, max_audio_mismatch=3).lengths.tolist() == [50]


def test_audio_stats(folder_dir):
    folder = ConvertedFolder(folder_dir)
    mean, std = audio_mean_std(folder, ["c0", "c1"])
    pooled = np.concatenate([folder.load_audio("c0"), folder.load_audio("c1")]).astype(np.float64)
    np.testing.assert_allclose(mean, pooled.mean(axis=0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(std, pooled.std(axis=0), rtol=1e-5)
    windows = MotionWindows(folder, max_frames=32, audio_stats=(mean, std))
    item = windows.item(1, np.random.default_rng(0))
    rows = folder.load_audio("c1")[item["start"] : item["start"] + 32]
    np.testing.assert_allclose(item["audio"], (rows - mean) / std, rtol=1e-5, atol=1e-5)


def test_epoch_visits_every_clip_once(folder_dir):
    windows = MotionWindows(folder_dir, max_frames=32, min_frames=10)
    batches = list(windows.epoch(3, np.random.default_rng(5)))
    assert [len(b["id"]) for b in batches] == [3, 1]
    assert sorted(sum((b["id"] for b in batches), [])) == ["c0", "c1", "c2", "c3"]
    assert [len(b["id"]) for b in windows.epoch(3, np.random.default_rng(5), drop_last=True)] == [3]


def test_reader_does_not_import_torch():
    code = "import sys, motionkit.data; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_real_humanml3d_clip(humanml3d_dir, tmp_path):
    # A folder made of the real release files: Mean/Std and one clip, with a split list.
    root = tmp_path / "hml"
    (root / "new_joint_vecs").mkdir(parents=True)
    (root / "texts").mkdir()
    os.symlink(humanml3d_dir / "new_joint_vecs" / "012314.npy", root / "new_joint_vecs" / "012314.npy")
    for name in ("Mean.npy", "Std.npy"):
        os.symlink(humanml3d_dir / name, root / name)
    (root / "test.txt").write_text("012314\n")
    (root / "texts" / "012314.txt").write_text("a person walks#a/DET person/NOUN walk/VERB#0.0#0.0\n")
    windows = MotionWindows(root, split="test", feat_bias=25.0, audio=None)
    assert windows.with_audio is False and windows.lengths.tolist() == [170]
    item = windows.item(0, np.random.default_rng(0))
    assert item["length"] == 170 and item["start"] == 0
    raw = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    std = np.load(humanml3d_dir / "Std.npy")
    mean = np.load(humanml3d_dir / "Mean.npy")
    expected_std = std.copy()
    expected_std[:4] /= 25.0
    expected_std[259:] /= 25.0
    np.testing.assert_allclose(item["motion"][:170], (raw - mean) / expected_std, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(denormalize(item["motion"][:170], windows.mean, windows.std), raw, atol=1e-5)


def test_reader_on_motionkit_demo_output(tmp_path):
    # The converter's own output (motionkit demo: synthetic AIST++ dances with click-track music).
    click_testing = pytest.importorskip("click.testing")
    from motionkit_cli.main import cli

    result = click_testing.CliRunner().invoke(cli, ["demo", "--workdir", str(tmp_path), "-n", "4", "-j", "1"])
    assert result.exit_code == 0, result.output
    root = tmp_path / "out"
    folder = ConvertedFolder(root)
    assert folder.fps == 20.0 and folder.has_audio and folder.has_texts
    windows = MotionWindows(folder, split="all", max_frames=196)
    assert windows.audio_dim == 35 and not windows.skipped
    for clip_id, length in zip(windows.ids, windows.lengths):
        assert folder.load_features(clip_id).shape[0] == length == folder.load_audio(clip_id).shape[0]
    batch = windows.random_batch(4, np.random.default_rng(0))
    assert np.all(np.isfinite(batch["motion"])) and all(batch["caption"])
    np.testing.assert_array_equal(batch["mask"].sum(axis=1), batch["length"])
    row = 0
    raw = folder.load_features(batch["id"][row])[batch["start"][row] : batch["start"][row] + batch["length"][row]]
    np.testing.assert_allclose(denormalize(batch["motion"][row, : batch["length"][row]], windows.mean, windows.std), raw, rtol=1e-5, atol=1e-5)
