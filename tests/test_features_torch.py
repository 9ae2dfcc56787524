"""The representation on torch tensors: the numpy numbers, gradients, padded batches.

The numpy path is the one tested against the HumanML3D reference outputs
(tests/test_hml263.py); here the torch path is compared with it on the same
reference fixtures, so both run the one implementation of motionkit._array_api.
"""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from motionkit import ParameterError  # noqa: E402
from motionkit.data import denormalize, normalize, training_std  # noqa: E402
from motionkit.features import foot_contacts, hml263_to_joints, recover_root, resample  # noqa: E402
from motionkit.skeleton import bone_lengths  # noqa: E402

VARIANTS = ["humanml3d", "fixed"]
SYNTHETIC = ["walking", "turning", "standing", "jumping", "short2", "short4"]



@pytest.fixture(scope="module")
def reference(test_data_dir):
    with np.load(test_data_dir / "humanml3d" / "reference_263.npz") as data:
        return dict(data)


@pytest.fixture(scope="module")
def released(humanml3d_dir):
    return {
        "features": np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy"),
        "mean": np.load(humanml3d_dir / "Mean.npy"),
        "std": np.load(humanml3d_dir / "Std.npy"),
    }


def _reference_features(reference):
    return [reference["amass000021_features"]] + [reference[f"{name}_features"] for name in SYNTHETIC]


# --- the numpy numbers ----------------------------------------------------------------------


@pytest.mark.parametrize("variant", VARIANTS)
def test_float64_joints_equal_numpy_on_reference_fixtures(reference, variant):
    for features in _reference_features(reference):
        features64 = features.astype(np.float64)
        expected = hml263_to_joints(features64, variant=variant)
        got = hml263_to_joints(torch.from_numpy(features64), variant=variant)
        assert got.dtype == torch.float64 and tuple(got.shape) == expected.shape
        np.testing.assert_allclose(got.numpy(), expected, rtol=0, atol=1e-10)
        heading, root = recover_root(torch.from_numpy(features64), variant=variant)
        expected_heading, expected_root = recover_root(features64, variant=variant)
        np.testing.assert_allclose(heading.numpy(), expected_heading, rtol=0, atol=1e-10)
        np.testing.assert_allclose(root.numpy(), expected_root, rtol=0, atol=1e-10)


def test_released_clip_float64_and_float32(released, reference):
    features = released["features"]
    np.testing.assert_allclose(
        hml263_to_joints(torch.from_numpy(features.astype(np.float64))).numpy(),
        hml263_to_joints(features.astype(np.float64)), rtol=0, atol=1e-10,
    )
    # float32 tensors are computed in float32; numpy computes float32 input in float64.
    for features32 in [features] + _reference_features(reference):
        got = hml263_to_joints(torch.from_numpy(features32))
        assert got.dtype == torch.float32
        np.testing.assert_allclose(got.numpy(), hml263_to_joints(features32), rtol=0, atol=1e-5)


def test_contacts_and_bone_lengths_equal_numpy(reference):
    joints = reference["amass000021_joints"].astype(np.float64)  # (179, 22, 3), reference output
    contacts = foot_contacts(torch.from_numpy(joints))
    np.testing.assert_array_equal(contacts.numpy(), foot_contacts(joints))
    assert 0 < contacts.numpy().mean() < 1  # both labels occur, so the comparison means something
    np.testing.assert_allclose(bone_lengths(torch.from_numpy(joints)).numpy(), bone_lengths(joints), rtol=0, atol=1e-12)
    joints32 = joints.astype(np.float32)
    np.testing.assert_allclose(bone_lengths(torch.from_numpy(joints32)).numpy(), bone_lengths(joints32), atol=1e-6)


def test_normalisation_with_the_folder_statistics(released):
    features, mean, std = released["features"], released["mean"], training_std(released["std"], feat_bias=25)
    normalised = normalize(torch.from_numpy(features), mean, std)
    np.testing.assert_array_equal(normalised.numpy(), normalize(features, mean, std))
    # Statistics may be tensors too; float64 follows the float64 numpy formula.
    features64 = torch.from_numpy(features.astype(np.float64))
    got = normalize(features64, torch.from_numpy(mean.astype(np.float64)), torch.from_numpy(std.astype(np.float64)))
    np.testing.assert_allclose(got.numpy(), (features.astype(np.float64) - mean) / std, rtol=0, atol=1e-10)
    np.testing.assert_allclose(denormalize(got, mean, std).numpy(), features, rtol=0, atol=1e-10)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("rates", [(20, 60), (60, 20), (30, 20), (59.94, 20)])
