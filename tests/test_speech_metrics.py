"""The co-speech metrics (BC, L1div, SRGR, face MSE / LVD, FGD distance) against EMAGE's reference.

Expected values come from PantoMatrix ``emage_evaltools/mertic.py`` run on the
inputs of ``tests/speech_cases.py`` (``tests/data/speech/reference.json``,
README there); the quirk options are pinned with closed forms.
"""

import json

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.audio import load_speech, speech_onsets
from motionkit.metrics import beat_consistency, face_lvd, face_mse, fgd, fid, l1_diversity, speech_motion_beats, srgr
from motionkit.metrics.beat_consistency import BC_UPPER_BODY, motion_speed
from motionkit.metrics.face import FaceTotals
from motionkit.metrics.srgr import srgr_rate
from speech_cases import METRIC_CLIPS, REFERENCE_JSON, SPEECH_WAV, face_of, gt_of, mean_speeds, positions_of, semantic_of

RELATIVE = 1e-9


@pytest.fixture(scope="module")
def reference():
    with open(REFERENCE_JSON) as handle:
        return json.load(handle)


@pytest.fixture(scope="module")
def speech():
    return load_speech(SPEECH_WAV)


def _relative(value, expected):
    return abs(value - expected) / abs(expected)


@pytest.mark.parametrize("mode", ["file", "max"])
def test_bc_onsets_beats_and_scores_equal_the_reference(reference, speech, mode):
    # "file": per-joint mean speeds given; "max": none, so the first clip's largest speed serves every clip.
    expected = reference[f"bc_{mode}"]
    scale = mean_speeds() if mode == "file" else None
    weighted = frames = 0.0
    for name, seed, length in METRIC_CLIPS:
        positions = positions_of(seed, length)
        if scale is None:
            scale = motion_speed(positions).max()
        onsets = speech_onsets(speech[2 * 16000:int((length - 60) / 30 * 16000)])
        beats = speech_motion_beats(positions, speed_scale=scale, start=60, stop=length - 60)
        clip = expected["clips"][name]
        assert onsets.tolist() == clip["onsets"]
        assert [b.tolist() for b in beats] == clip["beats"]
        value = beat_consistency(onsets, beats)
        assert _relative(value, clip["bc"]) < RELATIVE
        weighted, frames = weighted + value * (length - 120), frames + length - 120
    assert _relative(weighted / frames, expected["bc"]) < RELATIVE


def test_the_first_clip_maximum_serves_every_clip(reference):
    # Without mean speeds the reference divides clip b's speeds by clip a's largest speed, not by its own.
    name, seed, length = METRIC_CLIPS[1]
    positions = positions_of(seed, length)
    first_max = motion_speed(positions_of(*METRIC_CLIPS[0][1:])).max()
    first = speech_motion_beats(positions, speed_scale=first_max, start=60, stop=length - 60)
    assert [b.tolist() for b in first] == reference["bc_max"]["clips"][name]["beats"]
    # After a clip that moves 10 times faster, most of this clip's minima fall below the threshold.
    after_fast = speech_motion_beats(positions, speed_scale=10 * first_max, start=60, stop=length - 60)
    own = speech_motion_beats(positions, start=60, stop=length - 60)  # speed_scale=None: its own maximum
    assert sum(map(len, after_fast)) < sum(map(len, own)) / 2


def test_l1div_srgr_and_face_metrics_equal_the_reference(reference):
    clips = [(seed, length) for _, seed, length in METRIC_CLIPS]
    positions = [positions_of(seed, length) for seed, length in clips]
    gts = [gt_of(p, seed + 100) for p, (seed, _) in zip(positions, clips)]
    weights = [semantic_of(seed + 200, length) for seed, length in clips]
    preds_face = [face_of(seed + 300, length) for seed, length in clips]
    gts_face = [face_of(seed + 400, length) for seed, length in clips]
    expected = reference["metrics"]
    assert _relative(l1_diversity(positions), expected["l1div"]) < RELATIVE
    assert _relative(srgr(positions, gts, semantics=weights), expected["srgr"]) < RELATIVE
    assert _relative(srgr(positions, gts), expected["srgr_plain"]) < RELATIVE
    assert _relative(face_mse(preds_face, gts_face), expected["face_mse"]) < RELATIVE
    assert _relative(face_lvd(preds_face, gts_face), expected["face_lvd"]) < RELATIVE


