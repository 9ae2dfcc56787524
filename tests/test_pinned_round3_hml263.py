"""Pins of the 263 representation's IK fallback (issue 16): a bone against its rest direction.

The compiled encoder takes a half turn (``rotations.qbetween``) only for swings
with no shortest arc, patched into the right frame of the right block.
"""

from __future__ import annotations

import numpy as np

from motionkit.features import canonical_positions, joints_to_hml263


def _rotation_from_6d(six: np.ndarray) -> np.ndarray:
    """Rotation matrix from its first two columns (HumanML3D's 6D layout)."""
    first, second = six[:3].astype(np.float64), six[3:].astype(np.float64)
    return np.stack([first, second, np.cross(first, second)], axis=1)


def test_a_bone_against_its_rest_direction_gets_a_half_turn_on_every_frame(humanml3d_dir):
    # The left thigh (bone 3, rest direction -y) points straight up on every
    # frame of a clip longer than one block of the compiled encoder.  Its local
    # rotation is conj(swing(left hip)) * swing(left knee) and that of the hip
    # conj(root) * swing(left hip), so R(bone 0) R(bone 3) = conj(root) *
    # swing(knee): a yaw after a turn of -y onto +y, which sends -y to +y.
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:150, :22].astype(np.float64)
    thigh = np.linalg.norm(joints[0, 4] - joints[0, 1])
    joints[:, 4] = joints[:, 1] + [0.0, thigh, 0.0]
    features = joints_to_hml263(joints)
    assert np.isfinite(features).all()
    for frame in range(len(features)):
        hip, knee = (_rotation_from_6d(features[frame, 67 + 6 * bone : 73 + 6 * bone]) for bone in (0, 3))
        np.testing.assert_allclose(hip @ knee @ [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], atol=1e-5, err_msg=f"frame {frame}")


def test_the_half_turn_fallback_is_only_taken_for_bones_against_their_rest_direction(humanml3d_dir, monkeypatch):
    # qbetween is the fallback for swings with no shortest arc; a real clip has none.
    import motionkit.features.humanml3d as humanml3d

    def refuse(*args):
        raise AssertionError("qbetween called for a bone that is not against its rest direction")

    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:150]
    expected = joints_to_hml263(joints)
    monkeypatch.setattr(humanml3d, "qbetween", refuse)
    np.testing.assert_array_equal(joints_to_hml263(joints), expected)


def test_foot_contact_is_strictly_below_the_threshold_in_the_features(humanml3d_dir):
    # A foot joint is in contact on frame t when its squared step to frame t + 1
    # (in the canonical positions, summed over x, y, z) is *below* the threshold:
    # a threshold equal to that squared step gives no contact, the next float up does.
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:40]
    canonical = canonical_positions(joints)
    frame, column, foot = 10, 1, 10  # left toe (joint 10) is contact column 1
    dx, dy, dz = canonical[frame + 1, foot] - canonical[frame, foot]
    squared_step = dx * dx + dy * dy + dz * dz
    at = joints_to_hml263(joints, feet_threshold=squared_step)
    above = joints_to_hml263(joints, feet_threshold=np.nextafter(squared_step, np.inf))
    assert at[frame, 259 + column] == 0.0
    assert above[frame, 259 + column] == 1.0
