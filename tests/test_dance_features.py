"""Kinetic and geometric features against the AIST++ API loop code (tests/data/dance/README.md)."""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import geometric_features, kinetic_features

CLIPS = ["motion0", "motion1", "motion2"]


@pytest.fixture(scope="module")
def ref(test_data_dir):
    return dict(np.load(test_data_dir / "dance" / "features.npz"))


@pytest.mark.parametrize("clip", CLIPS)
def test_kinetic_reference_variant_is_bit_exact(ref, clip):
    joints = ref[clip]
    assert joints.dtype == np.float32 and joints.shape[1:] == (24, 3)
    features = kinetic_features(joints)
    assert features.dtype == np.float32 and features.shape == (72,)
    np.testing.assert_array_equal(features, ref[f"{clip}_kinetic"])
    np.testing.assert_array_equal(kinetic_features(joints - joints[:1, :1]), ref[f"{clip}_kinetic_zero_start"])


@pytest.mark.parametrize("clip", CLIPS)
def test_kinetic_22_joints(ref, clip):
    features = kinetic_features(ref[clip][:, :22])
    assert features.shape == (66,)
    np.testing.assert_array_equal(features, ref[f"{clip}_kinetic_22"])


@pytest.mark.parametrize("clip", CLIPS)
def test_kinetic_corrected_variant_matches_patched_reference(ref, clip):
    # The reference with the precedence fix patched in computes in float32; we use float64.
    features = kinetic_features(ref[clip], variant="corrected")
    np.testing.assert_allclose(features, ref[f"{clip}_kinetic_corrected"], rtol=1e-6)
    # The velocity channels do not depend on the variant.
    np.testing.assert_array_equal(features.reshape(-1, 3)[:, :2], ref[f"{clip}_kinetic"].reshape(-1, 3)[:, :2])


def test_kinetic_energy_channel_bug_depends_on_position_only_in_reference_variant(ref):
    joints = ref["motion0"].astype(np.float64)
    moved = joints + np.array([3.0, 0.0, -2.0])
    buggy = kinetic_features(joints).reshape(-1, 3)
    buggy_moved = kinetic_features(moved).reshape(-1, 3)
    assert np.all(np.abs(buggy_moved[:, 2] - buggy[:, 2]) > 0.1 * buggy[:, 2])
    fixed = kinetic_features(joints, variant="corrected").reshape(-1, 3)
    fixed_moved = kinetic_features(moved, variant="corrected").reshape(-1, 3)
    np.testing.assert_allclose(fixed_moved, fixed, rtol=1e-4)


def test_kinetic_closed_form_constant_velocity():
    # Every joint moves at (1, 2, 0) m/s: E_h = 1^2, E_v = 2^2, true acceleration 0.
    n_frames, fps = 50, 60.0
    t = np.arange(n_frames)[:, None, None] / fps
    joints = np.zeros((n_frames, 3, 3)) + t * np.array([1.0, 2.0, 0.0])
    features = kinetic_features(joints, fps=fps, variant="corrected").reshape(-1, 3)
    np.testing.assert_allclose(features[:, 0], 1.0, rtol=1e-6)
    np.testing.assert_allclose(features[:, 1], 4.0, rtol=1e-6)
    np.testing.assert_allclose(features[:, 2], 0.0, atol=1e-3)
    # z-up reads the vertical speed from z (0 here) and the horizontal one from (x, y).
    z_up = kinetic_features(joints, fps=fps, up_axis="z").reshape(-1, 3)
    np.testing.assert_allclose(z_up[:, 0], 5.0, rtol=1e-6)
    np.testing.assert_allclose(z_up[:, 1], 0.0, atol=1e-9)


@pytest.mark.parametrize("clip", CLIPS)
def test_geometric_reference_variant_is_exact_24_and_22_joints(ref, clip):
    features = geometric_features(ref[clip])
    assert features.dtype == np.float32 and features.shape == (32,)
    np.testing.assert_array_equal(features, ref[f"{clip}_geometric"])
    np.testing.assert_array_equal(geometric_features(ref[clip][:, :22]), ref[f"{clip}_geometric_22"])
    # Feature 5 duplicates feature 4 (the reference ignores move()'s 4th joint).
    assert features[4] == features[5]


@pytest.mark.parametrize("clip", CLIPS)
def test_geometric_corrected_variant_matches_reference_with_true_frame_time(ref, clip):
    np.testing.assert_array_equal(
        geometric_features(ref[clip], fps=60, variant="corrected"), ref[f"{clip}_geometric_corrected60"]
    )
    # At 120 FPS the hard-coded 1/120 s is the true frame time: both variants agree.
    np.testing.assert_array_equal(
        geometric_features(ref[clip], fps=120, variant="corrected"), geometric_features(ref[clip])
    )


def test_geometric_is_translation_and_yaw_invariant(ref):
    joints = ref["motion1"].astype(np.float64)
    angle = 0.7
    yaw = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]])
    moved = joints @ yaw.T + np.array([1.5, 0.0, -4.0])
    np.testing.assert_allclose(geometric_features(moved), geometric_features(joints), atol=2.0 / len(joints))


def test_geometric_22_vs_24_joints_differ_when_a_hand_is_lowest(ref):
    joints = ref["motion0"].copy()
    # Put the right hand (joint 23, absent from 22-joint input) 0.5 m below every other joint.
    joints[:, 23, 1] = joints[:, :23, 1].min(axis=1) - 0.5
    with_hands = geometric_features(joints)
    body_only = geometric_features(joints[:, :22])
    # Only the features measured from the lowest joint (16, 17, 29, 30) can change.
    changed = np.flatnonzero(with_hands != body_only)
    assert changed.size > 0 and set(changed) <= {16, 17, 29, 30}


@pytest.mark.parametrize(
    "call",
    [
        lambda: kinetic_features(np.zeros((2, 24, 3))),
        lambda: kinetic_features(np.zeros((10, 24))),
        lambda: kinetic_features(np.zeros((10, 24, 3)), variant="fixed"),
        lambda: kinetic_features(np.zeros((10, 24, 3)), up_axis="x"),
        lambda: geometric_features(np.zeros((10, 21, 3))),
        lambda: geometric_features(np.full((10, 24, 3), np.nan)),
    ],
)
def test_bad_input_raises_parameter_error(call):
    with pytest.raises(ParameterError):
        call()
