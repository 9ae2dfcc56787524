"""Pinned values of the AIST++ dance protocols around the metrics (issue 25).

Expectations come from the references run outside this repository (tests/data/dance/README.md):
Bailando's own scripts for FID_k / FID_g / Div_k / Div_g / BAS (``protocol.npz``; EDGE released no
FID / Div code and its protocol is Bailando's, zero-start included, docs/dance_metrics.md), and
EDGE's ``eval/eval_pfc.py::calc_physical_score`` run on folders of consecutive 5-s slices for the
windowed PFC (numbers below).  The beat and music rules are the documented ones, written out.
"""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.evaluation.dance import evaluate_dance, find_music
from motionkit.evaluation.dance_protocol import clip_pfc, dance_features, protocol_beats
from motionkit.features import kinetic_features
from test_dance_eval import bank_clips, pred_clips


@pytest.fixture(scope="module")
def clips(test_data_dir):
    features = np.load(test_data_dir / "dance" / "features.npz")
    beats = np.load(test_data_dir / "dance" / "beats.npz")
    return {"motion0": features["motion0"], "motion1": features["motion1"], "motion2": features["motion2"],
            "bounce": beats["bounce"]}


@pytest.fixture(scope="module")
def protocol_ref(test_data_dir):
    return dict(np.load(test_data_dir / "dance" / "protocol.npz"))


@pytest.fixture(scope="module")
def folders(tmp_path_factory, clips, protocol_ref):
    """Reference folder, 60-FPS predictions, per-clip beat files and decoy beats under the music ids."""
    root = tmp_path_factory.mktemp("dance")
    gt, pred, music = root / "gt", root / "pred", root / "music"
    (gt / "joints60").mkdir(parents=True)
    pred.mkdir()
    music.mkdir()
    for name, joints in bank_clips(clips).items():
        np.save(gt / "joints60" / f"{name}.npy", joints)
    for name, joints in pred_clips(clips).items():
        np.save(pred / f"{name}.npy", joints)
        np.save(music / f"{name}.npy", protocol_ref[f"{name}_music_beats"])
        # The shared music of the clip's AIST++ music id (5th field), with other beats: never used
        # while the clip's own file exists.
        np.save(music / f"{name.split('_')[4]}.npy", np.arange(7.0, 1400.0, 41.0))
    return gt, pred, music


def test_edge_protocol_features_are_bailandos_zero_started_ones(folders, protocol_ref):
    gt, pred, music = folders
    result = evaluate_dance(pred, gt_dir=gt, music_dir=music, fps=60, protocol="edge",
                            metrics=["fid_k", "fid_g", "div_k", "div_g", "bas"])
    # Bailando's metrics_new.py / beat_align_score.py on the same clips, zero-started (float32).
    for ours, theirs in [("fid_k", "fid_k"), ("fid_g", "fid_m"), ("div_k", "div_k"), ("div_g", "div_m")]:
        assert result["summary"][ours] == pytest.approx(float(protocol_ref[theirs]), rel=1e-6), ours
    assert result["summary"]["bas"] == pytest.approx(float(protocol_ref["bas"]), abs=1e-12)
    assert result["info"]["zero_start"] is True


def test_a_clips_own_music_is_preferred_to_the_shared_music_of_its_id(folders, protocol_ref):
    _, pred, music = folders
    result = evaluate_dance(pred, music_dir=music, fps=60, metrics=["bas"])
    assert [row["music"] for row in result["per_sequence"]] == [f"{row['id']}.npy" for row in result["per_sequence"]]
    # Bailando's BAS with each clip's own beats (the decoys would give another value).
    assert result["summary"]["bas"] == pytest.approx(float(protocol_ref["bas"]), abs=1e-12)


def test_find_music_order(tmp_path):
    clip = "gBR_sBM_cAll_d04_mBR0_ch01"
    for name in (f"{clip}.npy", "mBR0.wav", "mBR0.npy"):
        (tmp_path / name).write_bytes(b"")
    assert find_music(tmp_path, clip) == tmp_path / f"{clip}.npy"
    (tmp_path / f"{clip}.wav").write_bytes(b"")
    assert find_music(tmp_path, clip) == tmp_path / f"{clip}.wav"
    # Without a file of its own, a clip gets the shared music of its id, .wav first.
    assert find_music(tmp_path, "gBR_sBM_cAll_d05_mBR0_ch02") == tmp_path / "mBR0.wav"


