"""Pins of the skeleton specification's checks (issue 23's ``motionkit.skeleton_spec``; issue 25).

A spec is data; these tests build small specs by hand -- a 2-joint one at the size limit, a 3-joint
chain -- and change one field at a time.  Each refusal is pinned by its whole message; target
lengths are checked against float32-rounded bone lengths worked out by hand.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.skeleton_spec import HML22, smplx_body_hand_joints, spec_for_dim, with_target


def _spec(**changes):
    fields = dict(name="tiny3", joint_names=("root", "mid", "tip"), parents=np.array([-1, 0, 1]),
                  raw_offsets=np.array([[0, 0, 0], [0, 1, 0], [0, 1, 0]]), kinematic_chain=((0, 1, 2),),
                  face_joints=(0, 1, 1, 2), left_foot=(2,), right_foot=(2,), leg_joints=(1, 2), up_joints=(0, 1),
                  target_lengths=None, target_source="", left_right_pairs=())
    fields.update(changes)
    return dataclasses.replace(HML22, **fields)


def _refusal(**changes) -> str:
    with pytest.raises(ParameterError) as error:
        _spec(**changes)
    return str(error.value)


def test_small_specs_are_accepted():
    assert _spec().n_joints == 3 and _spec().target_lengths is None
    two = _spec(name="two", joint_names=("root", "tip"), parents=np.array([-1, 0]),
                raw_offsets=np.array([[0, 0, 0], [1, 0, 0]]), kinematic_chain=((0, 1),), face_joints=(0, 1, 0, 1),
                left_foot=(1,), right_foot=(1,), leg_joints=(0, 1), up_joints=(0, 1))
    assert two.n_joints == 2
    assert _spec(target_lengths=np.array([0.0, 0.5, 0.5])).target_lengths.shape == (3,)


def test_the_shapes_must_match_the_joint_names():
    message = "spec 'tiny3': parents (J,) and raw_offsets (J, 3) must match its 3 joint names"
    assert _refusal(parents=np.array([-1, 0])) == message
    assert _refusal(raw_offsets=np.zeros((3, 2))) == message
    one = "spec 'one': parents (J,) and raw_offsets (J, 3) must match its 1 joint names"
    assert _refusal(name="one", joint_names=("root",), parents=np.array([-1]), raw_offsets=np.zeros((1, 3)),
                    kinematic_chain=((0,),), face_joints=(0, 0, 0, 0), left_foot=(0,), right_foot=(0,),
                    leg_joints=(0, 0), up_joints=(0, 0)) == one


@pytest.mark.parametrize("parents", [[0, 0, 1], [-1, -1, 1], [-1, 0, 2], [-1, 2, 1]])
def test_the_root_comes_first_and_every_parent_before_its_child(parents):
    assert _refusal(parents=np.array(parents)) == (
        "spec 'tiny3': joint 0 must be the root and every parent must come before its child")


@pytest.mark.parametrize("offset", [[0, 2, 0], [0.5, 0.5, 0], [0, 0, 0]])
def test_raw_offsets_are_signed_unit_axes(offset):
    assert _refusal(raw_offsets=np.array([[0, 0, 0], offset, [0, 1, 0]])) == (
        "spec 'tiny3': every raw offset must be a signed unit axis such as (0, -1, 0)")


@pytest.mark.parametrize("field", ["face_joints", "left_foot", "up_joints"])
def test_named_joints_are_joints_of_the_spec(field):
    values = {"face_joints": (0, 1, 1, 3), "left_foot": (3,), "up_joints": (0, 3)}
    assert _refusal(**{field: values[field]}) == (
        "spec 'tiny3': a face / foot / leg / up / mirror joint is not one of its 3 joints")


def test_target_lengths_have_one_length_per_joint():
    assert _refusal(target_lengths=np.array([0.0, 0.5])) == "spec 'tiny3': target_lengths must have shape (3,)"


def test_with_target_rounds_frame_zero_bones_to_float32():
    joints = np.array([[[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.1, 0.3]]])  # one frame is enough
    spec = with_target(_spec(), joints)
    assert spec.target_lengths.dtype == np.float64 and spec.target_source == "user"
    assert spec.target_lengths.tolist() == [0.0, float(np.float32(0.1)), float(np.float32(0.3))]
    assert spec.target_lengths[1] != 0.1  # the float32 rounding is kept, as the reference's tensor
    assert not spec.target_lengths.flags.writeable
    with pytest.raises(ValueError):
        spec.target_lengths[1] = 1.0
    assert with_target(_spec(), np.concatenate([joints, joints + 1.0]), source="mine").target_source == "mine"
    # Bones of 2 m are fine (no unit is assumed); a zero-length first bone is not.
    assert with_target(_spec(), joints * 20).target_lengths[2] == float(np.float32(6.0))
    flat = joints.copy()
    flat[0, 1] = flat[0, 0]
    with pytest.raises(ParameterError) as error:
        with_target(_spec(), flat, source="frame.npy")
    assert str(error.value) == "the target skeleton of 'tiny3' has a zero-length bone on frame 0 (frame.npy)"


def test_with_target_needs_the_specs_joints():
    for joints, message in ((np.zeros((1, 2, 3)), "joints must have at least 3 joints, got shape (1, 2, 3)"),
                            (np.zeros((0, 3, 3)), "joints must have at least 1 frames, got shape (0, 3, 3)")):
        with pytest.raises(ParameterError) as error:
            with_target(_spec(), joints)
        assert str(error.value) == message


def test_smplx_body_and_hands_are_joints_0_21_and_25_54():
    joints = np.arange(2 * 56 * 3, dtype=np.float64).reshape(2, 56, 3)
    expected = joints[:, list(range(22)) + list(range(25, 55))]
    np.testing.assert_array_equal(smplx_body_hand_joints(joints), expected)
    for bad in (np.zeros((2, 60)), np.zeros((2, 54, 3))):
        with pytest.raises(ParameterError) as error:
            smplx_body_hand_joints(bad)
        assert str(error.value) == f"SMPL-X body + hands need (T, >= 55, 3) joints, got {bad.shape}"


def test_spec_for_an_unknown_dimension_lists_the_shipped_ones():
    with pytest.raises(ParameterError) as error:
        spec_for_dim(100)
    assert str(error.value) == ("no skeleton has 100 channels per frame; expected one of (263, 251, 623) "
                                "(hml22, kit21, body_hands52)")
