"""EMAGE's FGD motion encoder (``VAESKConv``), re-implemented in :mod:`motionkit.speech`, against the reference.

``tests/data/speech/encoder_reference.npz`` holds what the reference module
computed with the random weights of ``tests/speech_random_encoder.py`` (README
there): the features of one clip and the FGD of two sets of three clips.
"""

import builtins
import pickle
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from motionkit import MissingDependencyError, ParameterError  # noqa: E402
from motionkit.metrics import fgd  # noqa: E402
from motionkit.skeleton import SMPLX_PARENTS  # noqa: E402
from motionkit.speech import FGD_FRAME_MULTIPLE, load_fgd_encoder, rotation_6d  # noqa: E402
from motionkit.speech.topology import edge_neighbours, edge_topology, encoder_plan  # noqa: E402
from motionkit.synthetic import smplx_pose_walk  # noqa: E402
from speech_cases import DATA_DIR  # noqa: E402
from speech_random_encoder import is_fixed, load_layout, random_state  # noqa: E402

#: (seed, frames) of the clips of each set, as in the reference run.
FGD_CLIPS = {"pred": [(101, 700), (102, 650), (103, 671)], "gt": [(201, 700), (202, 640), (203, 690)]}


@pytest.fixture(scope="module")
def reference():
    with np.load(DATA_DIR / "encoder_reference.npz") as archive:
        return {key: archive[key] for key in archive.files}


@pytest.fixture(scope="module")
def checkpoint():
    """``AESKConv_240_100.bin``'s layout: ``model_state`` with DataParallel's ``module.`` prefixes, decoder included."""
    from motionkit.speech.networks import SkeletonEncoder

    fixed = {f"encoder.{key}": value.numpy() for key, value in SkeletonEncoder(SMPLX_PARENTS).state_dict().items()}
    state = random_state(load_layout(), fixed)
    return {"model_state": {f"module.{key}": torch.from_numpy(value) for key, value in state.items()}}


@pytest.fixture(scope="module")
def encoder(checkpoint):
    torch.set_num_threads(1)
    return load_fgd_encoder(checkpoint)


def test_graph_of_the_smplx_encoder():
    edges = edge_topology(SMPLX_PARENTS)
    assert len(edges) == 55 and edges[0] == (0, 55) and edges[22] == (15, 22)
    # Left forearm (18 -> 20): the upper arm (18) and the five finger roots (25, 28, ...) share a joint with it;
    # the collar-shoulder edge (16) and the second finger bones (26, 29, ...) are two edges away.
    assert edge_neighbours(edges)[20] == [16, 18, 20, 25, 26, 28, 29, 31, 32, 34, 35, 37, 38]
    plans = encoder_plan(SMPLX_PARENTS)
    assert [(p.num_edges, len(p.groups), p.in_per_edge, p.out_per_edge) for p in plans] == [
        (55, 35, 6, 6), (35, 20, 6, 6), (20, 20, 6, 12), (20, 20, 12, 12)]
    assert all(sorted(sum(p.groups, [])) == list(range(p.num_edges)) for p in plans)  # every edge pooled once


def test_layout_of_the_reference_checkpoint_is_the_encoder_plus_unused_parts(encoder):
    layout = load_layout()
    ours = {f"encoder.{key}": tuple(value.shape) for key, value in encoder.network.state_dict().items()}
    assert {key: shape for key, shape in layout.items() if key.startswith("encoder.")} == ours
    assert {key.split(".")[0] for key in layout} == {"encoder", "decoder", "fc_mu", "fc_logvar"}
    assert encoder.latent_dim == 240