def test_resample_equals_numpy(released, rates, dtype):
    features = released["features"].astype(np.float64 if dtype == torch.float64 else np.float32)
    got = resample(torch.from_numpy(features), *rates, method="linear")
    np.testing.assert_allclose(got.numpy(), resample(features, *rates, method="linear"), rtol=0, atol=1e-12)


# --- gradients ------------------------------------------------------------------------------


def _small_features(rng, batch=2, frames=5):
    return torch.from_numpy(rng.normal(scale=0.1, size=(batch, frames, 263))).requires_grad_()


@pytest.mark.parametrize("variant", VARIANTS)
def test_gradcheck_recovery(rng, variant):
    features = _small_features(rng)
    assert torch.autograd.gradcheck(lambda f: hml263_to_joints(f, variant=variant), (features,), fast_mode=True)
    assert torch.autograd.gradcheck(lambda f: recover_root(f, variant=variant), (features,), fast_mode=True)


def test_gradcheck_bones_normalisation_resample(rng, released):
    joints = torch.from_numpy(rng.normal(size=(2, 3, 22, 3))).requires_grad_()
    assert torch.autograd.gradcheck(bone_lengths, (joints,), fast_mode=True)
    features = _small_features(rng, frames=3)
    mean, std = released["mean"], released["std"]
    assert torch.autograd.gradcheck(lambda f: normalize(f, mean, std), (features,), fast_mode=True)
    assert torch.autograd.gradcheck(lambda f: denormalize(f, mean, std), (features,), fast_mode=True)
    signal = torch.from_numpy(rng.normal(size=(6, 2))).requires_grad_()
    assert torch.autograd.gradcheck(lambda x: resample(x, 20, 60), (signal,), fast_mode=True)
    assert torch.autograd.gradcheck(lambda x: resample(x, 30, 20), (signal,), fast_mode=True)


def test_padded_batch_gives_the_values_and_gradients_of_the_clips(released, rng):
    clip_a = released["features"][:12].astype(np.float64)
    clip_b = released["features"][40:47].astype(np.float64)
    padded = np.stack([clip_a, np.concatenate([clip_b, rng.normal(size=(5, 263))])])  # garbage padding
    batch = torch.from_numpy(padded).requires_grad_()
    weights = torch.from_numpy(rng.normal(size=(2, 12, 22, 3)))
    joints = hml263_to_joints(batch, lengths=[12, 7])
    (joints * weights).sum().backward()
    np.testing.assert_array_equal(joints[1, 7:].detach().numpy(), 0.0)
    np.testing.assert_array_equal(batch.grad[1, 7:].numpy(), 0.0)
    for index, (clip, n) in enumerate([(clip_a, 12), (clip_b, 7)]):
        alone = torch.from_numpy(clip).requires_grad_()
        alone_joints = hml263_to_joints(alone)
        (alone_joints * weights[index, :n]).sum().backward()
        np.testing.assert_allclose(joints[index, :n].detach().numpy(), alone_joints.detach().numpy(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.grad[index, :n].numpy(), alone.grad.numpy(), rtol=0, atol=1e-12)
    # A boolean mask is the same as lengths; numpy input takes the same arguments.
    mask = torch.arange(12)[None, :] < torch.tensor([[12], [7]])
    np.testing.assert_array_equal(hml263_to_joints(batch, mask=mask).detach().numpy(), joints.detach().numpy())
    np.testing.assert_allclose(hml263_to_joints(padded, lengths=[12, 7]), joints.detach().numpy(), rtol=0, atol=1e-12)


# --- bad input ------------------------------------------------------------------------------


def test_bad_tensors_are_clear_errors():
    with pytest.raises(ParameterError, match="floating-point tensor"):
        hml263_to_joints(torch.zeros(4, 263, dtype=torch.int64))
    with pytest.raises(ParameterError, match=r"shape \(\.\.\., T, 263\)"):
        hml263_to_joints(torch.zeros(4, 262))
    with pytest.raises(ParameterError, match="either lengths or mask"):
        hml263_to_joints(torch.zeros(2, 4, 263), lengths=[4, 4], mask=torch.ones(2, 4, dtype=torch.bool))
    with pytest.raises(ParameterError, match=r"lengths must lie in \[0, 4\]"):
        hml263_to_joints(torch.zeros(2, 4, 263), lengths=[4, 5])
    with pytest.raises(ParameterError, match="mean must have shape"):
        normalize(torch.zeros(3, 263), torch.zeros(262), torch.ones(263))
    with pytest.raises(ParameterError, match="at least 2 frames"):
        foot_contacts(torch.zeros(1, 22, 3))
    with pytest.raises(ParameterError, match=r"need a batch of shape \(B, T, C\)"):
        hml263_to_joints(np.zeros((4, 263)), lengths=[4])
