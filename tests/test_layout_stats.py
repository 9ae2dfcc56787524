"""Channel layout and the HumanML3D Mean/Std convention."""

import warnings

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.features import HML263_DIM, HML263_LAYOUT, mean_std, split_hml263


def test_layout_groups_hold_what_the_released_data_holds(humanml3d_dir):
    """Each named group of a released HumanML3D clip against its released joints (independent data)."""
    edges = [(group.start, group.stop) for group in HML263_LAYOUT.values()]
    assert edges[0][0] == 0 and edges[-1][1] == HML263_DIM
    assert all(stop == next_start for (_, stop), (next_start, _) in zip(edges, edges[1:]))
    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    joints = np.load(humanml3d_dir / "new_joints" / "012314.npy")[: len(features)]
    assert features.shape[1] == HML263_DIM
    # Root height is the root's y; the root-relative positions keep y and the horizontal distance to the root.
    np.testing.assert_array_equal(features[:, HML263_LAYOUT["root_height"]][:, 0], joints[:, 0, 1])
    ric = features[:, HML263_LAYOUT["ric_positions"]].reshape(len(features), 21, 3)
    np.testing.assert_array_equal(ric[..., 1], joints[:, 1:, 1])
    horizontal = np.linalg.norm(joints[:, 1:, [0, 2]] - joints[:, :1, [0, 2]], axis=-1)
    np.testing.assert_allclose(np.linalg.norm(ric[..., [0, 2]], axis=-1), horizontal, atol=1e-6)
    # Foot contacts are binary; 6D rotations are two unit columns.
    assert set(np.unique(features[:, HML263_LAYOUT["foot_contacts"]])) == {0.0, 1.0}
    rot6d = features[:, HML263_LAYOUT["rotations_6d"]].reshape(len(features), 21, 6)
    np.testing.assert_allclose(np.linalg.norm(rot6d[..., :3], axis=-1), 1.0, atol=1e-5)


def test_split_hml263_shapes_and_views(rng):
    features = rng.normal(size=(2, 5, 263)).astype(np.float32)
    parts = split_hml263(features)
    assert parts["ric_positions"].shape == (2, 5, 21, 3)
    assert parts["rotations_6d"].shape == (2, 5, 21, 6)
    assert parts["local_velocities"].shape == (2, 5, 22, 3)
    assert parts["root_rot_velocity"].shape == (2, 5)
    np.testing.assert_array_equal(parts["ric_positions"][1, 3, 0], features[1, 3, 4:7])
    np.testing.assert_array_equal(parts["foot_contacts"], features[..., 259:])


def test_mean_std_convention(rng):
    sequences = [rng.normal(loc=i, scale=1 + i, size=(20 + 7 * i, 263)).astype(np.float32) for i in range(4)]
    mean, std = mean_std(sequences)
    stacked = np.concatenate(sequences).astype(np.float64)
    np.testing.assert_allclose(mean, stacked.mean(0), rtol=1e-5)
    per_channel = stacked.std(0)
    # The std of each channel group is replaced by the group average.
    boundaries = [0, 1, 3, 4, 67, 193, 259, 263]
    for start, stop in zip(boundaries, boundaries[1:]):
        np.testing.assert_allclose(std[start:stop], per_channel[start:stop].mean(), rtol=1e-5)
    assert mean.dtype == std.dtype == np.float32


def test_released_std_is_group_constant(humanml3d_dir):
    std = np.load(humanml3d_dir / "Std.npy")
    for name, group in HML263_LAYOUT.items():
        assert np.unique(std[group]).size == 1, name


def test_mean_std_skips_nan_sequences_with_a_warning(rng):
    good = rng.normal(size=(10, 263))
    bad = good.copy()
    bad[3, 7] = np.nan
    with pytest.warns(UserWarning, match="sequence 1 contains NaN"):
        mean, std = mean_std([good, bad])
    expected_mean, _ = mean_std([good])
    np.testing.assert_array_equal(mean, expected_mean)
    with pytest.raises(ParameterError, match="NaN"):
        mean_std([good, bad], skip_nan=False)
    with pytest.raises(ParameterError, match=r"\(T, 263\)"):
        mean_std([np.zeros((4, 262))])
    # Not numbers (np.isnan once raised TypeError on them).
    for dtype in (object, "U3", "M8[s]", np.complex128):
        with pytest.raises(ParameterError, match=r"^sequence 0 must hold real numbers, got dtype "):
            mean_std([np.zeros((4, 263), dtype=dtype)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ParameterError, match="at least one"):
            mean_std([bad])
