"""Pinned values of MCM's sampling, long-form windows and checkpoints (issue 25), on a tiny random
model, in about a second.

Expectations: window starts worked out by hand; the guidance formula of ``mcm.sample`` on a
stand-in network with known outputs; ``generate`` against its composition written out here from
the diffusion sampler, the text encoder and the long-form helpers (each pinned elsewhere); the
checkpoint payload against the values saved; the diffusion schedule against a
``GaussianDiffusion`` built directly.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from motionkit import ParameterError

from mcm import MCM, MCMConfig
from mcm.checkpoint import FORMAT, build_model, load_checkpoint, read_checkpoint, save_checkpoint
from mcm.diffusion import GaussianDiffusion
from mcm.longform import WindowPlan, inpaint_overlaps, plan_windows, stitch, window_rows
from mcm.sample import generate, guided_model_fn, load_audio_rows
from mcm.text import get_text_encoder

TEXT_DIM = 8
AUDIO_DIM = 3
CONFIG = dict(name="pinned4", max_frames=12, latent_dim=16, ff_size=32, num_layers=2, num_heads=2,
              text_encoder="hashing", text_latent_dim=8, text_ff_size=16, text_num_layers=1, text_num_heads=2,
              hashing_dim=TEXT_DIM, diffusion_steps=50, beta_start=2e-4, beta_end=0.03, ddim_steps=4)
CAPTIONS = ["a person walks", "a person jumps"]


def _randomise(model: MCM, seed: int) -> MCM:
    """Small random weights everywhere (the zero bridges too), so every branch acts and stays O(1)."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for parameter in model.parameters():
            parameter.copy_(torch.randn(parameter.shape, generator=generator) * 0.1)
    return model.eval()


def _config(**changes) -> MCMConfig:
    return MCMConfig(**{**CONFIG, **changes})


def _saved(tmp_path, *, audio: bool = False, stage: str = "text", **config_changes):
    model = _randomise(MCM(_config(**config_changes), text_dim=TEXT_DIM, audio_dim=AUDIO_DIM if audio else None), 3)
    rng = np.random.default_rng(0)
    mean, std = rng.normal(size=263), rng.uniform(0.5, 2.0, size=263)
    extra = dict(audio_mean=rng.normal(size=AUDIO_DIM), audio_std=rng.uniform(0.5, 2.0, size=AUDIO_DIM)) if audio else {}
    path = save_checkpoint(tmp_path / f"{stage}.pt", model, stage=stage, text_encoder=get_text_encoder("hashing", dim=TEXT_DIM),
                           mean=mean, std=std, data_dir=tmp_path / "data", step=7, losses=[np.float32(0.5), 0.25],
                           **extra)
    return path, model, mean, std, extra


# -- long-form windows ---------------------------------------------------------------------------

@pytest.mark.parametrize(("frames", "window", "overlap", "starts"), [
    (30, 12, 4, (0, 8, 16, 18)),    # hop 8: ceil(26 / 8) = 4 windows, the last moved back to 30 - 12
    (28, 12, 4, (0, 8, 16)),        # ceil(24 / 8) = 3: the last one already ends at 28
    (24, 12, 0, (0, 12)),
    (13, 12, 11, (0, 1)),
    (12, 12, 6, (0,)),
])
def test_window_starts(frames, window, overlap, starts):
    plan = plan_windows(float(frames), float(window), float(overlap))
    assert plan == WindowPlan(frames, window, starts) and plan.count == len(starts)
    assert all(type(value) is int for value in (plan.frames, plan.window, *plan.starts))


def test_a_short_motion_is_one_window_of_its_own_length_and_bad_plans_are_refused():
    assert plan_windows(5, 12, 6) == WindowPlan(5, 5, (0,))
    assert plan_windows(1, 12, 6) == WindowPlan(1, 1, (0,))  # one frame, one window
    assert plan_windows(4, 1, 0) == WindowPlan(4, 1, (0, 1, 2, 3))  # one-frame windows
    assert plan_windows(30, 12, 4).overlap_before(3) == 10 and plan_windows(30, 12, 4).overlap_before(1) == 4
    for args, message in [((0, 12, 4), "frames and window must be >= 1, got frames=0, window=12"),
                          ((30, 0, 0), "frames and window must be >= 1, got frames=30, window=0"),
                          ((30, 12, -1), r"overlap must be in \[0, window=12\), got -1"),
                          ((30, 12, 12), r"overlap must be in \[0, window=12\), got 12")]:
        with pytest.raises(ValueError, match=f"^{message}$"):
            plan_windows(*args)


