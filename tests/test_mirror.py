"""Mirroring: HumanML3D's swap_left_right (run by us on the real 000021), 263 closed form, captions, CLI."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from click.testing import CliRunner

from motionkit_cli.main import cli
from motionkit.features import hml263_to_joints, joints_to_hml263
from motionkit.features.mirror import (REFERENCE_HAND_PAIRS, SMPLH_HAND_PAIRS, mirror_caption, mirror_hml263,
                                       mirror_joints)
from motionkit.body import SMPLH_PARENTS_52
from motionkit.exceptions import ParameterError


@pytest.fixture(scope="module")
def reference(test_data_dir):
    with np.load(test_data_dir / "humanml3d_build" / "reference_outputs.npz") as archive:
        return {key: archive[key] for key in archive.files}


def test_equals_reference_swap_left_right_on_real_000021(humanml3d_dir, test_data_dir):
    expected = json.loads((test_data_dir / "humanml3d_build" / "swap_left_right_000021.json").read_text())
    path = humanml3d_dir / "joints" / "000021.npy"
    assert hashlib.sha256(path.read_bytes()).hexdigest() == expected["input_sha256"]
    mirrored = mirror_joints(np.load(path))
    assert list(mirrored.shape) == expected["output_shape"] and str(mirrored.dtype) == expected["output_dtype"]
    assert hashlib.sha256(np.ascontiguousarray(mirrored).tobytes()).hexdigest() == expected[
        "output_sha256_of_c_order_bytes"]


def test_mirror_of_reference_clip_joints_and_its_263(reference):
    # Reference joints/M000000 = swap_left_right(joints/000000) (52 joints, hands included).
    np.testing.assert_array_equal(mirror_joints(reference["joints/000000"]), reference["joints/M000000"])
    # The 263 of a mirrored clip is the 263 of the mirrored joints (reference M file, float32 tolerance).
    features = joints_to_hml263(mirror_joints(reference["joints/000009"])[:, :22])
    np.testing.assert_allclose(features, reference["new_joint_vecs/M000009"], atol=1e-4)


def test_hand_pairing_reference_and_fixed(rng):
    joints = rng.normal(size=(4, 52, 3))
    for hands in ("humanml3d", "fixed"):
        np.testing.assert_array_equal(mirror_joints(mirror_joints(joints, hands=hands), hands=hands), joints)
    fixed = mirror_joints(joints, hands="fixed")
    reference = mirror_joints(joints)
    for left, right in SMPLH_HAND_PAIRS:  # the same finger of the other hand
        np.testing.assert_array_equal(fixed[:, left], joints[:, right] * [-1, 1, 1])
    for left, right in REFERENCE_HAND_PAIRS:  # the reference's scrambled fingers
        np.testing.assert_array_equal(reference[:, right], joints[:, left] * [-1, 1, 1])
    # the body (22 joints) is the same in both
    np.testing.assert_array_equal(fixed[:, :22], reference[:, :22])
    with pytest.raises(ParameterError, match="shape"):
        mirror_joints(joints[:, :10])


def test_fixed_hands_keep_each_finger_on_real_000021(humanml3d_dir):
    # Real hands are nearly symmetric: a correct mirror leaves every bone length where it was
    # (within 1.5 mm), the reference's pairing puts e.g. a pinky's lengths on the index finger.
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:1]

    def lengths(x):
        bones = np.linalg.norm(x[0] - x[0][SMPLH_PARENTS_52], axis=-1)
        return bones[22:]

    assert np.abs(lengths(mirror_joints(joints, hands="fixed")) - lengths(joints)).max() < 1.5e-3
    assert np.abs(lengths(mirror_joints(joints)) - lengths(joints)).max() > 5e-3


def test_mirror_hml263_closed_form(reference):
    features = reference["new_joint_vecs/000004"]
    mirrored = mirror_hml263(features)
    np.testing.assert_array_equal(mirror_hml263(mirrored), features)
    # decoding commutes with mirroring
    np.testing.assert_allclose(hml263_to_joints(mirrored), mirror_joints(hml263_to_joints(features)), atol=1e-6)
    # vs the reference's M file (computed from mirrored raw joints: other retargeting), measured bound
    difference = np.abs(mirrored - reference["new_joint_vecs/M000004"])
    assert difference[:, :259].max() < 0.03


def test_captions():
    assert mirror_caption("A man turns Left, then RIGHT; leftover rightly") == \
        "A man turns Right, then LEFT; leftover rightly"
    line = "walks clockwise to the left#walk/VERB clockwise/ADV to/ADP the/DET left/NOUN#0.0#0.0"
    assert mirror_caption(line) == (
        "walks counterclockwise to the right#walk/VERB counterclockwise/ADV to/ADP the/DET right/NOUN#0.0#0.0")
    assert mirror_caption(mirror_caption(line)) == line


def test_features_mirror_cli(reference, tmp_path):
    source = tmp_path / "in"
    source.mkdir()
    np.save(source / "000000.npy", reference["joints/000000"])
    np.save(source / "000004.npy", reference["new_joint_vecs/000004"])
    (source / "000004.txt").write_text("turn left#turn/VERB left/ADV#0.0#0.0\n")
    np.save(source / "bad.npy", np.zeros((3, 5)))
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["features", "mirror", str(source), str(out)])
    assert result.exit_code == 1 and "bad.npy" in result.output and "3 mirrored" in result.output
    np.testing.assert_array_equal(np.load(out / "M000000.npy"), reference["joints/M000000"])
    np.testing.assert_array_equal(np.load(out / "M000004.npy"), mirror_hml263(reference["new_joint_vecs/000004"]))
    assert (out / "M000004.txt").read_text() == "turn right#turn/VERB right/ADV#0.0#0.0\n"
    again = CliRunner().invoke(cli, ["features", "mirror", str(source), str(out)])
    assert "3 already done" in again.output