@pytest.mark.parametrize("frames", [240, 601])
def test_bailando_keeps_music_beats_inside_the_speed_curve(clips, frames):
    joints = np.concatenate([clips["motion1"], clips["motion0"], clips["motion2"]])[:frames]
    beats = np.array([0, 30, frames - 2, frames - 1, frames, frames + 12])  # integer frames are fine
    for protocol in ("bailando", "edge"):
        music, _, variant = protocol_beats(joints, beats, protocol)
        # Bailando's speed curve has T - 1 entries (frames 0..T-2): a beat at the last frame is dropped.
        np.testing.assert_array_equal(music, [0.0, 30.0, frames - 2.0])
        assert music.dtype == np.float64 and variant == "bailando"
    music, _, variant = protocol_beats(joints, [119, 120, 121, frames - 1, frames, frames + 1], "fact")
    # FACT: beats of frames 120 .. T - 1 (the seed motion and past-the-end beats dropped).
    np.testing.assert_array_equal(music, [120.0, 121.0, frames - 1.0])
    assert music.dtype == np.float64 and variant == "fact"


def test_fact_keeps_a_motion_beat_at_the_first_scored_frame():
    # Every joint moves along x as (t - 119.3)^2 cm: its frame-to-frame displacement p_t - p_{t-1}
    # is smallest at t = 120 (0.4 cm, against 1.6 at 119 and 2.4 at 121): FACT's one motion beat.
    t = np.arange(300.0)
    joints = np.zeros((300, 24, 3))
    joints[..., 0] = 0.01 * (t[:, None] - 119.3) ** 2
    joints[..., 1] = np.linspace(0.0, 1.7, 24)
    _, motion, _ = protocol_beats(joints, [150.0], "fact")
    assert motion.tolist() == [120]


def test_dance_features_defaults_and_the_fact_seed_boundary(clips):
    joints = np.concatenate([clips["motion1"], clips["motion0"]])
    for got, expected in zip(dance_features(joints), dance_features(joints, protocol="bailando")):
        np.testing.assert_array_equal(got, expected)
    # FACT drops its 2-s seed (120 frames) only from a prediction longer than 122 frames.
    short, long = joints[:122] + 0.5, joints[:123] + 0.5
    np.testing.assert_array_equal(dance_features(short, protocol="fact")[0], kinetic_features(short))
    np.testing.assert_array_equal(dance_features(long, protocol="fact")[0], kinetic_features(long[120:]))
    with pytest.raises(ParameterError) as error:
        dance_features(joints, protocol="Bailando")
    assert str(error.value) == "protocol must be one of ('bailando', 'fact', 'edge'), got 'Bailando'"


#: EDGE calc_physical_score (Stanford-TML/EDGE 17c3428, eval/eval_pfc.py) on a folder holding the
#: consecutive whole 150-frame slices (30 FPS, z-up float32) of the first ``frames`` 60-FPS frames of
#: pred_clips()["gPO_sBM_cAll_d10_mPO1_ch02"] taken by stride 2: its printed mean PFC.  A clip
#: shorter than two slices is scored on its first slice (597 frames: 299 at 30 FPS), one shorter
#: than a slice whole (200 frames: 100 at 30 FPS); 898 frames give 449 at 30 FPS: two whole slices.
EDGE_WINDOWED_PFC = {200: 1.5396779483858725, 597: 1.4222799478313015, 600: 169.08243388965408,
                     700: 169.08243388965408, 898: 169.08243388965408, 900: 133.35351289382237}


@pytest.mark.parametrize("frames", sorted(EDGE_WINDOWED_PFC))
def test_edge_pfc_averages_every_whole_5s_window(clips, frames):
    joints = pred_clips(clips)["gPO_sBM_cAll_d10_mPO1_ch02"][:frames]
    assert clip_pfc(joints, "edge") == pytest.approx(EDGE_WINDOWED_PFC[frames], rel=1e-5)