# ----------------------------------------------------------------------------- BC quirks, closed forms
def _one_dip(frames=40, still_until=0):
    """One joint along x in integer steps (exact speeds at fps 1): 4 per frame, a strict speed minimum at
    frame 20 (central speed 2), still before frame ``still_until``."""
    steps = np.full(frames, 4.0)
    steps[[0, 20, 21]] = [0.0, 2.0, 2.0]
    positions = np.zeros((frames, 1, 3))
    positions[:, 0, 0] = np.cumsum(steps)
    positions[:still_until] = positions[still_until]
    return positions


def test_threshold_is_checked_start_frames_early_unless_fixed():
    options = dict(fps=1.0, joints=[0], start=10, speed_scale=4.0, order=3, threshold=0.1)
    # The minimum at frame 20 is index 10 of the scored range; the reference checks the speed of frame 10.
    moving = _one_dip(still_until=10)
    assert motion_speed(moving, fps=1.0)[[10, 20], 0].tolist() == [2.0, 2.0]
    assert speech_motion_beats(moving, **options)[0].tolist() == [10]
    still = _one_dip(still_until=12)  # frame 10 still: the reference drops the beat, the fix keeps it
    assert motion_speed(still, fps=1.0)[[10, 20], 0].tolist() == [0.0, 2.0]
    assert speech_motion_beats(still, **options)[0].tolist() == []
    assert speech_motion_beats(still, fix_threshold_offset=True, **options)[0].tolist() == [10]


def test_bc_directions_and_empty_joints_closed_form():
    sigma, fps = 0.3, 30.0
    onsets, beats = [1.0, 2.0], [[30, 33, 90]]  # beats at 1.0, 1.1, 3.0 s
    # audio -> motion: onset 1.0 hits exactly (1), onset 2.0 is 0.9 s from 1.1 (and 3.0 -> 1.0 s).
    audio_to_motion = (1 + np.exp(-0.9**2 / (2 * sigma**2))) / 2
    motion_to_audio = (1 + np.exp(-0.1**2 / (2 * sigma**2)) + np.exp(-1.0 / (2 * sigma**2))) / 3
    assert beat_consistency(onsets, beats, fps=fps) == pytest.approx(audio_to_motion, rel=1e-12)
    assert beat_consistency(onsets, beats, direction="motion_to_audio") == pytest.approx(motion_to_audio, rel=1e-12)
    assert beat_consistency(onsets, beats + [[]]) == pytest.approx(audio_to_motion / 2, rel=1e-12)
    assert beat_consistency(onsets, beats + [[]], empty="skip") == pytest.approx(audio_to_motion, rel=1e-12)
    with pytest.warns(RuntimeWarning, match="no speech onsets"):
        assert np.isnan(beat_consistency([], beats))  # the reference divides by zero here
    with pytest.warns(RuntimeWarning, match="no scored joint"):
        assert np.isnan(beat_consistency(onsets, [[], []], empty="skip"))
    assert beat_consistency([], [[], []]) == 0.0  # ... but not when no joint has a beat


def test_forward_velocities_are_beat_2022s_differences():
    positions = _one_dip()
    central, forward = motion_speed(positions, fps=1.0), motion_speed(positions, fps=1.0, velocity="forward")
    assert forward.shape == (39, 1) and central.shape == (40, 1)
    assert forward[18:22, 0].tolist() == [4.0, 2.0, 2.0, 4.0]  # x[t + 1] - x[t]
    assert central[18:23, 0].tolist() == [4.0, 3.0, 2.0, 3.0, 4.0]  # (x[t + 1] - x[t - 1]) / 2


def test_upper_body_joints_and_mean_speed_length():
    assert BC_UPPER_BODY == (3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21)
    positions = positions_of(3, 120)[:, :22]  # 22 joints: the first 22 mean speeds are used
    beats = speech_motion_beats(positions, speed_scale=mean_speeds(), start=20, stop=100)
    assert len(beats) == 13
    with pytest.raises(ParameterError, match="cover 10 joints"):
        speech_motion_beats(positions, speed_scale=np.ones(10))


