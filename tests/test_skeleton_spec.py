"""One representation for any skeleton (issue 23): KIT-ML 251, body + hands 623, HumanML3D 263.

Expected values are reference outputs stored in ``tests/data/skeletons/``
(text-to-motion's KIT branch and Motion-X's HumanTOMATO / tomato
``motion_representation.py``, run outside this repository; see its README),
and motionkit's own 22-joint path for the 52 -> 263 transfer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import (
    body_channels,
    features_to_joints,
    joints_to_features,
    joints_to_hml263,
    layout,
    mean_std,
    split_features,
)
from motionkit.skeleton_spec import BODY_HANDS52, HML22, KIT21, SPECS, SkeletonSpec, spec_for_dim, with_target
from skeleton_motions import kit_from_smpl, kit_motions

DATA = Path(__file__).parent / "data" / "skeletons"

# Max |motionkit - reference| per channel group measured on this machine (docs/representation.md), with
# headroom.  KIT-ML is in millimetres.  The rotations of a bone almost against its rest direction carry the
# reference's rounding amplified (KIT's hips and shoulders, see the docs): kit_walking's exactly horizontal
# synthetic hips are the worst case.
KIT_TOLERANCE = {
    "kit_turning": {"root_rot_velocity": 1e-6, "root_linear_velocity": 1e-3, "root_height": 3e-4,
                    "ric_positions": 5e-3, "rotations_6d": 2e-4, "local_velocities": 5e-3, "foot_contacts": 0},
    "kit_walking": {"root_rot_velocity": 1e-4, "root_linear_velocity": 2e-2, "root_height": 1e-3,
                    "ric_positions": 6e-2, "rotations_6d": 2e-2, "local_velocities": 5e-2, "foot_contacts": 0},
    "kit000021": {"root_rot_velocity": 5e-6, "root_linear_velocity": 2e-3, "root_height": 3e-4,
                  "ric_positions": 6e-3, "rotations_6d": 2e-4, "local_velocities": 6e-3, "foot_contacts": 0},
}
HANDS_TOLERANCE = {"root_rot_velocity": 1e-5, "root_linear_velocity": 1e-5, "root_height": 1e-6,
                   "ric_positions": 1e-5, "rotations_6d": 5e-4, "local_velocities": 1e-5, "foot_contacts": 0}


@pytest.fixture(scope="module")
def kit_reference():
    with np.load(DATA / "kit_reference.npz") as archive:
        return dict(archive)


@pytest.fixture(scope="module")
def hands_reference():
    with np.load(DATA / "body_hands_reference.npz") as archive:
        return dict(archive)


@pytest.fixture(scope="module")
def amass000021(humanml3d_dir):
    return np.load(humanml3d_dir / "joints" / "000021.npy")


@pytest.fixture(scope="module")
def kit_spec(amass000021):
    # The reference run's target skeleton: frame 0 of the KIT-mapped 000021 (KIT-ML's 03950_gt is not public).
    return with_target(KIT21, kit_from_smpl(amass000021), source="kit000021")


def assert_groups_close(features, expected, spec, tolerance, label):
    assert features.shape == expected.shape, label
    for name, group in layout(spec).items():
        error = np.abs(features[:, group].astype(np.float64) - expected[:, group]).max()
        assert error <= tolerance[name], f"{label} {name}: {error:.3g} > {tolerance[name]:.3g}"


def test_shipped_specs_have_the_reference_sizes():
    assert [(s.n_joints, s.dim) for s in SPECS.values()] == [(22, 263), (21, 251), (52, 623)]
    assert spec_for_dim(251) is KIT21 and spec_for_dim(623) is BODY_HANDS52 and spec_for_dim(263) is HML22
    for spec in SPECS.values():
        groups = list(layout(spec).values())
        assert groups[0].start == 0 and groups[-1].stop == spec.dim
        assert all(a.stop == b.start for a, b in zip(groups[:-1], groups[1:]))
    # Motion-X's recover_from_ric slices the RIC channels as 4 : 4 + 3 (J - 1).
    assert layout(BODY_HANDS52)["ric_positions"] == slice(4, 4 + 51 * 3)
    with pytest.raises(ParameterError, match="no skeleton has 264 channels"):
        spec_for_dim(264)


def test_a_spec_that_the_representation_cannot_use_is_refused():
    fields = {f: getattr(HML22, f) for f in HML22.__dataclass_fields__}
    offsets = np.array(HML22.raw_offsets)
    offsets[3] = (0, 0.5, 0.5)
    with pytest.raises(ParameterError, match="signed unit axis"):
        SkeletonSpec(**{**fields, "raw_offsets": offsets})
    parents = np.array(HML22.parents)
    parents[4] = 7
    with pytest.raises(ParameterError, match="parent must come before"):
        SkeletonSpec(**{**fields, "parents": parents})
    with pytest.raises(ParameterError, match="chains must visit every joint"):
        SkeletonSpec(**{**fields, "kinematic_chain": HML22.kinematic_chain[:-1]})
    with pytest.raises(ParameterError, match="units"):
        SkeletonSpec(**{**fields, "units": "cm"})


def test_kit_without_its_target_skeleton_says_where_to_get_it():
    with pytest.raises(ParameterError, match="03950_gt.*with_target"):
        joints_to_features(kit_from_smpl(_walk()), KIT21)


def _walk():
    from motionkit.synthetic import walking

    return walking(40)


def test_kit_target_skeleton_equals_the_references_offsets(kit_spec, kit_reference):
    # get_offsets_joints: raw offset x frame-0 bone length, in a float32 tensor.
    np.testing.assert_array_equal(kit_spec.target_lengths, np.abs(kit_reference["tgt_offsets"]).max(axis=1))


@pytest.mark.parametrize("name", ["kit_turning", "kit_walking", "kit000021"])
def test_kit_features_and_joints_match_text_to_motion(name, kit_spec, kit_reference, amass000021):
    joints = kit_motions(amass000021)[name]
    features = joints_to_features(joints, kit_spec)
    assert_groups_close(features, kit_reference[f"{name}_features"], kit_spec, KIT_TOLERANCE[name], name)
    # recover_from_ric of the reference's own features (the decoder alone), in mm.
    recovered = features_to_joints(kit_reference[f"{name}_features"], kit_spec)
    np.testing.assert_allclose(recovered, kit_reference[f"{name}_joints"], atol=2e-3, rtol=0)


@pytest.mark.parametrize("name", ["hands000021", "amass_sample_smplh", "dmpl_sample"])
def test_body_hand_features_match_humantomato(name, hands_reference, amass000021, amass_dir, test_data_dir):
    if name == "hands000021":
        joints = amass000021
    else:
        joints = _amass_fk(amass_dir / f"{name}.npz", test_data_dir)
    features = joints_to_features(joints, BODY_HANDS52)
    expected = hands_reference[f"{name}_features"]
    assert_groups_close(features[: len(expected)], expected, BODY_HANDS52, HANDS_TOLERANCE, name)


def _amass_fk(path, test_data_dir):
    """SMPL-H FK of an AMASS sample (synthetic model, as the reference run had), 20 FPS, y-up, x *= -1."""
    from motionkit.body import load_body_model
    from motionkit.convert.amass import amass_joints, read_amass

    motion = read_amass(path.read_bytes(), path=str(path))
    model = load_body_model(test_data_dir / "humanml3d_build" / "inputs" / "body_models" / "male" / "model.npz")
    joints = amass_joints(motion, model, frames=np.arange(0, len(motion.poses), int(motion.fps / 20)))
    joints[..., 0] *= -1
    return joints


def test_body_hand_target_and_recovered_joints(hands_reference, amass000021):
    np.testing.assert_array_equal(BODY_HANDS52.target_lengths,
                                  np.abs(hands_reference["tgt_offsets"]).max(axis=1))
    expected = hands_reference["hands000021_joints"]
    recovered = features_to_joints(joints_to_features(amass000021, BODY_HANDS52), BODY_HANDS52)
    np.testing.assert_allclose(recovered[: len(expected)], expected, atol=3e-6, rtol=0)


@pytest.mark.parametrize("variant", ["humanml3d", "fixed"])
def test_52_to_263_transfer_is_the_22_joint_path_bit_for_bit(amass000021, variant):
    features = joints_to_features(amass000021, BODY_HANDS52, variant=variant)
    body = features[:, body_channels(BODY_HANDS52)]
    np.testing.assert_array_equal(body, joints_to_hml263(amass000021, variant=variant))
    # Motion-X's own slicing (transfer_to_body_only_humanml.py) names the same channels.
    J, B = 52, 22
    motionx = np.concatenate([features[:, : 4 + (B - 1) * 3], features[:, 4 + (J - 1) * 3: 4 + (J - 1) * 3 + (B - 1) * 6],
                              features[:, 4 + (J - 1) * 9: 4 + (J - 1) * 9 + B * 3], features[:, -4:]], axis=1)
    np.testing.assert_array_equal(body, motionx)


def test_hml22_spec_is_joints_to_hml263():
    joints = _walk()
    np.testing.assert_array_equal(joints_to_features(joints, HML22), joints_to_hml263(joints))
    assert features_to_joints(joints_to_features(joints), HML22).shape == (39, 22, 3)


def test_other_skeletons_decode_on_torch_like_numpy(kit_spec, amass000021):
    torch = pytest.importorskip("torch")
    for spec, joints in ((kit_spec, kit_from_smpl(amass000021)), (BODY_HANDS52, amass000021[:60])):
        features = joints_to_features(joints, spec)
        expected = features_to_joints(features.astype(np.float64), spec)
        tensor = torch.tensor(features, dtype=torch.float64, requires_grad=True)
        recovered = features_to_joints(tensor, spec)
        np.testing.assert_allclose(recovered.detach().numpy(), expected, atol=1e-9 * max(1.0, 1 / spec.metres_per_unit))
        recovered.sum().backward()
        assert tensor.grad.shape == tensor.shape


def test_kit_input_in_metres_is_refused_with_the_units(kit_spec, amass000021):
    with pytest.raises(ParameterError, match=r"leg .* mm on frame 0, expected about 800 mm"):
        joints_to_features(kit_from_smpl(amass000021) / 1000.0, kit_spec)


def test_mean_std_groups_follow_the_spec(amass000021):
    features = joints_to_features(amass000021, BODY_HANDS52)
    mean, std = mean_std([features], spec=BODY_HANDS52)
    np.testing.assert_allclose(mean, features.mean(axis=0), rtol=1e-6, atol=1e-7)
    rotations = layout(BODY_HANDS52)["rotations_6d"]
    np.testing.assert_allclose(std[rotations], features[:, rotations].std(axis=0).mean(), rtol=1e-5)
    assert split_features(features, BODY_HANDS52)["rotations_6d"].shape == (179, 51, 6)
    with pytest.raises(ParameterError, match=r"\(T, 623\)"):
        mean_std([features[:, :263]], spec=BODY_HANDS52)


def test_mirrored_features_decode_to_mirrored_joints_for_every_skeleton(kit_spec, amass000021):
    from motionkit.features.mirror import mirror_features, mirror_hml263, mirror_spec_joints

    features = joints_to_hml263(amass000021)
    np.testing.assert_array_equal(mirror_features(features), mirror_hml263(features))
    for spec, joints in ((kit_spec, kit_from_smpl(amass000021)), (BODY_HANDS52, amass000021)):
        features = joints_to_features(joints, spec)
        mirrored = mirror_features(features, spec)
        np.testing.assert_array_equal(mirror_features(mirrored, spec), features)
        decoded = features_to_joints(mirrored.astype(np.float64), spec)
        expected = mirror_spec_joints(features_to_joints(features.astype(np.float64), spec), spec)
        np.testing.assert_allclose(decoded, expected, atol=1e-9 / spec.metres_per_unit)
    # The fingers go to the same finger of the other hand: left index1 (22) <-> right index1 (37).
    ric = layout(BODY_HANDS52)["ric_positions"]
    mirrored = mirror_features(features)
    np.testing.assert_array_equal(mirrored[:, ric.start + 3 * 21: ric.start + 3 * 22],
                                  features[:, ric.start + 3 * 36: ric.start + 3 * 37] * [-1, 1, 1])


def test_render_input_reads_other_skeletons_and_draws_the_fingers(kit_spec, amass000021):
    from motionkit.viz.motion_input import motion_from_array
    from motionkit.viz.scene import CHAIN_COLOURS, FINGER_COLOURS, build_scene

    hands = joints_to_features(amass000021[:30], BODY_HANDS52)
    motion = motion_from_array(hands)
    assert motion.spec is BODY_HANDS52 and motion.joints.shape == (29, 52, 3)
    np.testing.assert_array_equal(motion.contacts, hands[:, -4:] > 0.5)
    kit = joints_to_features(kit_from_smpl(amass000021)[:30], kit_spec)
    drawn = motion_from_array(kit)
    np.testing.assert_allclose(drawn.joints, features_to_joints(kit.astype(np.float32), kit_spec) / 1000.0)
    assert motion_from_array(kit_from_smpl(amass000021)).joints.max() < 3.0  # KIT joints in mm, drawn in metres
    panel = build_scene([motion]).panels[0]
    colours = [line.get_color() for line in panel.chains]
    assert len(colours) == 15 and tuple(colours[:5]) == CHAIN_COLOURS  # the body as before
    assert colours[5:10] == [FINGER_COLOURS["left"]] * 5 and colours[10:] == [FINGER_COLOURS["right"]] * 5