def test_copy_inpainting_chains_through_three_windows_and_stitch_lays_them_out():
    plan = plan_windows(30, 12, 4)  # starts 0, 8, 16, 18
    x = torch.arange(2 * 4 * 12 * 2, dtype=torch.float64).reshape(8, 12, 2)
    y = inpaint_overlaps(x, plan, batch=2).reshape(2, 4, 12, 2)
    original = x.reshape(2, 4, 12, 2)
    torch.testing.assert_close(y[:, 0], original[:, 0], rtol=0, atol=0)
    torch.testing.assert_close(y[:, 1, :4], original[:, 0, 8:], rtol=0, atol=0)
    torch.testing.assert_close(y[:, 2, :4], original[:, 1, 8:], rtol=0, atol=0)
    # The last window shares 10 frames with the third: 2 of them came from the second window's tail.
    torch.testing.assert_close(y[:, 3, :10], torch.cat([original[:, 1, 10:], original[:, 2, 4:]], dim=1),
                               rtol=0, atol=0)
    torch.testing.assert_close(y[:, 3, 10:], original[:, 3, 10:], rtol=0, atol=0)
    # Stitching windows that disagree: each later window overwrites the frames it shares.
    laid = stitch(x, plan, batch=2)
    assert laid.shape == (2, 30, 2) and laid.dtype == torch.float64
    expected = torch.cat([original[:, 0, :8], original[:, 1, :8], original[:, 2, :2], original[:, 3]], dim=1)
    torch.testing.assert_close(laid, expected, rtol=0, atol=0)
    single = plan_windows(10, 12, 4)
    assert inpaint_overlaps(x[:2, :10], single, batch=2) is not None
    torch.testing.assert_close(inpaint_overlaps(x[:2, :10], single, batch=2), x[:2, :10], rtol=0, atol=0)


