"""KIT-ML evaluator embeddings through the same bridge (issue 23): 251-dim input, KIT's checkpoint layout.

The checkpoint is random and small (the evaluator reads every layer size from
the state dicts), saved in text-to-motion's ``checkpoints/kit/`` layout; only
the movement encoder's input is KIT's: 251 - 4 = 247 channels.  Expected values
are closed forms (the normalisation and padding of the reference's dataset)
or the same networks run on the same tensors in the reference's batch order.
"""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from motionkit import ParameterError  # noqa: E402
from motionkit.evaluation.t2m import evaluate_embeddings  # noqa: E402
from motionkit.features import joints_to_features  # noqa: E402
from motionkit.skeleton_spec import KIT21, with_target  # noqa: E402
from motionkit.t2m import EVALUATORS, load_public_evaluator  # noqa: E402
from skeleton_motions import kit_motions  # noqa: E402


def _save_checkpoint(root, dataset, feature_dim, rng):
    from motionkit.t2m import networks

    torch.manual_seed(0)
    modules = {"movement_encoder": networks.MovementConvEncoder(feature_dim - 4, 16, 8),
               "text_encoder": networks.TextEncoderBiGRUCo(300, 15, 8, 8),
               "motion_encoder": networks.MotionEncoderBiGRUCo(8, 16, 8)}
    folder = root / dataset / "text_mot_match" / "model"
    folder.mkdir(parents=True)
    torch.save({name: module.state_dict() for name, module in modules.items()}, folder / "finest.tar")
    meta = root / dataset / EVALUATORS[dataset]["meta"] / "meta"
    meta.mkdir(parents=True)
    mean, std = rng.normal(size=feature_dim), rng.uniform(0.5, 2.0, size=feature_dim)
    np.save(meta / "mean.npy", mean)
    np.save(meta / "std.npy", std)
    return mean, std


@pytest.fixture(scope="module")
def kit_features():
    motions = kit_motions()
    spec = with_target(KIT21, motions["kit_turning"])
    return [joints_to_features(motions[name], spec) for name in ("kit_turning", "kit_walking")]


def test_kit_evaluator_takes_251_dim_features_in_the_references_normalisation(tmp_path, kit_features):
    rng = np.random.default_rng(3)
    mean, std = _save_checkpoint(tmp_path, "kit", 251, rng)
    evaluator = load_public_evaluator(tmp_path, "kit")
    assert evaluator.feature_dim == 251
    lengths = np.array([60, 72])
    motions, used = evaluator.prepare_motions(kit_features, lengths)
    assert motions.shape == (2, 196, 247)
    for clip, length, prepared in zip(kit_features, lengths, motions):
        np.testing.assert_allclose(prepared[:length], (clip[:length, :247] - mean[:247]) / std[:247], rtol=1e-6,
                                   atol=1e-6)
        assert not prepared[length:].any()
    embeddings = evaluator.embed_motions(kit_features, lengths)
    # The same networks on the reference's batch: sorted by length, longest first, GRU over length // 4 steps.
    order = np.argsort(-lengths, kind="stable")
    with torch.no_grad():
        movements = evaluator.movement_encoder(torch.from_numpy(motions[order]))
        expected = evaluator.motion_encoder(movements, torch.from_numpy(lengths[order] // 4)).numpy()
    np.testing.assert_allclose(embeddings[order], expected, rtol=1e-5, atol=1e-6)
    # They go through the same metrics as HumanML3D's.
    result = evaluate_embeddings({"text": embeddings, "motion": embeddings, "gt_motion": embeddings},
                                 metrics=["matching_score"])
    assert np.isfinite(result["summary"]["matching_score"])


def test_a_humanml3d_checkpoint_is_not_taken_for_kit(tmp_path):
    rng = np.random.default_rng(4)
    _save_checkpoint(tmp_path, "kit", 263, rng)
    with pytest.raises(ParameterError, match="kit evaluator takes 251-dim features"):
        load_public_evaluator(tmp_path, "kit")
    with pytest.raises(ParameterError, match="Comp_v6_KLD01/meta/mean.npy"):
        load_public_evaluator(tmp_path, "t2m")
    with pytest.raises(ParameterError, match="dataset must be one of"):
        load_public_evaluator(tmp_path, "humanml")