# ----------------------------------------------------------------------------- other quirks
def test_l1div_sums_coordinates_and_set_center_counts_between_clips():
    clip_a, clip_b = np.zeros((2, 4)), np.ones((2, 4))
    assert l1_diversity([clip_a, clip_b]) == 0.0  # each clip is still
    assert l1_diversity([clip_a, clip_b], center="set") == 2.0  # |x - 0.5| = 0.5 on 4 coordinates


def test_srgr_scale_and_distance_options():
    gt = np.zeros((4, 2, 3))
    pred = gt.copy()
    pred[:, 1] = [0.06, 0.06, 0.0]  # L2 0.085 (recalled), L1 0.12 (not recalled)
    weights = np.array([0.2, 0.4, 0.0, 0.2])
    assert srgr_rate(pred, gt) == 1.0
    assert srgr_rate(pred, gt, distance="l1") == 0.5
    assert srgr_rate(pred, gt, semantic=weights) == pytest.approx(0.2 / 0.165, rel=1e-12)  # mean weight / 0.165
    assert srgr_rate(pred, gt, semantic=weights, scale="weights") == pytest.approx(1.0, rel=1e-12)


def test_lvd_counter_and_face_totals_in_blocks():
    preds, gts = [face_of(1, 30), face_of(2, 20)], [face_of(3, 30), face_of(4, 20)]
    lvd_t = face_lvd(preds, gts)
    assert face_lvd(preds, gts, per_difference=True) == pytest.approx(lvd_t * 50 / 48, rel=1e-12)
    totals = FaceTotals()
    for pred, gt in zip(preds, gts):  # each clip given in blocks of 7 frames
        for index, start in enumerate(range(0, len(pred), 7)):
            totals.add(pred[start:start + 7], gt[start:start + 7], continues=index > 0)
    assert totals.mse() == pytest.approx(face_mse(preds, gts), rel=1e-12)
    assert totals.lvd() == pytest.approx(lvd_t, rel=1e-12)


def test_fgd_ridge_quirk_and_plain_frechet_distance(rng):
    a, b = rng.normal(size=(300, 6)), rng.normal(0.3, 1.2, size=(250, 6))
    assert fgd(a, b, eps=0.0) == pytest.approx(fid(a, b), rel=1e-10)
    # With the ridge a set is not at distance 0 from itself: tr(S) + tr(S) - 2 tr(S + eps I) = -2 D eps.
    assert fgd(a, a) == pytest.approx(-2 * 6 * 1e-6, rel=1e-6)
    assert fgd(a, a, eps=0.0) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("call, message", [
    (lambda: beat_consistency([0.5], [[1]], direction="both"), "direction must be one of"),
    (lambda: beat_consistency([np.nan], [[1]]), "onsets contains NaN"),
    (lambda: speech_motion_beats(np.zeros((5, 3))), "positions"),
    (lambda: speech_motion_beats(np.zeros((30, 22, 3)), joints=[30]), "joint 30 is scored"),
    (lambda: l1_diversity([]), "at least one clip"),
    (lambda: l1_diversity([np.zeros((3, 2)), np.zeros((3, 3))]), "same coordinates"),
    (lambda: srgr_rate(np.zeros((2, 1, 3)), np.zeros((3, 1, 3))), "same shape"),
    (lambda: srgr_rate(np.zeros((2, 1, 3)), np.zeros((2, 1, 3)), semantic=[1.0]), "one weight per frame"),
    (lambda: face_lvd([np.zeros((1, 3))], [np.zeros((1, 3))], per_difference=True), "at least 2 frames"),
    (lambda: fgd(np.zeros((3, 2)), np.zeros((3, 3))), "same feature dimension"),
    (lambda: fgd(np.ones((3, 2)), np.ones((3, 2)), eps=-1), "eps must be"),
    (lambda: speech_onsets(np.zeros((2, 100))), "mono signal"),
])
def test_bad_inputs_are_one_line_parameter_errors(call, message):
    with pytest.raises(ParameterError, match=message):
        call()
