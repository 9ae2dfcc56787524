"""Feature pins of the third mutation round (issue 16): mirroring, resampling, kinetic features, beats.

Expectations come from the reference definitions (HumanML3D's ``swap_left_right``
chains and 263 layout, docs/reference notes), closed forms of small motions,
``np.interp`` and consistency between inputs that must give the same numbers
(integer vs float input, batched vs single clips).
"""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import kinematic_beats, kinetic_features, resample
from motionkit.features.beats import kinematic_speed
from motionkit.features.mirror import mirror_caption_lines, mirror_hml263, mirror_joints, mirror_name

# HumanML3D raw_pose_processing ``swap_left_right``: x -> -x, right_chain <-> left_chain
# (+ the hand chains only when there are more than 24 joints).
_RIGHT_CHAIN = [2, 5, 8, 11, 14, 17, 19, 21]
_LEFT_CHAIN = [1, 4, 7, 10, 13, 16, 18, 20]


def _expected_mirror(joints, swaps):
    """x negated, then joint ``a`` of the output = joint ``b`` of the input for every (a, b) in ``swaps``."""
    out = joints.copy()
    for a, b in swaps:
        out[:, a] = joints[:, b]
    out[..., 0] = -out[..., 0]
    return out


def re_shape(shape):
    """A shape tuple as a regular expression."""
    return str(tuple(shape)).replace("(", r"\(").replace(")", r"\)")


def _body_swaps():
    return [(r, l) for r, l in zip(_RIGHT_CHAIN, _LEFT_CHAIN)] + [(l, r) for r, l in zip(_RIGHT_CHAIN, _LEFT_CHAIN)]


# ---------------------------------------------------------------------------------------------- mirror


@pytest.mark.parametrize("num_joints, hands, hand_swaps", [
    (24, "humanml3d", []),                   # the reference leaves SMPL's 24-joint hands in place
    (24, "fixed", [(22, 23)]),               # SMPL's left hand 22 <-> right hand 23
    (25, "fixed", []),                       # SMPL-H hands, none of them complete: nothing to exchange
    (37, "fixed", []),                       # left hand 22..36 without any right-hand joint (37..)
    # 40 joints: of the reference's scrambled hand pairs only (31, 37), (32, 38), (33, 39) are complete
    (40, "humanml3d", [(31, 37), (32, 38), (33, 39)]),
    (41, "humanml3d", [(31, 37), (32, 38), (33, 39), (25, 40)]),  # joint 40 completes (25, 40)
])
def test_mirror_joints_with_partial_hand_sets(rng, num_joints, hands, hand_swaps):
    # A hand pair is exchanged only when both of its joints exist.
    joints = rng.normal(size=(2, num_joints, 3))
    swaps = _body_swaps() + hand_swaps + [(b, a) for a, b in hand_swaps]
    expected = _expected_mirror(joints, swaps)
    np.testing.assert_array_equal(mirror_joints(joints, hands=hands), expected)


def test_mirror_of_integer_input_keeps_its_dtype():
    joints = np.arange(2 * 22 * 3, dtype=np.int64).reshape(2, 22, 3)
    mirrored = mirror_joints(joints)
    assert mirrored.dtype == np.int64
    np.testing.assert_array_equal(mirrored, _expected_mirror(joints, _body_swaps()))
    features = np.arange(3 * 263, dtype=np.int64).reshape(3, 263) % 7 - 3
    out = mirror_hml263(features)
    assert out.dtype == np.int64
    np.testing.assert_array_equal(out, mirror_hml263(features.astype(np.float64)))


def test_mirror_hml263_of_a_batch_is_the_mirror_of_each_clip(rng):
    batch = rng.normal(size=(2, 4, 263))
    out = mirror_hml263(batch)
    assert out.shape == (2, 4, 263)
    for clip, mirrored in zip(batch, out):
        np.testing.assert_array_equal(mirrored, mirror_hml263(clip))


def test_mirror_hml263_exchanges_left_and_right_foot_contacts(rng):
    # 263 layout: [259:263] = contacts of the left ankle, left toe, right ankle, right toe.
    features = rng.normal(size=(5, 263))
    contacts = mirror_hml263(features)[:, 259:263]
    np.testing.assert_array_equal(contacts, features[:, [261, 262, 259, 260]])
    # root yaw velocity and lateral root velocity change sign, the forward one and the height do not
    np.testing.assert_array_equal(mirror_hml263(features)[:, :4], features[:, :4] * [-1, -1, 1, 1])


