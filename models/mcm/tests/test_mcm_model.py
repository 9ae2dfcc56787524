"""MWNet and the control branch: the structural claims of the MCM paper, value-checked."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from torch import nn

from mcm import MCM, HashingTextEncoder, MCMConfig, load_config
from mcm.layers import FFN, ChannelWiseSelfAttention, FiLM, MWNetLayer

TEXT_DIM = 16
AUDIO_DIM = 6


def small_config(**changes) -> MCMConfig:
    base = dict(
        name="test", max_frames=24, latent_dim=32, ff_size=48, num_layers=2, num_heads=4,
        text_encoder="hashing", text_latent_dim=16, text_ff_size=32, text_num_layers=1, text_num_heads=2,
        hashing_dim=TEXT_DIM, feat_bias=1.0,
    )
    base.update(changes)
    return MCMConfig(**base)


def perturb(module: nn.Module, seed: int, *, skip=()) -> None:
    """Give every parameter random values (as training would), except names starting with ``skip``."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, parameter in module.named_parameters():
            if not name.startswith(tuple(skip)):
                parameter.copy_(0.3 * torch.randn(parameter.shape, generator=generator))


def inputs(model: MCM, *, batch=3, frames=20, seed=0, captions=None):
    generator = torch.Generator().manual_seed(seed)
    x_t = torch.randn(batch, frames, 263, generator=generator)
    timesteps = torch.tensor([5, 500, 999][:batch])
    captions = captions or ["a person walks", "someone jumps high", "dance"][:batch]
    text = model.encode_text(HashingTextEncoder(TEXT_DIM)(captions))
    audio = torch.randn(batch, frames, AUDIO_DIM, generator=generator)
    return x_t, timesteps, text, audio


def test_paper_sizes_match_the_published_parameter_counts():
    # Layer shapes of fluide1022/MCM (reference notes, section 3.4).
    config = load_config("paper")
    assert (config.num_layers, config.latent_dim, config.num_heads, config.max_frames) == (8, 512, 8, 196)
    layer = MWNetLayer(512, 256, 8, 1024, 0.0, 2048)
    count = lambda module: sum(p.numel() for p in module.parameters())  # noqa: E731
    assert count(layer) == 16_014_848
    assert count(layer.ffn_1.proj_out) == 2_361_856
    assert count(layer.sa_block) == count(layer.cwa_block) == 3_150_848
    assert count(layer.ca_block) == 2_889_216
    assert count(layer.ffn_1) == 3_411_968


def test_film_and_output_projections_start_at_zero():
    torch.manual_seed(0)
    model = MCM(small_config(), text_dim=TEXT_DIM, audio_dim=AUDIO_DIM)
    films = [m for m in model.modules() if isinstance(m, FiLM)]
    ffns = [m for m in model.modules() if isinstance(m, FFN)]
    assert len(films) == 2 * 2 * 5 and len(ffns) == 2 * 2 * 2
    zero_layers = (
        [film.out_layers[-1] for film in films]
        + [ffn.linear2 for ffn in ffns]
        + [model.out, model.control_encoder.sound_proj[-1]]
        + list(model.zero_proj_layers)
    )
    for layer in zero_layers:
        assert not layer.weight.any() and not layer.bias.any()
    # The rest is not zero: the zero chain is deliberate, not a blanket init.
    assert model.joint_embed.weight.abs().sum() > 0 and films[0].emb_layers[1].weight.abs().sum() > 0
    x_t, timesteps, text, audio = inputs(model)
    assert not model(x_t, timesteps, text, audio=audio).any()


def test_zero_bridges_make_the_dual_branch_output_equal_the_main_branch():
    torch.manual_seed(1)
    model = MCM(small_config(), text_dim=TEXT_DIM, audio_dim=AUDIO_DIM)
    perturb(model, 2, skip=("zero_proj_layers",))  # a trained-looking model, fresh bridges
    x_t, timesteps, text, _ = inputs(model)
    with torch.no_grad():
        main_only = model(x_t, timesteps, text)
        assert main_only.abs().mean() > 0.1
        for seed, scale in ((3, 1.0), (4, 1e3), (5, 0.0)):
            audio = scale * torch.randn(3, 20, AUDIO_DIM, generator=torch.Generator().manual_seed(seed))
            assert torch.equal(model(x_t, timesteps, text, audio=audio), main_only)
        # Once a bridge is not zero, audio does change the output.
        model.zero_proj_layers[1].weight.add_(0.1)
        assert not torch.equal(model(x_t, timesteps, text, audio=audio), main_only)
        # ...except for rows whose audio is dropped.
        keep = torch.tensor([True, False, True])
        mixed = model(x_t, timesteps, text, audio=audio, audio_keep=keep)
        assert torch.equal(mixed[1], main_only[1]) and not torch.equal(mixed[0], main_only[0])


