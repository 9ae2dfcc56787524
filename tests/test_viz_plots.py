"""Beat plots show exactly what the BAS used; the feature heat map shows the 263 channels by group."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from motionkit.body.safe_pickle import safe_load_pickle  # noqa: E402
from motionkit.features import HML263_LAYOUT, kinematic_beats  # noqa: E402
from motionkit.metrics import beat_align_score  # noqa: E402
from motionkit.metrics.bas import beat_alignment_pairs  # noqa: E402
from motionkit.viz import beat_alignment, plot_beats, plot_features  # noqa: E402


def artist(figure, gid):
    found = [a for ax in figure.axes for a in ax.get_children() if a.get_gid() == gid]
    assert len(found) == 1, gid
    return found[0]


@pytest.mark.parametrize("variant", ["bailando", "fact"])
def test_pairs_are_the_nearest_beats_and_average_to_the_score(rng, variant):
    music = np.sort(rng.choice(600, 25, replace=False)).astype(float)
    motion = np.sort(rng.choice(600, 40, replace=False)).astype(float)
    queries, nearest, scores = beat_alignment_pairs(music, motion, sigma=3, variant=variant)
    query_set, target_set = (music, motion) if variant == "bailando" else (motion, music)
    distance = np.abs(query_set[:, None] - target_set[None, :])  # brute force, independent of searchsorted
    np.testing.assert_array_equal(queries, query_set)
    np.testing.assert_allclose(np.abs(queries - nearest), distance.min(axis=1))
    np.testing.assert_allclose(scores, np.exp(-distance.min(axis=1) ** 2 / 18.0))
    assert scores.mean() == pytest.approx(beat_align_score(music, motion, sigma=3, variant=variant), abs=1e-15)


def test_pairs_of_empty_sets_are_empty():
    assert all(a.size == 0 for a in beat_alignment_pairs([], [3.0, 4.0]))
    assert all(a.size == 0 for a in beat_alignment_pairs([3.0], [], variant="fact"))


def dance_60fps(aistpp_dir, clip="gBR_sBM_cAll_d04_mBR2_ch08"):
    from motionkit.body.kinematics import smpl_joints

    data = safe_load_pickle((aistpp_dir / "motions" / f"{clip}.pkl").read_bytes())
    trans = np.asarray(data["smpl_trans"], dtype=np.float64) / float(np.asarray(data["smpl_scaling"]).ravel()[0])
    return smpl_joints(np.asarray(data["smpl_poses"], dtype=np.float64), translation=trans)


@pytest.mark.parametrize("protocol", ["bailando", "fact"])
def test_beat_plot_markers_are_the_kinematic_beats_and_its_bas_is_evals(tmp_path, aistpp_dir, protocol):
    from motionkit.evaluation.dance import evaluate_dance

    joints = dance_60fps(aistpp_dir)[:, :22]
    music = np.arange(12.0, joints.shape[0], 30.0)  # a 120-BPM beat grid at 60 FPS
    alignment = beat_alignment(joints, music, protocol=protocol)
    figure = plot_beats(alignment, title="gBR")
    variant = "fact" if protocol == "fact" else "bailando"
    expected = kinematic_beats(joints, variant=variant)
    if protocol == "fact":
        expected = expected[expected >= 120]
    marker_frames = artist(figure, "motion_beats").get_xdata() * 60
    np.testing.assert_allclose(marker_frames, expected, atol=1e-9)
    # The markers sit on the plotted speed curve.
    speed = artist(figure, "speed")
    np.testing.assert_allclose(artist(figure, "motion_beats").get_ydata(), speed.get_ydata()[expected])
    music_lines = artist(figure, "music_beats").get_segments()
    np.testing.assert_allclose([s[0][0] * 60 for s in music_lines], alignment.music_beats)
    # Same number as motionkit eval on the same clip and beats (60-FPS joints, beat file).
    (tmp_path / "pred").mkdir()
    (tmp_path / "music").mkdir()
    np.save(tmp_path / "pred" / "gBR_sBM_cAll_d04_mBR2_ch08.npy", joints.astype(np.float32))
    np.save(tmp_path / "music" / "gBR_sBM_cAll_d04_mBR2_ch08.npy", music)
    result = evaluate_dance(tmp_path / "pred", music_dir=tmp_path / "music", metrics=["bas"], fps=60,
                            protocol=protocol)
    float32_alignment = beat_alignment(joints.astype(np.float32), music, protocol=protocol)
    assert float32_alignment.bas == pytest.approx(result["per_sequence"][0]["bas"], abs=1e-12)
    assert alignment.bas == pytest.approx(alignment.scores.mean())
    assert f"BAS {alignment.bas:.4f}" in figure._suptitle.get_text()


def test_bailando_speed_curve_minima_are_the_beats(rng):
    joints = np.cumsum(rng.normal(size=(300, 22, 3)) * 0.01, axis=0)
    alignment = beat_alignment(joints, [50.0, 100.0], protocol="bailando")
    s = alignment.speed
    inner = np.flatnonzero((s[1:-1] < s[:-2]) & (s[1:-1] < s[2:])) + 1
    np.testing.assert_array_equal(inner, alignment.motion_beats)


def test_feature_heat_map_holds_the_standardised_channels(humanml3d_dir):
    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    mean, std = np.load(humanml3d_dir / "Mean.npy"), np.load(humanml3d_dir / "Std.npy")
    figure = plot_features(features, mean=mean, std=std)
    image = artist(figure, "channels").get_array()
    assert image.shape == (263, features.shape[0])
    np.testing.assert_allclose(image.filled(np.nan), ((features - mean) / std).T, rtol=1e-6, atol=1e-6)
    group_lines = sorted(round(line.get_ydata()[0]) for line in figure.axes[0].get_lines())
    assert group_lines == [group.start for group in HML263_LAYOUT.values()]
    labels = [t.get_text() for t in figure.axes[0].texts]
    assert labels[0].startswith("root_rot_velocity [0:1]") and labels[-1] == "foot_contacts [259:263]"


def test_feature_plot_refuses_wrong_shapes():
    from motionkit import ParameterError

    with pytest.raises(ParameterError, match=r"shape \(T, 263\)"):
        plot_features(np.zeros((10, 262)))
    with pytest.raises(ParameterError, match="both mean and std"):
        plot_features(np.zeros((10, 263)), mean=np.zeros(263))


def test_aistpp_keypoints_sit_on_the_converted_skeleton(aistpp_dir):
    """The overlay of the docs' picture: triangulated COCO hips / ankles times 1 / smpl_scaling
    lie within a few cm of the FK joints the converter writes (plain cm -> m would not)."""
    from motionkit.viz.motion_input import read_keypoints

    clip = "gJS_sBM_cAll_d03_mJS2_ch07"  # smpl_scaling 89: far enough from 100 to tell the two apart
    data = safe_load_pickle((aistpp_dir / "motions" / f"{clip}.pkl").read_bytes())
    scaling = float(np.asarray(data["smpl_scaling"]).ravel()[0])
    joints = dance_60fps(aistpp_dir, clip)
    # COCO 11/12 = left/right hip, 15/16 = left/right ankle; SMPL 1/2, 7/8.
    gaps = {}
    for scale in (1 / scaling, 0.01):
        keypoints = read_keypoints(aistpp_dir / "keypoints3d" / f"{clip}.pkl", scale=scale)
        gaps[scale] = np.median(np.linalg.norm(keypoints[:, [11, 12, 15, 16]] - joints[:, [1, 2, 7, 8]], axis=-1))
    assert gaps[1 / scaling] < 0.06 < 0.1 < gaps[0.01]


@pytest.mark.slow  # librosa's first beat tracking (numba compilation) takes ~10 s
@pytest.mark.parametrize("protocol", ["bailando", "fact"])
def test_beat_plot_of_a_wav_scores_what_eval_scores(tmp_path, aistpp_dir, protocol):
    """Music beats from a .wav (the protocol's librosa recipe, FACT's tempo prior from the name)."""
    from scipy.io import wavfile

    from motionkit.evaluation.dance import evaluate_dance
    from motionkit.viz.beats_plot import beats_of_music_file, find_music

    clip = "gBR_sBM_cAll_d04_mBR2_ch08"
    joints = dance_60fps(aistpp_dir)[:480, :22].astype(np.float32)
    rate = 22050
    audio = np.zeros(8 * rate, np.float32)
    for start in np.arange(0.3, 7.9, 0.6):  # 100 BPM clicks: the tempo of mBR2
        i = int(start * rate)
        audio[i : i + 400] = 0.8 * np.sin(np.arange(400) * 0.3)
    (tmp_path / "music").mkdir()
    (tmp_path / "pred").mkdir()
    wavfile.write(str(tmp_path / "music" / "mBR2.wav"), rate, audio)
    np.save(tmp_path / "pred" / f"{clip}.npy", joints)
    result = evaluate_dance(tmp_path / "pred", music_dir=tmp_path / "music", metrics=["bas"], fps=60,
                            protocol=protocol)
    music = find_music(tmp_path / "music", clip)
    assert music.name == "mBR2.wav"
    alignment = beat_alignment(joints, beats_of_music_file(music, protocol=protocol, clip_id=clip), protocol=protocol)
    assert alignment.music_beats.size > 5
    assert alignment.bas == pytest.approx(result["per_sequence"][0]["bas"], abs=1e-12)
