"""Pins for code the merges of this round added (mutation survivors of the re-run on the merged code).

Expectations come from closed forms or from scipy/numpy written out here, never from the
function under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from motionkit import ParameterError
from motionkit.features import kinematic_beats, resample, split_hml263


# --- split_hml263 -------------------------------------------------------------------------------

def test_split_hml263_takes_one_clip_or_a_batch_and_refuses_the_rest():
    clip = np.arange(5 * 263, dtype=np.float64).reshape(5, 263)
    groups = split_hml263(clip)  # (T, 263): one clip is a valid input
    assert groups["root_rot_velocity"].shape == (5,) and groups["foot_contacts"].shape == (5, 4)
    np.testing.assert_array_equal(groups["root_height"], clip[:, 3])
    assert split_hml263(clip[None])["ric_positions"].shape == (1, 5, 21, 3)
    with pytest.raises(ParameterError, match=r"^features must have shape \(\.\.\., T, 263\), got \(263,\)$"):
        split_hml263(np.zeros(263))
    with pytest.raises(ParameterError, match=r"^features must be an array of shape \(\.\.\., T, 263\) \("):
        split_hml263([[0.0] * 263, [0.0] * 262])  # ragged


# --- resample -----------------------------------------------------------------------------------

def test_resample_rate_ratio_bounds_are_inclusive():
    x = np.arange(4001.0)[:, None]
    # A ratio of exactly 1000 (or 1/1000) is allowed: the stride keeps every 1000th frame.
    np.testing.assert_array_equal(resample(x, 1000.0, 1.0), x[::1000])
    assert resample(x[:3], 1.0, 1000.0).shape == (2001, 1)
    for src, dst in ((1000.5, 1.0), (1.0, 1000.5)):
        with pytest.raises(ParameterError, match=r"^src_fps / dst_fps must lie in \[1/1000, 1000\], got "):
            resample(x, src, dst)


def test_resample_refuses_non_real_dtypes_with_their_name():
    with pytest.raises(ParameterError, match=r"^x must hold real numbers, got dtype complex128$"):
        resample(np.ones((4, 3), dtype=complex), 60, 20)
    with pytest.raises(ParameterError, match=r"^x must hold real numbers, got dtype <U1$"):
        resample(np.array([["a"], ["b"]]), 60, 20)


def test_resample_stride_returns_a_copy_not_a_view():
    x = np.arange(12.0).reshape(6, 2)
    out = resample(x, 60, 20)
    out[:] = -1.0
    np.testing.assert_array_equal(x, np.arange(12.0).reshape(6, 2))


def test_resample_torch_tensor_frames_on_axis_0():
    torch = pytest.importorskip("torch")
    x = torch.arange(12.0, dtype=torch.float64).reshape(6, 2)
    out = resample(x, 60, 20)
    assert isinstance(out, torch.Tensor)
    np.testing.assert_array_equal(out.numpy(), np.arange(12.0).reshape(6, 2)[::3])
    out[:] = -1.0  # a copy, as for numpy
    assert float(x.min()) == 0.0
    with pytest.raises(ParameterError, match=r"\bx\b"):
        resample(torch.zeros(()), 60, 20)  # no frame axis


# --- kinematic_beats: the frozen-pose guard --------------------------------------------------------

def _borderline_motion(range_m_per_s: float, fps: float = 60.0) -> np.ndarray:
    """An oscillating 2-joint clip whose smoothed mean-speed curve (Bailando's) spans ``range_m_per_s``
    at ``fps``, scaled with the curve computed here by numpy + scipy."""
    t = np.arange(300)
    base = np.zeros((300, 2, 3))
    # A period of 37 frames: speed minima never fall between two equal frames (FACT's minima are strict).
    base[:, :, 0] = np.sin(2 * np.pi * t / 37.0)[:, None] * np.array([1.0, 0.5])
    speed = gaussian_filter(np.linalg.norm(np.diff(base, axis=0), axis=2).mean(axis=1), 5.0)
    return base * (range_m_per_s / (np.ptp(speed) * fps))


def test_frozen_pose_guard_threshold_and_default_frame_rate():
    below, above = _borderline_motion(0.0099), _borderline_motion(0.0101)
    assert kinematic_beats(below).size == 0  # under 0.01 m/s at the default 60 FPS: no beats
    assert kinematic_beats(above).size > 0
    assert kinematic_beats(below, fps=61).size > 0  # the same curve at 61 FPS moves faster
    assert kinematic_beats(below, min_speed_range=0).size > 0  # 0 turns the guard off
    exact = _borderline_motion(0.01)
    assert kinematic_beats(exact, min_speed_range=0.0099).size > 0


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf"), "fast"])
def test_frozen_pose_guard_refuses_bad_thresholds(bad):
    with pytest.raises(ParameterError, match=r"^min_speed_range must be a non-negative speed in m/s, got "):
        kinematic_beats(_borderline_motion(0.02), min_speed_range=bad)


# --- music_beats: the input bounds ----------------------------------------------------------------

def test_music_beats_amplitude_bound_is_exclusive_and_named():
    from motionkit.features import music_beats

    with pytest.raises(ParameterError, match=r"^audio samples reach 2e\+06; expected amplitudes within \+-1e\+06 "):
        music_beats(np.full(2048, 2e6), sr=30720)
    at_bound = np.zeros(30720)
    at_bound[::3072] = 1e6  # clicks exactly at the bound are accepted (beats tracked)
    assert music_beats(at_bound, sr=30720).dtype == np.int64


def test_music_beats_beyond_float32_is_refused_without_a_warning():
    import warnings

    from motionkit.features import music_beats

    signal = np.zeros(2048)
    signal[7] = 1e39  # finite in float64, inf once cast to librosa's float32
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the cast's overflow is handled, not warned about
        with pytest.raises(ParameterError,
                           match=r"^audio contains NaN or inf samples \(or samples beyond the float32 range\)$"):
            music_beats(signal, sr=30720)


# --- stillness: the speed range behind the guard ----------------------------------------------------

def _accelerating(n_frames: int = 50, c: float = 1e-3) -> np.ndarray:
    """Joint 0 at x = c t^2 (t in frames), joint 1 still: per-frame steps c (2t + 1) for the mover."""
    joints = np.zeros((n_frames, 2, 3))
    joints[:, 0, 0] = c * np.arange(n_frames) ** 2
    return joints


def test_speed_range_closed_form_units_and_smoothing():
    from motionkit.features.stillness import speed_range

    joints, c, n = _accelerating(), 1e-3, 50
    # Unsmoothed: mean over 2 joints of c (2t + 1), t = 0..n-2, spans c (2 (n - 2)) / 2 per frame.
    expected_per_frame = c * 2 * (n - 2) / 2
    assert speed_range(joints, fps=20, sigma=0) == pytest.approx(expected_per_frame * 20, rel=1e-12)
    assert speed_range(joints, sigma=0) == pytest.approx(expected_per_frame * 60, rel=1e-12)  # default 60 FPS
    smoothed = np.ptp(gaussian_filter(c * (2 * np.arange(n - 1) + 1) / 2, 5.0)) * 60
    assert speed_range(joints) == pytest.approx(smoothed, rel=1e-12)  # default sigma 5
    assert speed_range(joints.astype(np.float32), sigma=0) == pytest.approx(expected_per_frame * 60, rel=1e-5)
    assert speed_range(np.zeros((2, 22, 3))) == 0.0
    light = np.ptp(gaussian_filter(c * (2 * np.arange(n - 1) + 1) / 2, 0.5)) * 60  # smoothing below one frame
    assert speed_range(joints, sigma=0.5) == pytest.approx(light, rel=1e-12)
    with pytest.raises(ParameterError, match=r"speed_range"):
        speed_range(_accelerating(c=0.1), fps=1e308)  # a range of 4.8 m/frame overflows in m/s
    for bad in (-1.0, float("nan"), "wide"):
        with pytest.raises(ParameterError, match=r"^sigma must be a non-negative number of frames, got "):
            speed_range(joints, sigma=bad)
    with pytest.raises(ParameterError):
        speed_range(joints[:1])  # one frame has no speed


def test_is_too_still_is_strict_and_uses_the_frame_rate():
    from motionkit.features.stillness import is_too_still, speed_range

    joints = _accelerating()
    at_60 = speed_range(joints, fps=60)
    assert not is_too_still(joints, threshold=at_60)  # equal to the threshold: moving
    assert is_too_still(joints, threshold=np.nextafter(at_60, np.inf))
    assert is_too_still(joints, fps=20, threshold=at_60)  # the same steps at 20 FPS are 3x slower


def test_still_note_lists_at_most_five_clips():
    from motionkit.features.stillness import MIN_BEAT_SPEED_RANGE, still_note

    five = still_note(["a", "b", "c", "d", "e"], 9)
    assert five == (f"5 of 9 predictions barely move (speed range < {MIN_BEAT_SPEED_RANGE} m/s): "
                    "no kinematic beats, BAS 0 (a, b, c, d, e)")
    six = still_note(["a", "b", "c", "d", "e", "f"], 6)
    assert six.endswith("(a, b, c, d, e, ...)") and six.startswith("6 of 6 ")


# --- beat_alignment_pairs: the matched beats the score averages ---------------------------------------

def _brute_force_pairs(queries, targets, sigma):
    queries, targets = np.asarray(queries, float), np.asarray(targets, float)
    distances = np.abs(queries[:, None] - targets[None, :])
    # The earliest target among equally near ones (targets sorted first).
    order = np.argsort(targets, kind="stable")
    nearest = targets[order][np.argmin(distances[:, order], axis=1)]
    return queries, nearest, np.exp(-((queries - nearest) ** 2) / (2.0 * sigma**2))


@pytest.mark.parametrize("targets", [[40.0], [5.0, 30.0, 31.0, 90.0], [90.0, 5.0, 50.0], [10.0, 20.0]])
def test_beat_alignment_pairs_equal_a_brute_force_search(targets):
    from motionkit.metrics import beat_align_score
    from motionkit.metrics.bas import beat_alignment_pairs

    music = np.array([0.0, 4.0, 15.0, 30.5, 60.0, 100.0])  # before, between (a tie at 15), after all targets
    for variant, (queries, other) in {"bailando": (music, targets), "fact": (targets, music)}.items():
        got = beat_alignment_pairs(music, targets, sigma=3, variant=variant)
        expected = _brute_force_pairs(queries, other, 3.0)
        for name, a, b in zip(("queries", "nearest", "scores"), got, expected):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-15, err_msg=f"{variant} {name}")
        assert beat_align_score(music, targets, sigma=3, variant=variant) == pytest.approx(expected[2].mean(), abs=1e-15)
    empty = beat_alignment_pairs([], targets)
    assert [a.shape for a in empty] == [(0,), (0,), (0,)]


def test_beat_frames_messages_name_the_input():
    from motionkit.metrics import beat_align_score

    with pytest.raises(ParameterError, match=r"^motion_beats contains negative frame indices \(first: -2\); "):
        beat_align_score([1.0, 5.0], [0.0, 0.5, 3.0, -2.0, -7.0])  # 0 and 0.5 are frames, -2 the first negative
    from motionkit.metrics.bas import beat_alignment_pairs

    with pytest.raises(ParameterError, match=r"^variant must be one of .*got 'BAILANDO'$"):
        beat_alignment_pairs([1.0], [2.0], variant="BAILANDO")
    with pytest.raises(ParameterError, match=r"^sigma must be a positive number of frames, got 0(\.0)?$"):
        beat_alignment_pairs([1.0], [2.0], sigma=0)
    assert [a.shape for a in beat_alignment_pairs([1.0, 4.0], [])] == [(0,), (0,), (0,)]  # no motion beats
    with pytest.raises(ParameterError, match=r"^music_beats must hold real frame indices .*got dtype complex128$"):
        beat_align_score(np.array([1 + 2j]), [3.0])
    with pytest.raises(ParameterError, match=r"^music_beats must be a 1-d array of beat frame indices \("):
        beat_align_score([[1.0], [2.0, 3.0]], [3.0])
    one_hot = np.zeros(10, dtype=bool)
    one_hot[[2, 7]] = True
    assert beat_align_score(one_hot, [2.0, 7.0]) == 1.0
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # distance^2 overflows and exp underflows: score 0, no warning
        assert beat_align_score([0.0], [1e300], sigma=1e-3) == 0.0
        assert beat_align_score([0.0], [40.0], sigma=1.0) == 0.0


def test_mean_std_refuses_an_empty_sequence_and_takes_one_frame():
    from motionkit.features import mean_std

    with pytest.raises(ParameterError, match=r"^sequence 1 must have shape \(T, 263\) with T >= 1, got \(0, 263\)$"):
        mean_std([np.ones((3, 263)), np.zeros((0, 263))])
    mean, std = mean_std([np.full((1, 263), 2.0)])  # one frame is a sequence
    np.testing.assert_array_equal(mean, np.full(263, 2.0))
    np.testing.assert_array_equal(std, np.zeros(263))


def test_frozen_pose_guard_is_strict_at_the_threshold_for_both_variants():
    motion = _borderline_motion(0.05)
    motion = np.concatenate([motion, np.zeros((len(motion), 3, 3))], axis=1)  # 5 joints: FACT divides by 5
    # The guard's curve written out: Bailando's smoothed mean speed; FACT's summed speed per joint.
    step = np.sqrt(np.sum((motion[1:] - motion[:-1]) ** 2, axis=2))
    bailando = np.ptp(gaussian_filter(np.mean(step, axis=1), 5.0)) * 60.0
    fact_speed = np.concatenate([[0.0], np.sum(np.linalg.norm(np.diff(motion.astype(np.float32), axis=0), axis=2),
                                               axis=1)])
    fact = np.ptp(fact_speed.astype(np.float64)) * 60.0 / 5
    for variant, at in (("bailando", bailando), ("fact", fact)):
        assert kinematic_beats(motion, variant=variant, min_speed_range=at * (1 - 1e-9)).size > 0, variant
        assert kinematic_beats(motion, variant=variant, min_speed_range=at * (1 + 1e-9)).size == 0, variant


def test_music_beats_fact_tempo_prior_reaches_the_tracker():
    from motionkit.features import music_beats
    from motionkit.synthetic import click_track

    clicks = click_track(8.0, bpm=100, sample_rate=30720, seed=0)  # a beat every 60 * 60 / 100 = 36 frames
    default = music_beats(clicks, sr=30720, variant="fact")
    half = music_beats(clicks, sr=30720, variant="fact", start_bpm=50)  # a 50-BPM prior locks to every 2nd click
    assert np.median(np.diff(default)) == 36
    assert np.median(np.diff(half)) == 72
    np.testing.assert_array_equal(default, music_beats(clicks, sr=30720, variant="fact", start_bpm=120))


# --- recover_root on a padded batch -----------------------------------------------------------------

def test_recover_root_of_a_padded_batch_equals_each_clip_and_zeroes_the_padding(humanml3d_dir):
    from motionkit.features import recover_root

    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy").astype(np.float64)
    clips = [features[:50], features[:30]]
    batch = np.zeros((2, 50, 263))
    for index, clip in enumerate(clips):
        batch[index, : len(clip)] = clip
    for options in ({"lengths": np.array([50, 30])}, {"mask": np.arange(50)[None, :] < np.array([[50], [30]])}):
        heading, root = recover_root(batch, **options)
        assert heading.shape == (2, 50) and root.shape == (2, 50, 3)
        for index, clip in enumerate(clips):
            one_heading, one_root = recover_root(clip)
            np.testing.assert_array_equal(heading[index, : len(clip)], one_heading)
            np.testing.assert_array_equal(root[index, : len(clip)], one_root)
        assert not heading[1, 30:].any() and not root[1, 30:].any()


def test_degenerate_joints_name_the_first_bad_frame(humanml3d_dir):
    from motionkit.features import joints_to_hml263

    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:60, :22].astype(np.float64)
    joints[[12, 40], 15] = joints[[12, 40], 12]  # head on the neck on frames 12 and 40
    with pytest.raises(ParameterError, match=r"joint 15 \(head\) coincides with its parent 12 \(neck\) on frame 12"):
        joints_to_hml263(joints)


def test_foot_contacts_on_torch_checks_the_joint_axis_by_name(humanml3d_dir):
    torch = pytest.importorskip("torch")
    from motionkit.features import foot_contacts

    with pytest.raises(ParameterError, match=r"positions"):
        foot_contacts(torch.zeros(10, 22, 2))  # two coordinates per joint
    # float32 tensors are thresholded in float64, like numpy input (the reference-tested path).
    walk = np.load(humanml3d_dir / "new_joints" / "012314.npy").astype(np.float32)
    contacts = foot_contacts(torch.from_numpy(walk))
    assert contacts.dtype == torch.float32
    np.testing.assert_array_equal(contacts.numpy(), foot_contacts(walk.astype(np.float64)))
