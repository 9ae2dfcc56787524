"""Degenerate joints get a ParameterError naming the joint and the first frame, never NaN features.

Regression tests of issue 10 #5: a zero-length bone, a wrist collapsed onto the
elbow from frame 50, and joints rounded to whole metres used to give 54,131 NaN
channels without an exception.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import synthetic_motions
from motionkit import ParameterError
from motionkit.features import joints_to_hml263
from motionkit.skeleton import SMPL_JOINT_NAMES, T2M_PARENTS


def _first_zero_bone(joints):
    """(joint, frame) of the first bone shorter than 1e-6 m, by plain numpy (independent of the library)."""
    bones = joints[:, 1:22] - joints[:, T2M_PARENTS[1:]]
    short = np.linalg.norm(bones, axis=-1) < 1e-6
    frame = int(np.argmax(short.any(axis=1)))
    return int(np.argmax(short[frame])) + 1, frame


@pytest.fixture
def walk():
    return synthetic_motions.walking(n_frames=120, seed=0)


def _expect_named_error(joints, joint, frame):
    message = rf"joint {joint} \({SMPL_JOINT_NAMES[joint]}\) coincides with its parent .* on frame {frame}\b"
    with pytest.raises(ParameterError, match=message):
        joints_to_hml263(joints)


def test_zero_length_bone(walk):
    walk[:, 15] = walk[:, 12]  # head on the neck
    _expect_named_error(walk, 15, 0)


def test_wrist_collapsed_from_frame_50(walk):
    walk[50:, 21] = walk[50:, 19]
    _expect_named_error(walk, 21, 50)
    # Up to frame 50 the same clip is fine.
    assert np.all(np.isfinite(joints_to_hml263(walk[:50])))


@pytest.mark.parametrize("source", ["synthetic", "amass"])
def test_rounded_joints(walk, source, request):
    joints = walk if source == "synthetic" else np.load(request.getfixturevalue("humanml3d_dir") / "joints" / "000021.npy")[:, :22]
    rounded = np.round(joints)
    try:
        joint, frame = _first_zero_bone(rounded)
    except ValueError:  # pragma: no cover - every rounded body has a zero bone
        pytest.fail("expected a zero-length bone")
    with pytest.raises(ParameterError) as error:
        joints_to_hml263(rounded)
    # Either the leg-length check of frame 0 or the bone check; both name the frame.
    text = str(error.value)
    assert re.search(rf"on frame {frame}\b", text) or "right leg" in text, text
    if "coincides" in text:
        assert f"joint {joint} ({SMPL_JOINT_NAMES[joint]})" in text


def test_hips_and_shoulders_without_a_facing_direction(walk):
    # From frame 30 hips and shoulders sit straight above their parents: after
    # retargeting, the left-right vector is vertical and there is no heading.
    up = np.array([0.0, 0.1, 0.0])
    for joint, parent, height in [(1, 0, 1), (2, 0, 2), (13, 9, 1), (14, 9, 2), (16, 13, 1), (17, 14, 1)]:
        walk[30:, joint] = walk[30:, parent] + height * up
    with pytest.raises(ParameterError, match=r"give no facing direction on frame 30\b"):
        joints_to_hml263(walk, check_up_axis=False)


def test_cli_writes_no_file_for_degenerate_joints(tmp_path, walk):
    from click.testing import CliRunner

    from motionkit_cli.main import cli

    folder = tmp_path / "joints"
    folder.mkdir()
    np.save(folder / "good.npy", walk.astype(np.float32))
    collapsed = walk.copy()
    collapsed[50:, 21] = collapsed[50:, 19]
    np.save(folder / "collapsed.npy", collapsed.astype(np.float32))
    result = CliRunner().invoke(cli, ["features", "to-hml263", str(folder), str(tmp_path / "vecs"), "-j", "1"])
    assert result.exit_code == 1
    assert "collapsed.npy" in result.output and "right_wrist" in result.output and "frame 50" in result.output
    assert sorted(p.name for p in (tmp_path / "vecs").glob("*.npy")) == ["good.npy"]
