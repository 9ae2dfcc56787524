"""Pinned behaviour of the per-clip conversion job (``motionkit.convert.jobs``, issue 25).

One clip is converted through :func:`clip_job` with a loader of our own (60 FPS, 24 joints,
float32, extra arrays, span captions, slice arrays, an audio track one row short), and every
file, the index row, the training slices' rows and the done marker are compared with values
worked out independently:

- the 20-FPS joints are the source cut by hand (``joints[::3, :22]``: 60 -> 20 FPS is a stride),
  their features those of ``joints_to_hml263`` on that cut (the reference the converter must
  reproduce), the slices' features those of the same cut rows ``[start:end]``;
- the slice windows follow the documented rule of ``slicing.py`` worked out by hand below;
- the index columns are those of docs/converters.md, the marker's keys those the resume reads;
- error messages are pinned word for word.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from motionkit.audio import audio_features
from motionkit.convert.dataset import AudioTrack, Clip, InputError, Motion
from motionkit.convert.jobs import RunState, base_row, clip_job, format_error, track_job
from motionkit.convert.slicing import SliceSpec
from motionkit.exceptions import MotionkitError
from motionkit.features import hml263_to_joints, joints_to_hml263
from motionkit.synthetic import click_track, walking, write_wav

SEQ = "gWA_sFM_c01_d25_mWA0_ch01"
COLUMNS = ("id", "source", "split", "input", "genre", "dancer", "status", "fps_in", "frames_in", "frames",
           "seconds", "kind", "sequence", "frame_start", "frame_end")
CAPTIONS = ["a person walks#a/DET person/NOUN walk/VERB#0.0#0.0", "someone strolls forward#0.0#0.0"]
# 331 frames at 60 FPS = 5.51667 s -> 111 frames at 20 FPS (0, 3, ..., 330), 110 feature rows.
FRAMES_60 = 331
# A 81-frame window (4.05 s) every 20 frames: starts 0 and 20 (20 + 81 = 101 <= 110.33 source frames),
# 40 + 81 > 111; the tail window ends at the last frame: (30, 111).
SPEC = SliceSpec(window_s=4.05, stride_s=1.0, tail="end", name="test")
RANGES = [(0, 81), (20, 101), (30, 111)]


def source_joints() -> np.ndarray:
    body = walking(FRAMES_60)
    extra = body[:, [20, 21]] + [0.0, 0.05, 0.0]  # two more joints (hands) that the 22-joint body ignores
    return np.concatenate([body, extra], axis=1).astype(np.float32)


def span_captions(start_s, end_s):
    return [f"span {start_s:.4f} {end_s:.4f}", "a second line"]


def slice_arrays(start, end):
    return {"extra60": np.full((end - start, 2), start + end / 1000.0, dtype=np.float64)}


def loader(clip, raw):
    assert raw == Path(clip.input_path).read_bytes()
    joints = source_joints()
    return Motion(joints=joints, fps=60.0, captions=CAPTIONS,
                  extra_arrays={"extra60": joints[:, :3].astype(np.float64)},
                  span_captions=span_captions, slice_arrays=slice_arrays)


def failing_loader(clip, raw):
    raise ValueError("broken\nfile")


def make_state(out, *, slicing=SPEC, overwrite=False, loader=loader, fps=20.0):
    return RunState(out=str(out), fps=fps, source="aistpp", overwrite=overwrite, fingerprint="fp-1",
                    loader=loader, resample="auto", track_sha256={"mWA0": "audio-sha"}, slicing=slicing)


def make_clip(root, split="train", track="mWA0"):
    path = root / f"{SEQ}.pkl"
    if not path.exists():
        path.write_bytes(b"not really a pickle: the loader above ignores it")
    return Clip(seq_id=SEQ, input_path=str(path), input_name=f"{SEQ}.pkl", split=split,
                info={"genre": "gWA", "dancer": None, "not_a_column": "x"}, track=track)


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    root = tmp_path_factory.mktemp("jobs")
    out = root / "out"
    rng = np.random.default_rng(3)
    track_rows = rng.normal(size=(109, 35)).astype(np.float32)  # one row short of the 110 feature rows
    (out / ".motionkit" / "audio").mkdir(parents=True)
    np.save(out / ".motionkit" / "audio" / "mWA0.npy", track_rows)
    clip = make_clip(root)
    row = base_row(clip, "aistpp", COLUMNS)
    result = clip_job(make_state(out), (clip, row))
    return root, out, clip, row, track_rows, result


def expected_row():
    return {"id": SEQ, "source": "aistpp", "split": "train", "input": f"{SEQ}.pkl", "genre": "gWA", "dancer": "",
            "status": "ok", "fps_in": 60.0, "frames_in": 331, "frames": 110, "seconds": 5.5167, "kind": "sequence",
            "sequence": SEQ, "frame_start": 0, "frame_end": 110}


def expected_slice_rows(split="train"):
    rows = []
    for k, (start, end) in enumerate(RANGES):
        rows.append({**expected_row(), "split": split, "id": f"{SEQ}_slice{k}", "frames_in": "",
                     "frames": end - start - 1, "seconds": round((end - start) * 0.05, 4), "kind": "slice",
                     "frame_start": start, "frame_end": end - 1})
    return rows


def test_base_row_fills_the_columns_from_the_clip(converted):
    row = converted[3]
    assert row == {"id": SEQ, "source": "aistpp", "split": "train", "input": f"{SEQ}.pkl", "genre": "gWA",
                   "dancer": "", "status": "", "fps_in": "", "frames_in": "", "frames": "", "seconds": "",
                   "kind": "", "sequence": "", "frame_start": "", "frame_end": ""}
    assert [type(value) for value in row.values()] == [str] * len(COLUMNS)


def test_clip_job_result_row_and_slices(converted):
    root, out, clip, row, track_rows, result = converted
    assert result.error is None and not result.resumed and not result.kept
    assert result.input_sha256 == hashlib.sha256(Path(clip.input_path).read_bytes()).hexdigest()
    assert result.row == expected_row()
    assert [type(result.row[c]) for c in ("fps_in", "frames_in", "seconds")] == [float, int, float]
    assert result.slices == expected_slice_rows()
    assert [type(r["seconds"]) for r in result.slices] == [float] * 3  # 4.05, not round()'s int 4


def test_every_output_file(converted):
    root, out, clip, row, track_rows, result = converted
    joints = source_joints().astype(np.float64)
    joints_20 = joints[::3, :22]
    assert len(joints_20) == 111
    features = joints_to_hml263(joints_20).astype(np.float32)
    saved = np.load(out / "new_joint_vecs" / f"{SEQ}.npy")
    assert saved.dtype == np.float32 and saved.shape == (110, 263)
    np.testing.assert_allclose(saved, features, rtol=0, atol=1e-5)
    saved_joints = np.load(out / "new_joints" / f"{SEQ}.npy")
    assert saved_joints.dtype == np.float32
    np.testing.assert_allclose(saved_joints, hml263_to_joints(features), rtol=0, atol=1e-5)
    extra = np.load(out / "extra60" / f"{SEQ}.npy")
    assert extra.dtype == np.float32 and extra.shape == (331, 3, 3)
    np.testing.assert_array_equal(extra, joints[:, :3].astype(np.float32))
    audio = np.load(out / "audio_features" / f"{SEQ}.npy")
    np.testing.assert_array_equal(audio, np.concatenate([track_rows, track_rows[-1:]]))  # padded by its last row
    assert (out / "texts" / f"{SEQ}.txt").read_text() == "".join(line + "\n" for line in CAPTIONS)
    padded = np.concatenate([track_rows, track_rows[-1:]])
    for k, (start, end) in enumerate(RANGES):
        name = f"{SEQ}_slice{k}"
        cut = joints_to_hml263(joints_20[start:end]).astype(np.float32)
        got = np.load(out / "new_joint_vecs" / f"{name}.npy")
        assert got.dtype == np.float32
        np.testing.assert_allclose(got, cut, rtol=0, atol=1e-5)
        got_joints = np.load(out / "new_joints" / f"{name}.npy")
        assert got_joints.dtype == np.float32
        np.testing.assert_allclose(got_joints, hml263_to_joints(cut), rtol=0, atol=1e-5)
        got_extra = np.load(out / "extra60" / f"{name}.npy")
        assert got_extra.dtype == np.float32
        np.testing.assert_array_equal(got_extra, np.full((end - start, 2), start + end / 1000.0, np.float32))
        np.testing.assert_array_equal(np.load(out / "audio_features" / f"{name}.npy"), padded[start:end - 1])
        assert (out / "texts" / f"{name}.txt").read_text() == f"span {start / 20:.4f} {end / 20:.4f}\na second line\n"


def test_done_marker(converted):
    root, out, clip, row, track_rows, result = converted
    marker = json.loads((out / ".motionkit" / "done" / f"{SEQ}.json").read_text())
    assert sorted(marker) == ["audio_sha256", "fingerprint", "input_sha256", "outputs", "row", "slices"]
    assert marker["input_sha256"] == hashlib.sha256(Path(clip.input_path).read_bytes()).hexdigest()
    assert marker["fingerprint"] == "fp-1" and marker["audio_sha256"] == "audio-sha"
    assert marker["row"] == expected_row() and marker["slices"] == expected_slice_rows()
    outputs = {f"{folder}/{SEQ}.npy": n for folder, n in
               [("extra60", 331), ("new_joints", 110), ("new_joint_vecs", 110), ("audio_features", 110)]}
    for k, (start, end) in enumerate(RANGES):
        name = f"{SEQ}_slice{k}"
        outputs.update({f"new_joint_vecs/{name}.npy": end - start - 1, f"new_joints/{name}.npy": end - start - 1,
                        f"extra60/{name}.npy": end - start, f"audio_features/{name}.npy": end - start - 1})
    assert marker["outputs"] == outputs


def test_resume_takes_the_split_of_this_run(converted):
    root, out, clip, row, track_rows, result = converted
    moved = make_clip(root, split="val")
    again = clip_job(make_state(out), (moved, base_row(moved, "aistpp", COLUMNS)))
    assert again.resumed and again.error is None and not again.kept
    assert again.input_sha256 == result.input_sha256
    assert again.row == {**expected_row(), "split": "val"}
    assert again.slices == expected_slice_rows("val")


def test_a_missing_slice_text_redoes_the_clip(tmp_path):
    out = tmp_path / "out"
    clip = make_clip(tmp_path, track=None)
    state = make_state(out)
    assert clip_job(state, (clip, base_row(clip, "aistpp", COLUMNS))).error is None
    (out / "texts" / f"{SEQ}_slice1.txt").unlink()
    again = clip_job(state, (clip, base_row(clip, "aistpp", COLUMNS)))
    assert not again.resumed and again.error is None
    assert (out / "texts" / f"{SEQ}_slice1.txt").read_text() == "span 1.0000 5.0500\na second line\n"
    marker = json.loads((out / ".motionkit" / "done" / f"{SEQ}.json").read_text())
    assert marker["audio_sha256"] is None and "audio_features/" not in json.dumps(marker["outputs"])
    # A marker of an earlier version (no "slices" key) of a clip without slices still resumes.
    plain = make_state(tmp_path / "plain", slicing=None)
    first = clip_job(plain, (clip, base_row(clip, "aistpp", COLUMNS)))
    assert first.slices == [] and not list((tmp_path / "plain" / "texts").glob("*_slice*"))
    done = tmp_path / "plain" / ".motionkit" / "done" / f"{SEQ}.json"
    marker = json.loads(done.read_text())
    assert marker.pop("slices") == []
    done.write_text(json.dumps(marker))
    resumed = clip_job(plain, (clip, base_row(clip, "aistpp", COLUMNS)))
    assert resumed.resumed and resumed.slices == [] and resumed.row["frames"] == 110


def test_a_window_must_fit_in_the_source_duration(tmp_path):
    # 4.05-s windows every 1.5 s, tail dropped: starts 0 and 30, but 30 + 81 = 111 > 110.33 frames of source.
    clip = make_clip(tmp_path, track=None)
    state = make_state(tmp_path / "out", slicing=SliceSpec(window_s=4.05, stride_s=1.5, tail="drop"))
    result = clip_job(state, (clip, base_row(clip, "aistpp", COLUMNS)))
    assert [(r["id"], r["frame_start"], r["frame_end"]) for r in result.slices] == [(f"{SEQ}_slice0", 0, 80)]


def test_a_failed_overwrite_keeps_the_old_clip(tmp_path):
    out = tmp_path / "out"
    clip = make_clip(tmp_path, track=None)
    row = base_row(clip, "aistpp", COLUMNS)
    sha = hashlib.sha256(Path(clip.input_path).read_bytes()).hexdigest()
    assert clip_job(make_state(out, slicing=None), (clip, row)).error is None
    kept = clip_job(make_state(out, slicing=None, overwrite=True, loader=failing_loader), (clip, row))
    assert kept.kept and not kept.resumed and kept.error == "ValueError: broken file"
    assert kept.input_sha256 == sha and kept.row == expected_row() and kept.slices == []
    failed = clip_job(make_state(tmp_path / "other", loader=failing_loader), (clip, row))
    assert failed.error == "ValueError: broken file" and failed.input_sha256 == sha and not failed.kept
    assert failed.row == {**row, "status": "failed"}


def test_unreadable_inputs(tmp_path):
    row = {"id": "x", "status": ""}
    missing = Clip(seq_id="x", input_path=str(tmp_path / "x.pkl"), input_name="x.pkl")
    result = clip_job(make_state(tmp_path / "out"), (missing, row))
    assert result.error == "cannot read x.pkl: No such file or directory"
    assert result.row == {"id": "x", "status": "failed"} and result.input_sha256 is None
    folder = Clip(seq_id="x", input_path=str(tmp_path), input_name="x.pkl")
    result = clip_job(make_state(tmp_path / "out"), (folder, row))
    assert result.error == f"cannot read x.pkl: {tmp_path}: not a regular file (a folder); refused"
    assert result.row == {"id": "x", "status": "failed"}


def bad_joints(joints, fps=60.0):
    return lambda clip, raw: Motion(joints=joints, fps=fps)


@pytest.mark.parametrize("joints, message", [
    (np.zeros((5, 21, 3)), "the loader produced joints of shape (5, 21, 3)"),
    (np.zeros((5, 22, 2)), "the loader produced joints of shape (5, 22, 2)"),
    (np.zeros((5, 66)), "the loader produced joints of shape (5, 66)"),
    (walking(3), "too short: 3 frames at 60 FPS give 1 frame at 20 FPS (the 263-dim features need at least 2)"),
])
def test_loader_output_refused(tmp_path, joints, message):
    clip = make_clip(tmp_path, track=None)
    result = clip_job(make_state(tmp_path / "out", loader=bad_joints(joints)), (clip, {"id": SEQ}))
    assert result.error == message and result.row == {"id": SEQ, "status": "failed"}


def test_two_frames_at_20_fps_are_enough(tmp_path):
    clip = make_clip(tmp_path, track=None)
    joints = walking(4)  # frames 0 and 3
    result = clip_job(make_state(tmp_path / "out", slicing=None, loader=bad_joints(joints)), (clip, {"id": SEQ}))
    assert result.error is None and result.row["frames"] == 1 and result.row["frames_in"] == 4
    np.testing.assert_allclose(np.load(tmp_path / "out" / "new_joint_vecs" / f"{SEQ}.npy"),
                               joints_to_hml263(joints[::3]).astype(np.float32), atol=1e-5)


def test_format_error():
    assert format_error(InputError("a\nb ")) == "a b"
    assert format_error(InputError("")) == "InputError"
    assert format_error(MotionkitError()) == "MotionkitError"
    assert format_error(ValueError("line one\nline two")) == "ValueError: line one line two"
    assert format_error(KeyError()) == "KeyError"
    assert format_error(OSError(" ")) == "OSError"


def test_track_job_cache(tmp_path):
    wav = tmp_path / "mWA0.wav"
    write_wav(wav, click_track(1.5, bpm=120.0), 16000)
    track = AudioTrack(key="mWA0", path=str(wav), input_name="mWA0.wav", start_bpm=120.0)
    out = tmp_path / "out"
    state = make_state(out, fps=30.0)
    result = track_job(state, track)
    sha = hashlib.sha256(wav.read_bytes()).hexdigest()
    assert (result.key, result.sha256, result.error) == ("mWA0", sha, None)
    cache = out / ".motionkit" / "audio" / "mWA0.npy"
    np.testing.assert_array_equal(np.load(cache), audio_features(wav, fps=30.0, start_bpm=120.0))
    assert json.loads((out / ".motionkit" / "audio" / "mWA0.json").read_text()) == {
        "sha256": sha, "recipe": "edge-baseline-35d/v1", "fps": 30.0, "start_bpm": 120.0}
    np.save(cache, np.zeros((3, 35), np.float32))  # a matching cache is taken as it is
    assert track_job(state, track).error is None and np.load(cache).shape == (3, 35)
    assert track_job(make_state(out, fps=30.0, overwrite=True), track).error is None
    assert np.load(cache).shape == audio_features(wav, fps=30.0, start_bpm=120.0).shape
    gone = AudioTrack(key="mBR0", path=str(tmp_path / "mBR0.wav"), input_name="mBR0.wav")
    assert (track_job(state, gone).key, track_job(state, gone).error) == (
        "mBR0", f"missing audio file {tmp_path / 'mBR0.wav'}")


def test_another_target_rate_cuts_pads_and_rounds_at_that_rate(tmp_path):
    # RunState.fps = 30: 331 frames at 60 FPS -> 166 frames (stride 2), 165 feature rows.  A 121-frame window
    # (121 / 30 = 4.0333 s) every 30 frames: starts 0 and 30 (30 + 121 = 151 <= 165.5), tail (45, 166).
    # The track is 25 rows short: within the one second (30 rows) of padding at 30 FPS.
    out = tmp_path / "out"
    track_rows = np.arange(140 * 35, dtype=np.float32).reshape(140, 35)
    (out / ".motionkit" / "audio").mkdir(parents=True)
    np.save(out / ".motionkit" / "audio" / "mWA0.npy", track_rows)
    clip = make_clip(tmp_path)
    spec = SliceSpec(window_s=121 / 30, stride_s=1.0, tail="end")
    result = clip_job(make_state(out, slicing=spec, fps=30.0), (clip, base_row(clip, "aistpp", COLUMNS)))
    assert result.error is None
    assert (result.row["frames"], result.row["seconds"]) == (165, 5.5167)
    padded = np.concatenate([track_rows, np.repeat(track_rows[-1:], 25, axis=0)])
    np.testing.assert_array_equal(np.load(out / "audio_features" / f"{SEQ}.npy"), padded)
    assert [(r["frame_start"], r["frame_end"], r["seconds"]) for r in result.slices] == [
        (0, 120, 4.0333), (30, 150, 4.0333), (45, 165, 4.0333)]
    joints_30 = source_joints().astype(np.float64)[::2, :22]
    np.testing.assert_allclose(np.load(out / "new_joint_vecs" / f"{SEQ}_slice2.npy"),
                               joints_to_hml263(joints_30[45:166]).astype(np.float32), rtol=0, atol=1e-5)
    assert (out / "texts" / f"{SEQ}_slice1.txt").read_text() == "span 1.0000 5.0333\na second line\n"