def test_control_branch_is_initialised_from_the_trained_main_branch():
    torch.manual_seed(2)
    model = MCM(small_config(), text_dim=TEXT_DIM, audio_dim=AUDIO_DIM)
    perturb(model.main_branch, 7)  # "training" after construction, where MCM copies
    main_state = model.main_branch.state_dict()
    differs = [k for k, v in model.control_branch.state_dict().items() if not torch.equal(v, main_state[k])]
    assert differs  # a construction-time deep copy is not the trained weights
    model.init_control_from_main()
    control_state = model.control_branch.state_dict()
    assert control_state.keys() == main_state.keys()
    for key, value in main_state.items():
        assert torch.equal(control_state[key], value), key
    # A copy, not shared storage: later control updates leave the main branch alone.
    with torch.no_grad():
        next(model.control_branch.parameters()).add_(1.0)
    assert not torch.equal(next(model.control_branch.parameters()), next(model.main_branch.parameters()))


@pytest.mark.parametrize("channel_attention", ["grouped", "paper_softmax"])
@pytest.mark.parametrize("chan_first", [True, False])
def test_padded_frames_do_not_change_valid_frames(channel_attention, chan_first):
    torch.manual_seed(3)
    model = MCM(small_config(channel_attention=channel_attention, chan_first=chan_first), text_dim=TEXT_DIM, audio_dim=AUDIO_DIM)
    perturb(model, 8)
    model.double()  # float64 so that "alone" vs "batched" differ only by rounding far below the tolerance
    x_t, timesteps, text, audio = inputs(model)
    x_t, audio = x_t.double(), audio.double()
    lengths = torch.tensor([20, 13, 7])
    valid = torch.arange(20)[None] < lengths[:, None]
    with torch.no_grad():
        out = model(x_t, timesteps, text, valid=valid, audio=audio)
        garbage = torch.randn(x_t.shape, generator=torch.Generator().manual_seed(9), dtype=torch.float64) * 50
        x_changed = torch.where(valid[..., None], x_t, garbage)
        audio_changed = torch.where(valid[..., None], audio, garbage[..., :AUDIO_DIM])
        out_changed = model(x_changed, timesteps, text, valid=valid, audio=audio_changed)
        for row, length in enumerate(lengths.tolist()):
            torch.testing.assert_close(out_changed[row, :length], out[row, :length], rtol=0, atol=1e-9)
            # Same as running the clip alone at its own length.
            alone = model(
                x_t[row : row + 1, :length], timesteps[row : row + 1],
                type(text)(text.tokens[row : row + 1], text.mask[row : row + 1], text.pooled[row : row + 1]),
                audio=audio[row : row + 1, :length],
            )
            torch.testing.assert_close(alone[0], out[row, :length], rtol=1e-9, atol=1e-9)


def test_text_padding_does_not_change_the_output():
    torch.manual_seed(4)
    model = MCM(small_config(), text_dim=TEXT_DIM)
    perturb(model, 10)
    model.double()
    encoder = HashingTextEncoder(TEXT_DIM)
    x_t = torch.randn(1, 12, 263, generator=torch.Generator().manual_seed(11), dtype=torch.float64)
    t = torch.tensor([100])
    with torch.no_grad():
        alone = model(x_t, t, model.encode_text(encoder(["a person walks"])))
        # Batched with a much longer caption, the short one gets padded tokens.
        tokens = encoder(["a person walks", "a person walks in a wide circle and then sits down slowly"])
        assert not tokens.mask[0].all()
        together = model(x_t.expand(2, -1, -1), t.expand(2), model.encode_text(tokens))
    torch.testing.assert_close(together[0], alone[0], rtol=1e-9, atol=1e-9)


class _PassThrough(nn.Module):
    def forward(self, y, emb):
        return y


