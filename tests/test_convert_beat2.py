"""``motionkit convert beat`` on a synthetic BEAT2 folder (SMPL-X npz, 30 FPS, wav, TextGrid)."""

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit.body import SMPL_MALE_REST_JOINTS, SMPL_PARENTS_24
from motionkit.convert.beat2 import beat_conversion
from motionkit.synthetic import synthesize_dance, write_wav
from motionkit.convert.runner import run_conversion
from motionkit.data import parse_caption_line
from motionkit.exceptions import MotionkitError
from motionkit.features import joints_to_hml263
from motionkit_cli.main import cli
from independent_fk import reference_fk

CLIPS = {  # id: (frames at 30 FPS, split, words); >= 98 frames: each has a training slice of >= 64 rows
    "2_scott_0_1_1": (125, "train", ["hello", "everyone", "today"]),
    "2_scott_0_2_2": (110, "train", ["we", "talk", "about", "gestures"]),
    "4_lawrence_0_3_3": (100, "val", ["I", "think", "so"]),
    "4_lawrence_1_1_1": (98, "test", ["yes"]),
}
BAD = {"2_scott_0_9_9": "missing keys", "2_scott_0_8_8": "nan", "2_scott_0_7_7": "no wav", "2_scott_0_6_6": "no textgrid"}


def long_textgrid(words, seconds):
    """Praat long text format, with silences between words."""
    intervals, time = [], 0.0
    step = seconds / (2 * len(words) + 1)
    for word in words:
        intervals += [(time, time + step, ""), (time + step, time + 2 * step, word)]
        time += 2 * step
    intervals.append((time, seconds, "sil"))
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {seconds}",
             "tiers? <exists>", "size = 2", "item []:", "    item [1]:", '        class = "IntervalTier"',
             '        name = "words"', "        xmin = 0", f"        xmax = {seconds}",
             f"        intervals: size = {len(intervals)}"]
    for number, (start, end, text) in enumerate(intervals, 1):
        lines += [f"        intervals [{number}]:", f"            xmin = {start}", f"            xmax = {end}",
                  f'            text = "{text}"']
    lines += ["    item [2]:", '        class = "IntervalTier"', '        name = "phones"', "        xmin = 0",
              f"        xmax = {seconds}", "        intervals: size = 1", "        intervals [1]:",
              "            xmin = 0", f"            xmax = {seconds}", '            text = "AH"']
    return "\n".join(lines) + "\n"


def to_20fps(joints_30):
    """Linear interpolation at t = k / 20 s, i.e. at input frame 1.5 k (written out independently)."""
    count = (len(joints_30) - 1) * 2 // 3 + 1
    position = np.arange(count) * 1.5
    low = np.floor(position).astype(int)
    high = np.minimum(low + 1, len(joints_30) - 1)
    weight = (position - low)[:, None, None]
    return joints_30[low] * (1 - weight) + joints_30[high] * weight


def beat_motion(frames, seed):
    rng = np.random.default_rng(seed)
    dance = synthesize_dance(frames, bpm=90, seed=seed, fps=30)
    poses = np.zeros((frames, 165))
    poses[:, :66] = dance["smpl_poses"][:, :66] * 0.5  # calmer than a dance
    poses[:, 66:] = rng.normal(0, 0.1, (frames, 99))  # jaw, eyes, hands: must not matter
    trans = dance["smpl_trans"] / dance["smpl_scaling"][0] * np.array([0.3, 1.0, 0.3])
    return {"poses": poses, "trans": trans, "betas": rng.normal(0, 1, 300), "expressions": np.zeros((frames, 100)),
            "mocap_frame_rate": np.array(30), "gender": np.array("neutral"), "model": np.array("smplx2020")}


