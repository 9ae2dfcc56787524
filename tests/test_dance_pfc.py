"""PFC against EDGE eval/eval_pfc.py (tests/data/dance/README.md)."""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.metrics import pfc

CLIPS = ["motion0", "motion1", "motion2", "bounce"]


@pytest.fixture(scope="module")
def clips(test_data_dir):
    features = np.load(test_data_dir / "dance" / "features.npz")
    beats = np.load(test_data_dir / "dance" / "beats.npz")
    expected = np.load(test_data_dir / "dance" / "pfc.npz")
    data = {name: features[name] for name in CLIPS[:3]}
    data["bounce"] = beats["bounce"]
    return data, {name: float(expected[f"{name}_pfc_edge"]) for name in CLIPS}


def edge_frame(joints_60fps_y_up):
    """EDGE's data preparation: 60 -> 30 FPS by stride 2, y-up -> z-up (+90 degrees about x)."""
    joints = joints_60fps_y_up[::2]
    return np.stack([joints[..., 0], -joints[..., 2], joints[..., 1]], axis=-1).astype(np.float32)


@pytest.mark.parametrize("clip", CLIPS)
def test_pfc_matches_edge(clips, clip):
    joints, expected = clips
    assert pfc(edge_frame(joints[clip]), fps=30, up_axis="z") == pytest.approx(expected[clip], rel=1e-12)


@pytest.mark.parametrize("clip", CLIPS)
def test_pfc_y_up_equals_rotated_z_up(clips, clip):
    joints, expected = clips
    # The horizontal norm does not change under the rotation, so the y-up clip scores the same.
    assert pfc(joints[clip][::2], fps=30, up_axis="y") == pytest.approx(expected[clip], rel=1e-6)


def test_pfc_zero_when_feet_are_planted(rng):
    joints = rng.normal(size=(40, 24, 3))
    joints[:, [7, 10, 8, 11]] = joints[:1, [7, 10, 8, 11]]  # feet never move
    assert pfc(joints, fps=30, up_axis="y") == 0.0


def test_pfc_static_root_is_nan_with_warning():
    joints = np.zeros((10, 24, 3))
    with pytest.warns(RuntimeWarning):
        assert np.isnan(pfc(joints, fps=30, up_axis="z"))


def test_pfc_options_are_explicit():
    joints = np.zeros((10, 24, 3))
    with pytest.raises(TypeError):
        pfc(joints)  # fps and up_axis have no defaults on purpose
    with pytest.raises(ParameterError):
        pfc(joints, fps=30, up_axis="w")
    with pytest.raises(ParameterError):
        pfc(np.zeros((10, 11, 3)), fps=30, up_axis="z")
