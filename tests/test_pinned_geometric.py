"""Pinned edges of the AIST++ geometric features (issue 16).

Each relation of the reference is a strict inequality (``>`` a threshold, an
angle strictly inside its range).  The clips below put one relation exactly
on its threshold, in float64 arithmetic that is exact, so a ``>=`` would flip
the flag.  With ``variant="corrected"`` and ``fps=1`` the frame time is 1 s.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import geometric_features
from motionkit.features.geometric import GEOMETRIC_FEATURE_NAMES, HUMERUS_LENGTH

J = {"root": 0, "lhip": 1, "rhip": 2, "lknee": 4, "rknee": 5, "lankle": 7, "rankle": 8, "ltoes": 10,
     "neck": 12, "rshoulder": 17, "lelbow": 18, "relbow": 19, "lwrist": 20, "rwrist": 21}


def _clip(**moves) -> np.ndarray:
    """Two frames of 22 joints at the origin; ``name=(before, now)`` places a joint."""
    joints = np.zeros((2, 22, 3))
    for name, (before, now) in moves.items():
        joints[0, J[name]], joints[1, J[name]] = before, now
    return joints


def _flag(joints, feature: str, **options) -> float:
    options = {"variant": "corrected", "fps": 1.0, **options}
    return geometric_features(joints, **options)[GEOMETRIC_FEATURE_NAMES.index(feature)]


def test_fast_is_strictly_above_threshold():
    speed = 2.5 * HUMERUS_LENGTH  # sqrt(d * d) == d exactly
    assert _flag(_clip(rwrist=((0, 0, 0), (speed, 0, 0))), "fast(rwrist)") == 0.0
    assert _flag(_clip(rwrist=((0, 0, 0), (np.nextafter(speed, 1), 0, 0))), "fast(rwrist)") == 1.0


def test_move_is_strictly_above_threshold():
    # lwrist moves up by L relative to rwrist, along the unit direction rwrist -> root.
    limit = 1.4 * HUMERUS_LENGTH
    clip = _clip(root=((0, 1, 0), (0, 1, 0)), lwrist=((5, 0, 0), (5, limit, 0)))
    assert _flag(clip, "move(rwrist, root, lwrist, root)") == 0.0
    clip[1, J["lwrist"], 1] = np.nextafter(limit, 1)
    assert _flag(clip, "move(rwrist, root, lwrist, root)") == 1.0


def test_nmove_is_strictly_above_threshold():
    # Normal of the neck/lhip/rhip plane is cross(lhip - neck, rhip - neck) = -y.
    limit = 1.8 * HUMERUS_LENGTH
    hips = dict(lhip=((1, 0, 0), (1, 0, 0)), rhip=((0, 0, 1), (0, 0, 1)))
    feature = "nmove(neck, rhip, lhip, rwrist)"
    assert _flag(_clip(rwrist=((0, 0, 0), (0, -limit, 0)), **hips), feature) == 0.0
    assert _flag(_clip(rwrist=((0, 0, 0), (0, -np.nextafter(limit, 1), 0)), **hips), feature) == 1.0


def test_plane_is_strictly_above_threshold():
    # Normal of root/lhip/ltoes is cross(ltoes - root, lhip - root) = +y (unit).
    limit = 0.38 * HUMERUS_LENGTH
    feet = dict(lhip=((1, 0, 0), (1, 0, 0)), ltoes=((0, 0, 1), (0, 0, 1)))
    feature = "plane(root, lhip, ltoes, rankle)"
    assert _flag(_clip(rankle=((0, 0, 0), (0, limit, 0)), **feet), feature) == 0.0
    assert _flag(_clip(rankle=((0, 0, 0), (0, np.nextafter(limit, 1), 0)), **feet), feature) == 1.0


def test_nplane_is_strictly_above_threshold():
    # Height of the right ankle above the lowest joint (0 here) against 1.2 humerus lengths.
    limit = 1.2 * HUMERUS_LENGTH
    feature = "nplane(zero, y_unit, y_min, rankle)"
    assert _flag(_clip(rankle=((0, 0, 0), (0, limit, 0))), feature) == 0.0
    assert _flag(_clip(rankle=((0, 0, 0), (0, np.nextafter(limit, 1), 0))), feature) == 1.0


def test_angle_range_is_open_at_both_ends():
    # The right arm points straight up (180 deg from root - neck, outside (25, 180))
    # with the wrist folded back onto the upper arm (elbow angle 0, outside (0, 110)).
    clip = _clip(
        neck=((0, 1, 0), (0, 1, 0)),
        rshoulder=((1, 2, 0), (1, 2, 0)), relbow=((1, 3, 0), (1, 3, 0)), rwrist=((1, 2.5, 0), (1, 2.5, 0)),
    )
    assert _flag(clip, "angle(relbow, rshoulder, relbow, rwrist)") == 0.0
    assert _flag(clip, "angle(neck, root, rshoulder, relbow)") == 0.0
    # Moving the elbow a little sideways brings both inside their ranges.
    bent = clip.copy()
    bent[1, J["relbow"]] = (1.1, 3, 0)
    assert _flag(bent, "angle(relbow, rshoulder, relbow, rwrist)") == 1.0
    assert _flag(bent, "angle(neck, root, rshoulder, relbow)") == 1.0


def test_corrected_variant_defaults_to_60_fps():
    # The root moves 0.99 * 2.3 humerus lengths per second at 60 FPS: not "fast";
    # at 61 FPS it would be (0.99 * 61 / 60 > 1).
    step = 0.99 * 2.3 * HUMERUS_LENGTH / 60
    clip = _clip(root=((0, 0, 0), (step, 0, 0)))
    assert geometric_features(clip, variant="corrected")[GEOMETRIC_FEATURE_NAMES.index("fast(root)")] == 0.0
    assert geometric_features(clip, variant="corrected", fps=61)[GEOMETRIC_FEATURE_NAMES.index("fast(root)")] == 1.0


def test_degenerate_frames_give_false_flags_without_warnings():
    # All joints at one point: every normal and direction has length zero (NaN ratios).
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        features = geometric_features(np.zeros((3, 22, 3)))
    # Only "the wrist is not 1.2 humerus lengths below the lowest joint" holds
    # (a well-defined 0 > -1.2 L); every NaN ratio compares False.
    expected = np.zeros(32, dtype=np.float32)
    expected[[GEOMETRIC_FEATURE_NAMES.index(f"nplane(zero, minus_y_unit, y_min, {w})") for w in ("rwrist", "lwrist")]] = 1
    np.testing.assert_array_equal(features, expected)


@pytest.mark.parametrize(
    ("joints", "options", "message"),
    [
        (np.zeros((1, 22, 3)), {}, r"frame"),
        (np.zeros((2, 22, 3)), {"variant": "fast"}, r"\bvariant\b.*'fast'"),
    ],
)
def test_bad_input_is_refused_with_a_reason(joints, options, message):
    with pytest.raises(ParameterError, match=message):
        geometric_features(joints, **options)