def _reference_channel_attention(block, x, valid, variant):
    """Loop-based numpy version of one channel-attention block's output (without FiLM)."""
    with torch.no_grad():
        normed = block.norm(x)
        q, k, v = (layer(normed).double().numpy() for layer in (block.query, block.key, block.value))
    valid = valid.numpy()
    batch, frames, width = x.shape
    groups = block.num_heads
    size = width // groups
    out = np.zeros((batch, frames, width))
    for b in range(batch):
        keep = valid[b]
        for g in range(groups):
            cols = slice(g * size, (g + 1) * size)
            qg, kg, vg = q[b, :, cols], k[b, :, cols], v[b, :, cols] * keep[:, None]
            if variant == "grouped":
                qs = np.exp(qg) / np.exp(qg).sum(axis=1, keepdims=True)
                ke = np.where(keep[:, None], np.exp(kg), 0.0)
                ks = ke / ke.sum(axis=0, keepdims=True)
                attention = qs.T @ ks  # (C_g, C_g): [i, j] = sum_t q[t, i] k[t, j]
            else:
                scores = (qg[keep].T @ kg[keep]) / math.sqrt(size)
                scores = np.exp(scores - scores.max(axis=1, keepdims=True))
                attention = scores / scores.sum(axis=1, keepdims=True)
            out[b, :, cols] = vg @ attention.T  # Y[t, i] = sum_j A[i, j] V[t, j]
    return out


@pytest.mark.parametrize("variant", ["grouped", "paper_softmax"])
def test_channel_attention_formulas(variant):
    torch.manual_seed(5)
    block = ChannelWiseSelfAttention(16, 4, 0.0, 64, variant=variant)
    block.proj_out = _PassThrough()
    x = torch.randn(2, 9, 16)
    valid = torch.arange(9)[None] < torch.tensor([[9], [5]])
    got = (block(x, torch.zeros(2, 64), valid) - x).detach().double().numpy()
    expected = _reference_channel_attention(block, x, valid, variant)
    np.testing.assert_allclose(got[0], expected[0], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got[1, :5], expected[1, :5], rtol=1e-4, atol=1e-5)


def test_channel_groups_are_contiguous_channels():
    # "grouped": changing the channels of group 0 at every frame changes no other group's output.
    torch.manual_seed(6)
    block = ChannelWiseSelfAttention(16, 4, 0.0, 64)
    block.proj_out = _PassThrough()
    block.norm = nn.Identity()
    for layer in (block.query, block.key, block.value):
        with torch.no_grad():
            layer.weight.copy_(torch.block_diag(*[torch.randn(4, 4) for _ in range(4)]))
    x = torch.randn(1, 7, 16)
    valid = torch.ones(1, 7, dtype=torch.bool)
    changed = x.clone()
    changed[..., :4] += 1.0
    before = block(x, torch.zeros(1, 64), valid) - x
    after = block(changed, torch.zeros(1, 64), valid) - changed
    torch.testing.assert_close(after[..., 4:], before[..., 4:])
    assert not torch.allclose(after[..., :4], before[..., :4])


def test_model_rejects_bad_inputs():
    model = MCM(small_config(), text_dim=TEXT_DIM)
    x_t, timesteps, text, audio = inputs(model)
    with pytest.raises(ValueError, match="no control branch"):
        model(x_t, timesteps, text, audio=audio)
    with pytest.raises(ValueError, match="at most 24 frames"):
        model(torch.zeros(3, 25, 263), timesteps, text)
    with pytest.raises(ValueError, match="at least one valid frame"):
        model(x_t, timesteps, text, valid=torch.zeros(3, 20, dtype=torch.bool))
    with pytest.raises(ValueError, match="channel_attention"):
        small_config(channel_attention="legacy")


def test_guidance_combines_the_three_predictions():
    from mcm import guided_model_fn

    torch.manual_seed(7)
    model = MCM(small_config(), text_dim=TEXT_DIM, audio_dim=AUDIO_DIM)
    perturb(model, 12)
    x_t, timesteps, _, audio = inputs(model)
    tokens = HashingTextEncoder(TEXT_DIM)(["a person walks", "someone jumps high", "dance"])
    text = model.encode_text(tokens)
    null = model.encode_text(tokens, keep=torch.zeros(3, dtype=torch.bool))
    valid = torch.ones(3, 20, dtype=torch.bool)
    with torch.no_grad():
        full = model(x_t, timesteps, text, valid=valid, audio=audio)
        text_only = model(x_t, timesteps, text, valid=valid)
        unconditional = model(x_t, timesteps, null, valid=valid)
        # The null caption is one learned token, the same for every row.
        torch.testing.assert_close(null.pooled[0], null.pooled[2])
        for s_text, s_audio in ((1.0, 1.0), (2.5, 1.0), (1.0, 3.0), (2.0, 0.5)):
            guided = guided_model_fn(
                model, text, valid=valid, null_text=null, audio=audio, guidance_text=s_text, guidance_audio=s_audio
            )(x_t, timesteps)
            expected = unconditional + s_text * (text_only - unconditional) + s_audio * (full - text_only)
            torch.testing.assert_close(guided, expected, rtol=1e-5, atol=1e-5)
