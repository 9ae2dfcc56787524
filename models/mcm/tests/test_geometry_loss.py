"""The optional MDM geometric losses: off by default, right on known cases, falling in training."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import mcm
from mcm.geometry_loss import GeometryLoss
from mcm.synthetic import make_folder
from motionkit.data import ConvertedFolder, denormalize
from motionkit.features import hml263_to_joints

CONFIG = dict(
    text_encoder="hashing", hashing_dim=32, max_frames=40, min_frames=24,
    latent_dim=64, ff_size=128, num_layers=2, num_heads=4,
    text_latent_dim=32, text_ff_size=64, text_num_layers=1, text_num_heads=4,
    batch_size_text=16, batch_size_control=16, lr=1e-3, feat_bias=1.0,
)
WEIGHTS = dict(geometry_position_weight=1.0, geometry_velocity_weight=1.0, geometry_foot_weight=1.0)



@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return make_folder(tmp_path_factory.mktemp("geometry") / "synthetic", n_clips=8, n_frames=60, seed=0)


def test_off_in_every_preset(data_dir):
    for name in mcm.config.preset_names():
        config = mcm.load_config(name)
        assert (config.geometry_position_weight, config.geometry_velocity_weight, config.geometry_foot_weight) == (0, 0, 0)
    trainer = mcm.make_trainer(data_dir, stage="text", config=mcm.load_config("tiny").replace(**CONFIG), seed=0)
    assert trainer.geometry is None


def test_terms_on_known_cases(data_dir):
    folder = ConvertedFolder(data_dir)
    mean, std = folder.mean, folder.std
    ids = folder.split_ids("train")[:2]
    clips = [folder.load_features(i)[:30] for i in ids]
    target_raw = np.stack(clips).astype(np.float64)
    target = torch.from_numpy((target_raw - mean) / std)
    valid = torch.ones(2, 30, dtype=torch.bool)
    valid[1, 20:] = False
    loss = GeometryLoss(mean, std, position_weight=1.0, velocity_weight=1.0, foot_weight=1.0)
    exact = loss.terms(target, target, valid)
    # Position and velocity compare with the target; the foot term penalises any
    # foot speed on contact frames (the target's own speed there is under the threshold).
    assert float(exact["position"]) == 0.0 and float(exact["velocity"]) == 0.0
    assert 0.0 < float(exact["foot"]) < 0.002 / 3
    # Root height 3 cm off on every frame: only the root joint moves (the RIC
    # heights are absolute), one of 66 values per frame; velocities are exact.
    shifted = target_raw.copy()
    shifted[..., 3] += 0.03
    terms = loss.terms(torch.from_numpy((shifted - mean) / std), target, valid)
    assert float(terms["position"]) == pytest.approx(0.03**2 / 66, rel=1e-6)
    assert float(terms["velocity"]) == pytest.approx(0.0, abs=1e-20)
    # Foot term against a numpy computation on the valid frames.
    noisy = target_raw + np.random.default_rng(0).normal(scale=0.05, size=target_raw.shape)
    terms = loss.terms(torch.from_numpy((noisy - mean) / std), target, valid)
    pred_joints = hml263_to_joints(noisy)
    true_joints = hml263_to_joints(target_raw)
    feet = [7, 10, 8, 11]
    squares, count = 0.0, 0
    for b, n in enumerate([30, 20]):
        true_step = np.diff(true_joints[b, :n][:, feet], axis=0)
        contact = (true_step**2).sum(-1) < 0.002
        squares += ((np.diff(pred_joints[b, :n][:, feet], axis=0) ** 2).sum(-1) * contact).sum()
        count += (n - 1) * 4 * 3
        assert 0 < contact.mean() < 1
    assert float(terms["foot"]) == pytest.approx(squares / count, rel=1e-9)
    position = sum(((pred_joints[b, :n] - true_joints[b, :n]) ** 2).sum() for b, n in enumerate([30, 20])) / (50 * 66)
    assert float(terms["position"]) == pytest.approx(position, rel=1e-9)


def _train(data_dir, weights, steps):
    """Fixed-set geometric terms before and after ``steps`` text-stage steps (terms recorded even at weight 0)."""
    config = mcm.load_config("tiny").replace(name="geometry", **CONFIG, **weights)
    trainer = mcm.make_trainer(data_dir, stage="text", config=config, seed=0)
    if trainer.geometry is None:  # the baseline: same terms, no gradient from them
        trainer.geometry = GeometryLoss(trainer.windows.mean, trainer.windows.std,
                                        position_weight=0.0, velocity_weight=0.0, foot_weight=0.0)
    eval_set = trainer.make_eval_set(16, seed=7)
    trainer.eval_loss(eval_set)
    start = dict(trainer.geometry_terms)
    for _ in range(steps):
        trainer.step()
    assert np.all(np.isfinite(trainer.losses))
    trainer.eval_loss(eval_set)
    return start, dict(trainer.geometry_terms), trainer.losses


@pytest.mark.slow
def test_terms_fall_in_training(data_dir):
    # Velocities and foot speeds are m/frame, so they need large weights to matter
    # next to the x0 MSE of normalised features.
    weights = dict(geometry_position_weight=100.0, geometry_velocity_weight=1000.0, geometry_foot_weight=1000.0)
    start, end, losses = _train(data_dir, weights, steps=40)
    _, baseline, _ = _train(data_dir, {}, steps=40)
    assert np.mean(losses[-10:]) < 0.7 * np.mean(losses[:5])
    assert end["position"] < 0.5 * start["position"]
    # An untrained model predicts the mean pose, whose velocity and foot errors
    # are already small; what the loss must show is that it lowers them.
    for name in ("position", "velocity", "foot"):
        assert end[name] < 0.9 * baseline[name], (name, end[name], baseline[name])