@pytest.fixture(scope="module")
def beat_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("beat") / "beat_english_v2.0.0"
    for folder in ("smplxflame_30", "wave16k", "textgrid"):
        (root / folder).mkdir(parents=True)
    rng = np.random.default_rng(5)
    for seed, (clip, (frames, _, words)) in enumerate(list(CLIPS.items()) + [(b, (60, "train", ["x"])) for b in BAD]):
        data = beat_motion(frames, seed)
        if BAD.get(clip) == "missing keys":
            del data["trans"]
        if BAD.get(clip) == "nan":
            data["poses"][10, 4] = np.nan
        np.savez(root / "smplxflame_30" / f"{clip}.npz", **data)
        seconds = frames / 30.0
        if BAD.get(clip) != "no wav":
            write_wav(root / "wave16k" / f"{clip}.wav", 0.1 * rng.standard_normal(int(16000 * seconds)), 16000)
        if BAD.get(clip) != "no textgrid":
            (root / "textgrid" / f"{clip}.TextGrid").write_text(long_textgrid(words, seconds))
    with open(root / "train_test_split.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["id", "type"])
        for clip, (_, split, _) in CLIPS.items():
            writer.writerow([clip, split])
        for clip in BAD:
            writer.writerow([clip, "train"])
    return root


@pytest.fixture(scope="module")
def smplx_model_file(tmp_path_factory):
    """A synthetic SMPL-X-layout model (55 joints, 300 shape + 100 expression directions)."""
    rng = np.random.default_rng(11)
    vertices, joints = 200, 55
    regressor = np.zeros((joints, vertices))
    for joint in range(joints):
        chosen = rng.choice(vertices, 5, replace=False)
        regressor[joint, chosen] = 0.2
    template = rng.normal(0, 0.3, (vertices, 3))
    # Put the first 22 rest joints near the SMPL skeleton so the body is plausible.
    template += (np.linalg.pinv(regressor[:22]) @ (SMPL_MALE_REST_JOINTS[:22] - regressor[:22] @ template))
    parents = np.array(list(SMPL_PARENTS_24[:22]) + [15, 15, 15] + [20] * 15 + [21] * 15)
    model = {
        "v_template": template,
        "shapedirs": rng.normal(0, 0.0005, (vertices, 3, 400)),
        "J_regressor": regressor,
        "kintree_table": np.stack([np.where(parents < 0, 4294967295, parents), np.arange(joints)]).astype(np.int64),
    }
    path = tmp_path_factory.mktemp("models") / "SMPLX_NEUTRAL_2020.npz"
    np.savez(path, **model)
    return path, model


def test_features_equal_hml263_of_independent_fk_and_linear_30_to_20(beat_root, tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["convert", "beat", str(beat_root), str(out), "--jobs", "1", "--quiet"])
    assert result.exit_code == 1  # the bad clips
    assert "embedded SMPL MALE" in result.output  # says it is an approximation without --body-model
    for clip, (frames, _, _) in CLIPS.items():
        data = np.load(beat_root / "smplxflame_30" / f"{clip}.npz")
        joints_30 = reference_fk(data["poses"][:, :66].reshape(-1, 22, 3), SMPL_MALE_REST_JOINTS[:22],
                                 SMPL_PARENTS_24[:22], data["trans"])
        features = np.load(out / "new_joint_vecs" / f"{clip}.npy")
        np.testing.assert_allclose(features, joints_to_hml263(to_20fps(joints_30)), atol=1e-4)
        assert len(features) == (frames - 1) * 2 // 3  # T20 - 1
        assert np.load(out / "audio_features" / f"{clip}.npy").shape == (len(features), 35)
    assert not (out / "joints60").exists()

    with open(out / "errors.csv", newline="") as handle:
        errors = {row["id"]: row["error"] for row in csv.DictReader(handle)}
    assert set(errors) == set(BAD)
    assert "missing keys: trans" in errors["2_scott_0_9_9"]
    assert "NaN" in errors["2_scott_0_8_8"]
    assert "missing audio" in errors["2_scott_0_7_7"]
    assert "missing transcript" in errors["2_scott_0_6_6"]

    for split in ("train", "val", "test"):
        expected = sorted(c for c, v in CLIPS.items() if v[1] == split)
        assert (out / f"full_{split}.txt").read_text().split() == expected
        assert (out / f"{split}.txt").read_text().split() == [f"{c}_slice0" for c in expected]  # shorter than 10 s
    with open(out / "index.csv", newline="") as handle:
        index = {row["id"]: row for row in csv.DictReader(handle)}
    assert index["4_lawrence_0_3_3"]["speaker"] == "4_lawrence" and index["4_lawrence_0_3_3"]["fps_in"] == "30.0"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["source"] == "beat2" and manifest["options"]["resample_30_to_20"] == "linear"
    assert "smplxflame_30/2_scott_0_1_1.npz" in manifest["inputs"]
    assert "wave16k/2_scott_0_1_1.wav" in manifest["inputs"]


def test_texts_are_the_spoken_transcript(beat_root, tmp_path):
    out = tmp_path / "out"
    run_conversion(beat_conversion(beat_root, out, audio=False), jobs=1)
    for clip, (_, _, words) in CLIPS.items():
        (line,) = (out / "texts" / f"{clip}.txt").read_text().splitlines()
        parsed = parse_caption_line(line)
        assert parsed.text == 'a person says "' + " ".join(words) + '"'
        assert list(parsed.tokens[3:]) == [f"{w.lower()}/OTHER" for w in words]


def test_body_model_gives_shape_aware_rest_joints(beat_root, smplx_model_file, tmp_path):
    path, model = smplx_model_file
    out = tmp_path / "out"
    summary = run_conversion(beat_conversion(beat_root, out, audio=False, body_model=path), jobs=2)
    assert summary.counts.ok == len(CLIPS) + 1  # without audio, the clip lacking its wav converts too
    for clip in CLIPS:
        data = np.load(beat_root / "smplxflame_30" / f"{clip}.npz")
        # Closed form rest joints for this clip's 300 betas (expressions zero).
        rest = model["J_regressor"] @ (model["v_template"] + model["shapedirs"][:, :, :300] @ data["betas"])
        joints_30 = reference_fk(data["poses"][:, :66].reshape(-1, 22, 3), rest[:22], SMPL_PARENTS_24[:22],
                                 data["trans"])
        np.testing.assert_allclose(np.load(out / "new_joint_vecs" / f"{clip}.npy"),
                                   joints_to_hml263(to_20fps(joints_30)), atol=1e-4)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"]["body_model"]["path"] == "SMPLX_NEUTRAL_2020.npz"


def test_stride_is_refused_for_30_fps(beat_root, tmp_path):
    with pytest.raises(MotionkitError, match="stride"):
        beat_conversion(beat_root, tmp_path / "out", resample="stride")


def test_second_body_model_in_one_process_gets_its_own_rest_joints(beat_root, smplx_model_file, tmp_path):
    """Rest joints were once cached on the betas alone: a second --body-model got the first one's joints."""
    path_a, model_a = smplx_model_file
    rng = np.random.default_rng(3)
    model_b = dict(model_a, v_template=model_a["v_template"] + rng.normal(0, 0.03, model_a["v_template"].shape))
    path_b = tmp_path / "model_b" / "SMPLX_NEUTRAL_2020.npz"
    path_b.parent.mkdir()
    np.savez(path_b, **model_b)
    outputs = {}
    for name, path in (("a", path_a), ("b", path_b)):  # jobs=1: both in this process
        run_conversion(beat_conversion(beat_root, tmp_path / name, audio=False, body_model=path), jobs=1)
        outputs[name] = {clip: np.load(tmp_path / name / "new_joint_vecs" / f"{clip}.npy") for clip in CLIPS}
    for clip in CLIPS:
        data = np.load(beat_root / "smplxflame_30" / f"{clip}.npz")
        for name, model in (("a", model_a), ("b", model_b)):
            rest = model["J_regressor"] @ (model["v_template"] + model["shapedirs"][:, :, :300] @ data["betas"])
            joints_30 = reference_fk(data["poses"][:, :66].reshape(-1, 22, 3), rest[:22], SMPL_PARENTS_24[:22],
                                     data["trans"])
            np.testing.assert_allclose(outputs[name][clip], joints_to_hml263(to_20fps(joints_30)), atol=1e-4)
        # The two bodies must give visibly different features, or this test could not fail.
        assert np.abs(outputs["a"][clip] - outputs["b"][clip]).max() > 1e-2


def test_without_body_model_the_measured_approximation_is_stated(beat_root, tmp_path):
    conversion = beat_conversion(beat_root, tmp_path / "out", audio=False)
    assert any("2.7 cm on average and 10 cm at worst" in warning for warning in conversion.warnings)
    run_conversion(conversion, jobs=1)
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert "2.7 cm on average and 10 cm at worst" in manifest["options"]["body_model"]["approximation_error"]