@pytest.mark.parametrize("shape", [(4, 262), (263,), (2, 263, 4)])
def test_mirror_hml263_names_a_wrong_shape(shape):
    with pytest.raises(ParameterError, match=rf"^features must have shape \(T, 263\), got {re_shape(shape)}$"):
        mirror_hml263(np.zeros(shape))


@pytest.mark.parametrize("shape", [(2, 22, 2), (2, 21, 3), (22, 3)])
def test_mirror_joints_names_a_wrong_shape(shape):
    with pytest.raises(ParameterError, match=rf"^joints must have shape \(T, J >= 22, 3\), got {re_shape(shape)}$"):
        mirror_joints(np.zeros(shape))


def test_mirror_joints_names_an_unknown_hand_pairing():
    with pytest.raises(ParameterError, match=r"^hands must be 'humanml3d' or 'fixed', got 'mano'$"):
        mirror_joints(np.zeros((1, 22, 3)), hands="mano")


def test_mirror_caption_lines_and_names():
    assert mirror_caption_lines(["a man turns left", "Spins CLOCKWISE#spin/VERB#0.0#0.0", "leftover"]) == [
        "a man turns right", "Spins COUNTERCLOCKWISE#spin/VERB#0.0#0.0", "leftover"]
    assert mirror_caption_lines([]) == []
    assert mirror_name("000021") == "M000021"


# -------------------------------------------------------------------------------------------- resample


def test_resample_one_dimensional_tensor():
    torch = pytest.importorskip("torch")
    x = np.array([0.0, 1.0, 4.0, 9.0, 16.0])
    out = resample(torch.tensor(x), 20, 60)
    assert isinstance(out, torch.Tensor) and out.dtype == torch.float64 and tuple(out.shape) == (13,)
    np.testing.assert_allclose(out.numpy(), np.interp(np.arange(13) / 3, np.arange(5), x), rtol=0, atol=1e-12)


def test_resample_tensor_frames_are_counted_on_axis_0():
    torch = pytest.importorskip("torch")
    # no channels at all: 3 frames of width 0 still resample to 5 frames
    assert tuple(resample(torch.zeros(3, 0), 20, 40).shape) == (5, 0)
    with pytest.raises(ParameterError, match=r"^x must have at least 1 frames, got shape \(0, 3\)$"):
        resample(torch.zeros(0, 3), 20, 40)


# --------------------------------------------------------------------------------------------- kinetic


def test_kinetic_features_need_three_frames():
    with pytest.raises(ParameterError, match=r"^joints must have at least 3 frames, got shape \(2, 1, 3\)$"):
        kinetic_features(np.zeros((2, 1, 3)))


def test_kinetic_features_overflow_is_named():
    # 1 m per frame at 1e20 FPS: a horizontal speed of 1e20 m/s, whose square (1e40) exceeds float32.
    joints = np.zeros((4, 1, 3))
    joints[:, 0, 0] = np.arange(4.0)
    with pytest.raises(ParameterError, match=r"^kinetic_features overflowed to a non-finite value; "):
        kinetic_features(joints, fps=1e20)


# ----------------------------------------------------------------------------------------------- beats


def _stop_and_go():
    # one joint stepping 0.5, 0.25, 0.5 m along x: speeds 0.5, 0.25, 0.5 m/frame (exact binary fractions)
    joints = np.zeros((4, 1, 3))
    joints[:, 0, 0] = [0.0, 0.5, 0.75, 1.25]
    return joints


def test_kinematic_beats_keep_a_speed_range_equal_to_the_threshold():
    # range 0.25 m/frame at 4 FPS = exactly 1.0 m/s: not below min_speed_range = 1.0, so the beat stays
    joints = _stop_and_go()
    np.testing.assert_array_equal(kinematic_beats(joints, sigma=0, fps=4, min_speed_range=1.0), [1])
    assert kinematic_beats(joints, sigma=0, fps=4, min_speed_range=np.nextafter(1.0, 2.0)).size == 0


def test_kinematic_speed_defaults_to_the_bailando_mean_speed():
    # Two joints: joint 0 moves (3, 4, 0) m per frame, joint 1 stands still.
    joints = np.zeros((4, 2, 3))
    joints[:, 0, :2] = np.arange(4.0)[:, None] * [3.0, 4.0]
    # Bailando: mean joint speed between frames, T - 1 values; sigma 0 keeps it unsmoothed
    np.testing.assert_array_equal(kinematic_speed(joints, sigma=0), [2.5, 2.5, 2.5])
    # FACT: summed joint speed, e[0] = 0, T values
    np.testing.assert_array_equal(kinematic_speed(joints, variant="fact"), [0.0, 5.0, 5.0, 5.0])
