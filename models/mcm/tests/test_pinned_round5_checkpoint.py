"""Pins of the checkpoint reader's refusals (issue 21's ``checked_payload``) and of the sampling
request checks (issue 25).

Each forged checkpoint starts from a real one written by ``save_checkpoint`` and changes one entry;
the expected message is the reader's documented one-line form, ``{path} is not a valid MCM
checkpoint: {what}``.  Entries at their smallest valid value are accepted.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from motionkit import ParameterError

from mcm import MCM, MCMConfig
from mcm.checkpoint import build_model, load_checkpoint, read_checkpoint, save_checkpoint
from mcm.text import get_text_encoder

TEXT_DIM = 8
CONFIG = dict(name="pinned5", max_frames=12, latent_dim=16, ff_size=32, num_layers=2, num_heads=2,
              text_encoder="hashing", text_latent_dim=8, text_ff_size=16, text_num_layers=1, text_num_heads=2,
              hashing_dim=TEXT_DIM, diffusion_steps=50, beta_start=2e-4, beta_end=0.03, ddim_steps=4)


@pytest.fixture(scope="module")
def payload(tmp_path_factory):
    folder = tmp_path_factory.mktemp("checkpoint")
    model = MCM(MCMConfig(**CONFIG), text_dim=TEXT_DIM, audio_dim=3)
    rng = np.random.default_rng(0)
    path = save_checkpoint(folder / "c.pt", model, stage="control", text_encoder=get_text_encoder("hashing", dim=TEXT_DIM),
                           mean=rng.normal(size=263), std=rng.uniform(0.5, 2.0, size=263),
                           audio_mean=np.zeros(3), audio_std=np.ones(3),
                           training_state={"optimizer": {"state": {}}, "step": 3, "seed": 1, "losses": [0.5, 1]})
    return read_checkpoint(path)


def _forged(tmp_path, payload, **changes):
    path = tmp_path / "forged.pt"
    torch.save({**payload, **changes}, path)
    return path


STATE = {"optimizer": {}, "step": 0, "seed": 0, "losses": []}
REFUSED = [
    (dict(stage="diffusion"), "stage 'diffusion'"),
    (dict(config=[1, 2]), "config is not a dict"),
    (dict(state_dict={"layer": [0.0]}), "state_dict is not a dict of tensors"),
    (dict(state_dict={1: torch.zeros(1)}), "state_dict is not a dict of tensors"),
    (dict(text_dim=0), "text_dim 0"),
    (dict(text_dim=True), "text_dim True"),
    (dict(text_dim=8.0), "text_dim 8.0"),
    (dict(audio_dim=0), "audio_dim 0"),
    (dict(audio_dim="3"), "audio_dim '3'"),
    (dict(text_encoder={"dim": 8}), "text_encoder is not a description with a name"),
    (dict(text_encoder="hashing"), "text_encoder is not a description with a name"),
    (dict(mean=torch.zeros(2, 263)), "mean is not a finite vector"),
    (dict(std=torch.full((263,), float("nan"))), "std is not a finite vector"),
    (dict(mean=[0.0] * 263), "mean is not a finite vector"),
    (dict(audio_mean=[0.0, 0.0, 0.0]), "audio_mean is not a tensor"),
    (dict(audio_std="1 1 1"), "audio_std is not a tensor"),
    (dict(training_state=[]), "training_state is not a dict with an optimizer state"),
    (dict(training_state={**STATE, "optimizer": None}), "training_state is not a dict with an optimizer state"),
    (dict(training_state={**STATE, "step": -1}), "training_state step / seed -1 / 0"),
    (dict(training_state={**STATE, "seed": -2}), "training_state step / seed 0 / -2"),
    (dict(training_state={**STATE, "step": 1.0}), "training_state step / seed 1.0 / 0"),
    (dict(training_state={**STATE, "seed": None}), "training_state step / seed 0 / None"),
    (dict(training_state={**STATE, "losses": (0.5,)}), "training_state losses is not a list of numbers"),
    (dict(training_state={**STATE, "losses": [0.5, "x"]}), "training_state losses is not a list of numbers"),
]


@pytest.mark.parametrize(("changes", "what"), REFUSED)
def test_a_forged_entry_is_named(tmp_path, payload, changes, what):
    path = _forged(tmp_path, payload, **changes)
    with pytest.raises(ParameterError) as error:
        read_checkpoint(path)
    assert str(error.value) == f"{path} is not a valid MCM checkpoint: {what}"


@pytest.mark.parametrize("changes", [
    dict(text_dim=1), dict(audio_dim=1), dict(audio_dim=None), dict(audio_mean=None, audio_std=None),
    dict(training_state=None), dict(training_state=STATE), dict(training_state={**STATE, "losses": [1, 0.5]}),
    dict(training_state={k: v for k, v in STATE.items() if k != "losses"}),
])
def test_the_smallest_valid_entries_are_accepted(tmp_path, payload, changes):
    assert read_checkpoint(_forged(tmp_path, payload, **changes))["stage"] == "control"


def test_torch_load_is_asked_for_tensors_only_on_the_cpu(tmp_path, payload, monkeypatch):
    # torch >= 2.6 defaults to weights_only=True, torch 2.1-2.5 (the declared floor) to False: the
    # reader must ask for it, and for CPU tensors whatever device wrote them.
    calls = []
    real_load = torch.load

    def recording_load(*args, **kwargs):
        calls.append(kwargs)
        return real_load(*args, **kwargs)

    monkeypatch.setattr("mcm.checkpoint.torch.load", recording_load)
    read_checkpoint(_forged(tmp_path, payload))
    assert [(call.get("weights_only"), call.get("map_location")) for call in calls] == [(True, "cpu")]


def test_weights_of_another_config_are_one_bounded_line(payload):
    other = {**payload, "config": {**payload["config"], "latent_dim": 32, "ff_size": 64}}
    with pytest.raises(ValueError) as error:
        build_model(other)
    message = str(error.value)
    prefix = "checkpoint weights do not fit its config ("
    assert message.startswith(prefix + "Error(s) in loading state_dict for MCM: size mismatch for ")
    # torch's multi-line report, whitespace collapsed, cut at 300 characters.
    assert len(message) == len(prefix) + 300 + 1 and message.endswith(")") and "\n" not in message
    assert "  " not in message


def test_the_model_is_moved_to_the_device_asked_for(tmp_path, payload):
    # The meta device stands in for a GPU: a model left on the CPU would say so.
    loaded = load_checkpoint(_forged(tmp_path, payload), device="meta")
    assert {parameter.device.type for parameter in loaded.model.parameters()} == {"meta"}


def test_a_sampling_request_is_checked_at_its_boundaries(monkeypatch):
    from mcm.sample import _check_request

    monkeypatch.setenv("MOTIONKIT_MAX_FRAMES", "50")
    for frames in (1, 50, np.int64(7)):
        _check_request(frames, None, ["a person walks"])
    for frames in (0, 51, True, 2.0):
        with pytest.raises(ValueError) as error:
            _check_request(frames, None, ["a person walks"])
        assert str(error.value) == f"frames must be an integer in [1, 50] (MOTIONKIT_MAX_FRAMES), got {frames!r}"
    for steps in (1, np.int64(3)):
        _check_request(10, steps, ["a person walks"])
    for steps in (0, True, 1.0, -4):
        with pytest.raises(ValueError) as error:
            _check_request(10, steps, ["a person walks"])
        assert str(error.value) == f"steps must be an integer >= 1, got {steps!r}"
    with pytest.raises(ValueError) as error:
        _check_request(10, None, [])
    assert str(error.value) == "no caption to sample"


def test_audio_row_files_need_one_finite_row(tmp_path):
    from mcm.sample import load_audio_rows

    np.save(tmp_path / "one.npy", np.ones((1, 3)))
    assert load_audio_rows(tmp_path / "one.npy").shape == (1, 3)
    nan_rows = np.ones((4, 3))
    nan_rows[2, 1] = np.nan
    for name, rows in (("none", np.ones((0, 3))), ("flat", np.ones(3)), ("nan", nan_rows)):
        np.save(tmp_path / f"{name}.npy", rows)
        with pytest.raises(ValueError) as error:
            load_audio_rows(tmp_path / f"{name}.npy")
        assert str(error.value) == f"{tmp_path / name}.npy: audio rows must be a finite (T, A) array, got shape {rows.shape}"