def test_features_equal_the_reference(encoder, reference):
    features = encoder.features(rotation_6d(smplx_pose_walk(101, 700)))
    assert features.shape == (700 // 32 * 32 // 16, 240) == reference["features"].shape
    # Bit-identical on the reference's own 6D input; ours (float64 rotations, then float32) differs by ~3e-7.
    np.testing.assert_allclose(features, reference["features"], rtol=0, atol=1e-5)


def test_fgd_equals_the_reference(encoder, reference):
    sets = {name: np.concatenate([encoder.features(rotation_6d(smplx_pose_walk(seed, frames)))
                                  for seed, frames in clips]) for name, clips in FGD_CLIPS.items()}
    assert (len(sets["pred"]), len(sets["gt"])) == (int(reference["pred_rows"]), int(reference["gt_rows"]))
    value = fgd(sets["pred"], sets["gt"])
    assert abs(value - float(reference["fgd"])) / float(reference["fgd"]) < 1e-6


def test_clips_are_cut_to_a_multiple_of_32_frames_unless_told(encoder):
    rot6d = rotation_6d(smplx_pose_walk(5, 80))
    assert FGD_FRAME_MULTIPLE == 32
    assert encoder.features(rot6d).shape == (4, 240)  # 64 of 80 frames
    longer = encoder.features(rot6d, frame_multiple=16)
    assert longer.shape == (5, 240)  # all 80 frames: the encoder's 16-frame stride only
    # GroupNorm normalises over the whole clip, so the 16 frames more change every row, not only the last.
    assert np.all(np.abs(longer[:4] - encoder.features(rot6d)).max(axis=1) > 1e-4)
    with pytest.raises(ParameterError, match="multiple of 16"):
        encoder.features(rot6d, frame_multiple=24)
    with pytest.raises(ParameterError, match="at least 32 frames"):
        encoder.features(rot6d[:20])


def test_weights_file_is_read_with_weights_only(tmp_path, checkpoint):
    path = tmp_path / "AESKConv_240_100.bin"
    torch.save(checkpoint, path)
    loaded = load_fgd_encoder(path)
    assert loaded.features(np.zeros((32, 330), np.float32)).shape == (2, 240)

    class Payload:  # a pickle that would run code when loaded without weights_only
        def __reduce__(self):
            return (print, ("executed",))

    hostile = tmp_path / "hostile.bin"
    with open(hostile, "wb") as handle:
        pickle.dump({"model_state": Payload()}, handle)
    with pytest.raises(ParameterError, match="not a readable torch weights file"):
        load_fgd_encoder(hostile)
    with pytest.raises(ParameterError, match="cannot read"):
        load_fgd_encoder(tmp_path / "missing.bin")
    with pytest.raises(ParameterError, match="not a regular file"):
        load_fgd_encoder(tmp_path)


def test_mismatched_weights_are_refused(checkpoint):
    state = dict(checkpoint["model_state"])
    with pytest.raises(ParameterError, match="unexpected keys"):
        load_fgd_encoder({**state, "module.classifier.weight": torch.zeros(3)})
    with pytest.raises(ParameterError, match="no encoder"):
        load_fgd_encoder({"model_state": {key: v for key, v in state.items() if "encoder" not in key}})
    mask_key = next(key for key in state if key.endswith(".mask"))
    with pytest.raises(ParameterError, match="differs from the SMPL-X skeleton graph"):
        load_fgd_encoder({**state, mask_key: torch.ones_like(state[mask_key])})
    weight_key = "module.encoder.layers.0.0.residual.0.weight"
    with pytest.raises(ParameterError, match="do not match"):
        load_fgd_encoder({**state, weight_key: torch.zeros(3, 3, 3)})
    with pytest.raises(ParameterError, match="model_state"):
        load_fgd_encoder({"model_state": [1, 2]})


def test_rotation_6d_is_the_first_two_matrix_rows():
    poses = np.zeros((1, 55, 3))
    poses[0, 3] = [0, 0, np.pi / 2]  # 90 degrees about z: rows (0, -1, 0), (1, 0, 0)
    np.testing.assert_allclose(rotation_6d(poses)[0, 18:24], [0, -1, 0, 1, 0, 0], atol=1e-7)
    assert is_fixed("encoder.layers.0.0.common.0.weight") and not is_fixed("encoder.layers.0.0.residual.1.weight")
    with pytest.raises(ParameterError, match="165"):
        rotation_6d(np.zeros((3, 66)))


def test_missing_torch_raises_missing_dependency(monkeypatch):
    real_import = builtins.__import__

    def no_torch(name, *args, **kwargs):
        if name == "torch" or name.startswith("torch."):
            raise ImportError("No module named 'torch'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_torch)
    monkeypatch.delitem(sys.modules, "motionkit.speech.networks", raising=False)
    with pytest.raises(MissingDependencyError, match=r"pip install 'motionkit\[torch\]'"):
        load_fgd_encoder("AESKConv_240_100.bin")