def test_linear_inpainting_of_4d_windows():
    plan = plan_windows(20, 12, 4)  # starts 0, 8
    x = torch.randn(2, 12, 2, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    y = inpaint_overlaps(x, plan, batch=1, blend="linear")
    assert y.dtype == torch.float64
    for k in range(4):
        weight = 1.0 - (k + 1) / 5.0  # in float64, as x
        torch.testing.assert_close(y[1, k], weight * x[0, 8 + k] + (1 - weight) * x[1, k], rtol=0, atol=1e-15)
    torch.testing.assert_close(y[0], x[0], rtol=0, atol=0)
    torch.testing.assert_close(y[1, 4:], x[1, 4:], rtol=0, atol=0)
    with pytest.raises(ValueError, match=r"^blend must be one of \('copy', 'linear'\), got 'cubic'$"):
        inpaint_overlaps(x, plan, batch=1, blend="cubic")


def test_window_rows_are_the_frames_of_each_window():
    rows = np.arange(30 * 2).reshape(30, 2)
    windows = window_rows(rows, plan_windows(30, 12, 4))
    np.testing.assert_array_equal(windows, np.stack([rows[0:12], rows[8:20], rows[16:28], rows[18:30]]))


# -- guidance ------------------------------------------------------------------------------------

class _StandIn:
    """A network whose x0 prediction is a constant per conditioning: text, null text, +audio."""

    values = {("text", False): 2.0, ("text", True): 7.0, ("null", False): -1.0}

    def __init__(self):
        self.calls = []

    def __call__(self, x_t, t, text, *, valid, audio=None):
        assert valid is _VALID and t is _T  # every evaluation sees the caller's mask and steps
        self.calls.append((text, audio is not None))
        return torch.full_like(x_t, self.values[(text, audio is not None)])


_VALID, _T = torch.ones(2, 3, dtype=torch.bool), torch.zeros(2)


@pytest.mark.parametrize(("s_text", "s_audio", "audio", "expected", "calls"), [
    (1.0, 1.0, False, 2.0, 1),
    (1.0, 1.0, True, 7.0, 1),
    (3.0, 1.0, False, -1.0 + 3.0 * (2.0 + 1.0), 2),                   # null + s_t (text - null)
    (1.0, 2.5, True, 2.0 + 2.5 * (7.0 - 2.0), 2),                     # text + s_a (full - text)
    (3.0, 2.5, True, -1.0 + 3.0 * (2.0 + 1.0) + 2.5 * (7.0 - 2.0), 3),
    (0.5, 1.0, True, -1.0 + 0.5 * 3.0 + 1.0 * 5.0, 3),
])
def test_guided_prediction_is_the_formula_with_one_evaluation_per_active_term(s_text, s_audio, audio, expected, calls):
    network = _StandIn()
    fn = guided_model_fn(network, "text", valid=_VALID, null_text="null", audio=torch.zeros(1) if audio else None,
                         guidance_text=s_text, guidance_audio=s_audio)
    out = fn(torch.zeros(2, 3), _T)
    torch.testing.assert_close(out, torch.full((2, 3), expected))
    assert len(network.calls) == calls


def test_guidance_is_off_by_default():
    network = _StandIn()
    out = guided_model_fn(network, "text", valid=_VALID, audio=torch.zeros(1))(torch.zeros(2, 3), _T)
    torch.testing.assert_close(out, torch.full((2, 3), 7.0))
    assert len(network.calls) == 1


def test_text_guidance_without_the_null_memory_is_refused():
    with pytest.raises(ValueError, match="^text guidance needs the null-caption memory$"):
        guided_model_fn(_StandIn(), "text", valid=_VALID, guidance_text=2.0)
    guided_model_fn(_StandIn(), "text", valid=_VALID, guidance_audio=2.0)  # audio guidance alone needs no null text


# -- generate ------------------------------------------------------------------------------------

def _by_hand(loaded, captions, *, frames, window, overlap, sampler, steps, eta, seed, guidance_text=1.0,
             audio_rows=None, blend="copy"):
    """generate() written out from its parts: text memory, sampler, in-painting, stitching, de-normalising."""
    model, diffusion = loaded.model, loaded.diffusion
    plan = plan_windows(frames, window, overlap)
    windows = [c for c in captions for _ in range(plan.count)]
    text = model.encode_text(loaded.text_encoder(windows))
    valid = torch.ones(len(windows), plan.window, dtype=torch.bool)
    audio = None
    if audio_rows is not None:
        meta = loaded.meta
        rows = (audio_rows[:frames] - meta["audio_mean"].numpy()) / meta["audio_std"].numpy()
        audio = torch.from_numpy(np.stack([rows[s:s + plan.window] for s in plan.starts]).astype(np.float32))
        audio = audio.repeat(len(captions), 1, 1)
    null = model.encode_text(loaded.text_encoder(windows), keep=torch.zeros(len(windows), dtype=torch.bool))

    def network(x, t):
        full = model(x, t, text, valid=valid, audio=audio)
        if guidance_text == 1.0:
            return full
        return full + (guidance_text - 1.0) * (full - model(x, t, null, valid=valid))

    constrain = None if plan.count == 1 else (lambda x: inpaint_overlaps(x, plan, len(captions), blend))
    generator = torch.Generator().manual_seed(seed)
    shape = (len(windows), plan.window, 263)
    with torch.no_grad():
        if sampler == "ddpm":
            x = diffusion.ddpm_sample(network, shape, generator=generator, constrain=constrain)
        else:
            x = diffusion.ddim_sample(network, shape, num_inference_steps=steps, eta=eta, generator=generator,
                                      constrain=constrain)
    x = stitch(x, plan, len(captions)).numpy()
    return x, x * loaded.meta["std"].numpy() + loaded.meta["mean"].numpy()


@pytest.fixture(scope="module")
def text_model(tmp_path_factory):
    path, *_ = _saved(tmp_path_factory.mktemp("text"))
    return load_checkpoint(path)


@pytest.fixture(scope="module")
def control_model(tmp_path_factory):
    path, *_ = _saved(tmp_path_factory.mktemp("control"), audio=True, stage="control")
    return load_checkpoint(path)


def test_one_window_ddim_sample_is_its_composition(text_model):
    out = generate(text_model, CAPTIONS, frames=10, seed=3)  # the config's sampler and steps: DDIM, 4
    normalized, raw = _by_hand(text_model, CAPTIONS, frames=10, window=12, overlap=6, sampler="ddim", steps=4,
                               eta=0.0, seed=3)
    assert out.dtype == np.float32 and out.shape == (2, 10, 263)
    np.testing.assert_allclose(out, raw, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(generate(text_model, CAPTIONS, frames=10, seed=3, normalized=True), normalized,
                               rtol=1e-5, atol=1e-5)


def test_long_ddpm_sample_with_text_guidance_is_its_composition(text_model):
    out = generate(text_model, CAPTIONS[:1], frames=20, sampler="ddpm", window=8, overlap=3, guidance_text=2.0,
                   seed=5, blend="linear")
    _, raw = _by_hand(text_model, CAPTIONS[:1], frames=20, window=8, overlap=3, sampler="ddpm", steps=None, eta=0.0,
                      seed=5, guidance_text=2.0, blend="linear")
    np.testing.assert_allclose(out, raw, rtol=1e-4, atol=1e-4)


def test_stochastic_ddim_with_more_steps_and_the_default_overlap(text_model):
    out = generate(text_model, CAPTIONS, frames=16, steps=6, eta=0.7, seed=9)
    _, raw = _by_hand(text_model, CAPTIONS, frames=16, window=12, overlap=6, sampler="ddim", steps=6, eta=0.7, seed=9)
    np.testing.assert_allclose(out, raw, rtol=1e-4, atol=1e-4)


def test_audio_rows_are_normalised_with_the_checkpoints_statistics(control_model):
    rows = np.random.default_rng(2).normal(size=(25, AUDIO_DIM)) * 3.0 + 1.0
    out = generate(control_model, CAPTIONS, frames=18, audio_rows=rows, seed=4, window=10, overlap=4)
    _, raw = _by_hand(control_model, CAPTIONS, frames=18, window=10, overlap=4, sampler="ddim", steps=4, eta=0.0,
                      seed=4, audio_rows=rows)
    np.testing.assert_allclose(out, raw, rtol=1e-4, atol=1e-4)


def test_generate_refuses_what_it_cannot_sample(text_model, control_model):
    rows = np.zeros((20, AUDIO_DIM))
    cases = [
        (text_model, dict(frames=10, window=13), r"^window must be in \[1, 12\], got 13$"),
        (text_model, dict(frames=10, window=0), r"^window must be in \[1, 12\], got 0$"),
        (text_model, dict(frames=10, blend="cubic"), r"^blend must be one of \('copy', 'linear'\), got 'cubic'$"),
        (text_model, dict(frames=0), r"^frames must be an integer in \[1, 360000\] \(MOTIONKIT_MAX_FRAMES\), got 0$"),
        (text_model, dict(frames=10, sampler="euler"), "^sampler must be 'ddpm' or 'ddim', got 'euler'$"),
        (text_model, dict(frames=10, audio_rows=rows),
         r"^this checkpoint has no control branch \(text stage\): it cannot take audio$"),
        (control_model, dict(frames=10, audio_rows=np.zeros((20, 2))),
         r"^audio rows must have shape \(T, 3\), got \(20, 2\)$"),
        (control_model, dict(frames=10, audio_rows=np.zeros(20)), r"^audio rows must have shape \(T, 3\), got \(20,\)$"),
        (control_model, dict(frames=21, audio_rows=rows),
         r"^21 frames asked but the audio has only 20 rows \(20 per second\)$"),
    ]
    for loaded, options, message in cases:
        with pytest.raises(ValueError, match=message):
            generate(loaded, CAPTIONS, **options)
    # Exactly as many rows as frames is enough.
    assert generate(control_model, CAPTIONS[:1], frames=20, audio_rows=rows, window=12, overlap=6).shape == (1, 20, 263)


def test_audio_rows_are_cast_to_float32_before_normalising(control_model):
    from mcm.sample import _normalized_audio

    rows = np.random.default_rng(3).normal(size=(9, AUDIO_DIM)) * 7.0 + 0.1  # float64 rows
    out = _normalized_audio(control_model, rows, 8)
    mean, std = control_model.meta["audio_mean"].numpy(), control_model.meta["audio_std"].numpy()
    assert out.dtype == torch.float32
    np.testing.assert_array_equal(out.numpy(), (rows[:8].astype(np.float32) - mean) / std)


def test_audio_rows_from_npy_and_wav(tmp_path):
    rows = np.arange(12, dtype=np.float64).reshape(4, 3)
    np.save(tmp_path / "rows.npy", rows)
    loaded = load_audio_rows(tmp_path / "rows.npy")
    assert loaded.dtype == np.float32
    np.testing.assert_array_equal(loaded, rows.astype(np.float32))
    with open(tmp_path / "ROWS.NPY", "wb") as handle:
        np.save(handle, rows)
    assert load_audio_rows(tmp_path / "ROWS.NPY").dtype == np.float32
    np.save(tmp_path / "object.npy", np.array([{"not": "rows"}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match=r"object\.npy: holds dtype '\|O'; expected a numeric array"):
        load_audio_rows(tmp_path / "object.npy")  # never unpickled
    from motionkit.audio import audio_features
    from motionkit.synthetic import click_track, write_wav

    write_wav(tmp_path / "music.wav", click_track(2.0, bpm=120.0, sample_rate=16000), 16000)
    for fps, rows in ((20.0, load_audio_rows(tmp_path / "music.wav")), (30.0, load_audio_rows(tmp_path / "music.wav", fps=30))):
        assert rows.dtype == np.float32
        np.testing.assert_array_equal(rows, audio_features(tmp_path / "music.wav", fps=fps).astype(np.float32))


# -- checkpoints ---------------------------------------------------------------------------------

def test_checkpoint_payload_holds_what_was_saved(tmp_path):
    path, model, mean, std, extra = _saved(tmp_path, audio=True, stage="control")
    assert sorted(os.listdir(tmp_path)) == ["control.pt"]  # no temporary left
    payload = read_checkpoint(path)
    assert payload["format"] == FORMAT == "mcm-checkpoint/1" and payload["stage"] == "control"
    assert payload["config"] == _config().to_dict() and payload["text_encoder"] == {"name": "hashing", "dim": 8}
    assert (payload["text_dim"], payload["audio_dim"], payload["step"]) == (8, 3, 7)
    assert payload["losses"] == [0.5, 0.25] and all(type(v) is float for v in payload["losses"])
    assert payload["data_dir"] == str(tmp_path / "data") and payload["training_state"] is None
    for key, value in (("mean", mean), ("std", std), ("audio_mean", extra["audio_mean"]),
                       ("audio_std", extra["audio_std"])):
        assert payload[key].dtype == torch.float32
        np.testing.assert_array_equal(payload[key].numpy(), value.astype(np.float32))
    import motionkit
    import mcm

    assert (payload["motionkit_version"], payload["mcm_version"]) == (motionkit.__version__, mcm.__version__)
    assert payload["torch_version"] == str(torch.__version__)
    for key, value in model.state_dict().items():
        torch.testing.assert_close(payload["state_dict"][key], value, rtol=0, atol=0)
    text_only = read_checkpoint(_saved(tmp_path / "t")[0])
    assert text_only["audio_mean"] is None and text_only["audio_dim"] is None


def test_a_failed_save_keeps_the_previous_file_and_leaves_no_temporary(tmp_path):
    path, model, mean, std, _ = _saved(tmp_path)
    before = path.read_bytes()
    with pytest.raises(Exception):
        save_checkpoint(path, model, stage="text", text_encoder=get_text_encoder("hashing", dim=TEXT_DIM), mean=mean,
                        std=std, training_state={"not a tensor": lambda: None})
    assert path.read_bytes() == before and sorted(os.listdir(tmp_path)) == ["text.pt"]
    # Into a folder that does not exist yet.
    assert save_checkpoint(tmp_path / "new" / "deep" / "m.pt", model, stage="text",
                           text_encoder=get_text_encoder("hashing", dim=TEXT_DIM), mean=mean, std=std).is_file()


def test_read_checkpoint_refuses_other_files(tmp_path):
    with pytest.raises(FileNotFoundError, match=f"^checkpoint {tmp_path / 'none.pt'} not found$"):
        read_checkpoint(tmp_path / "none.pt")
    with pytest.raises(ParameterError, match=r"not a regular file \(a folder\); refused$"):
        read_checkpoint(tmp_path)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a torch archive")
    with pytest.raises(ParameterError, match=r"garbage.pt is not a readable MCM checkpoint \(\w+\)$"):
        read_checkpoint(garbage)
    for name, payload in (("other.pt", {"format": "other/1"}), ("list.pt", [FORMAT])):
        torch.save(payload, tmp_path / name)
        with pytest.raises(ParameterError, match=f"{name} is not an MCM checkpoint \\(expected format 'mcm-checkpoint/1'\\)$"):
            read_checkpoint(tmp_path / name)


def test_build_model_checks_the_weights(tmp_path):
    path, model, *_ = _saved(tmp_path, audio=True, stage="control")
    payload = read_checkpoint(path)
    rebuilt = build_model(payload)
    assert rebuilt.audio_dim == 3 and rebuilt.text_dim == 8
    for key, value in model.state_dict().items():
        torch.testing.assert_close(rebuilt.state_dict()[key], value, rtol=0, atol=0)
    with pytest.raises(ValueError, match=r"^checkpoint does not match the model: missing \[\], unexpected \['control_"):
        build_model(payload, with_control=False)  # its control weights have no place in a text model
    text_payload = read_checkpoint(_saved(tmp_path / "t")[0])
    widened = {**text_payload, "audio_dim": 3}
    assert build_model(widened).audio_dim == 3 and build_model(widened, with_control=True).audio_dim == 3
    main_only = build_model(widened, with_control=False)
    assert main_only.audio_dim is None and not any(k.startswith("control_") for k in main_only.state_dict())
    # A control checkpoint without its control weights, a foreign key, a missing main weight.
    stripped = {**payload, "state_dict": {k: v for k, v in payload["state_dict"].items()
                                          if not k.startswith(("control_encoder.", "control_branch.", "zero_proj"))}}
    with pytest.raises(ValueError, match=r"^control checkpoint lacks control weights: \["):
        build_model(stripped)
    assert build_model({**stripped, "stage": "text"}).audio_dim == 3  # a text stage may lack them
    foreign = {**payload, "state_dict": {**payload["state_dict"], "extra.weight": torch.zeros(1)}}
    with pytest.raises(ValueError, match=r"^checkpoint does not match the model: missing \[\], unexpected \['extra.weight'\]$"):
        build_model(foreign)
    first = next(iter(payload["state_dict"]))
    partial = {**payload, "state_dict": {k: v for k, v in payload["state_dict"].items() if k != first}}
    with pytest.raises(ValueError, match=rf"^checkpoint does not match the model: missing \['{first}'\], unexpected \[\]$"):
        build_model(partial)


def test_load_checkpoint_rebuilds_the_schedule_the_encoder_and_the_meta(tmp_path, text_model):
    reference = GaussianDiffusion(50, beta_start=2e-4, beta_end=0.03)
    assert text_model.diffusion.num_steps == 50
    torch.testing.assert_close(text_model.diffusion.betas, reference.betas, rtol=0, atol=0)
    assert text_model.text_encoder.dim == 8 and text_model.text_encoder.describe() == {"name": "hashing", "dim": 8}
    assert "state_dict" not in text_model.meta and text_model.meta["step"] == 7
    assert text_model.config == _config() and not text_model.model.training
    path, *_ = _saved(tmp_path)
    with pytest.raises(ValueError, match="^text encoder width 5 differs from the checkpoint's 8$"):
        load_checkpoint(path, text_encoder=get_text_encoder("hashing", dim=5))
    with pytest.raises(ValueError, match="^text encoder width 6 differs from the checkpoint's 8$"):
        load_checkpoint(path, dim=6)  # an encoder option overrides the recorded one
    mine = get_text_encoder("hashing", dim=8)
    assert load_checkpoint(path, text_encoder=mine).text_encoder is mine


class _Exploit:
    def __init__(self, target):
        self.target = target

    def __reduce__(self):
        from pathlib import Path

        return (Path.touch, (Path(self.target),))


def test_a_checkpoint_that_would_run_code_is_refused_unread(tmp_path):
    sentinel = tmp_path / "pwned"
    torch.save({"format": FORMAT, "payload": _Exploit(sentinel)}, tmp_path / "evil.pt")
    with pytest.raises(ParameterError) as error:
        read_checkpoint(tmp_path / "evil.pt")
    assert str(error.value) == f"{tmp_path / 'evil.pt'} is not a readable MCM checkpoint (UnpicklingError)"
    assert not sentinel.exists()


def test_checkpoint_defaults_and_the_control_message(tmp_path):
    model = _randomise(MCM(_config(), text_dim=TEXT_DIM, audio_dim=AUDIO_DIM), 1)
    path = save_checkpoint(tmp_path / "c.pt", model, stage="control", text_encoder=get_text_encoder("hashing", dim=8),
                           mean=np.zeros(263), std=np.ones(263))
    # The atomic writer leaves the checkpoint and nothing else (its temporary was renamed).
    assert sorted(os.listdir(tmp_path)) == ["c.pt"]
    payload = read_checkpoint(path)
    assert payload["step"] == 0 and payload["losses"] == [] and payload["data_dir"] is None
    control = [key for key in model.state_dict() if key.startswith(("control_encoder.", "control_branch.",
                                                                    "zero_proj_layers."))]
    stripped = {**payload, "state_dict": {k: v for k, v in payload["state_dict"].items() if k not in control}}
    with pytest.raises(ValueError) as error:
        build_model(stripped)
    assert str(error.value) == f"control checkpoint lacks control weights: {control[:5]}..."
