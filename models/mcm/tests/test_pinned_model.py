"""MWNet blocks against a per-head loop re-implementation of their published formulas (issue 16).

The blocks are built with random (not zero-initialised) parameters so that every
term reaches the output; the reference below is written with explicit loops
over batch items and heads, independently of the einsum code in ``mcm.layers``.
"""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from mcm.layers import FFN, ChannelWiseSelfAttention, CrossAttention, FiLM, MWNetLayer, TimeWiseSelfAttention
from mcm.model import timestep_embedding

D, H, E, T, L, DT = 8, 2, 12, 5, 4, 6


def _randomise(module: torch.nn.Module, seed: int) -> torch.nn.Module:
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for parameter in module.parameters():
            parameter.copy_(torch.randn(parameter.shape, generator=generator, dtype=parameter.dtype) * 0.5)
    return module.eval()


def _ln(x, norm):
    mean = x.mean(-1, keepdim=True)
    var = ((x - mean) ** 2).mean(-1, keepdim=True)
    return (x - mean) / torch.sqrt(var + norm.eps) * norm.weight + norm.bias


def _lin(x, linear):
    return x @ linear.weight.T + linear.bias


def _film(h, emb, film: FiLM):
    gb = _lin(F.silu(emb), film.emb_layers[1])
    gamma, beta = gb[:, None, :D], gb[:, None, D:]
    return _lin(F.silu(_ln(h, film.norm) * (1 + gamma) + beta), film.out_layers[2])


def _masked_softmax(scores, mask):
    """Softmax over axis 0 (time / tokens) of a (N, C) block, masked rows at zero weight."""
    weights = torch.exp(scores - scores[mask].max(0).values)
    weights = weights * mask[:, None]
    return weights / weights.sum(0)


def _linear_attention(x, context, emb, mask, block, context_norm=None):
    """MotionDiffuse's linear attention: Y = softmax_c(Q) (softmax_t(K)^T V) per head."""
    q_in = _ln(x, block.norm)
    c_in = q_in if context_norm is None else _ln(context, context_norm)
    out = torch.zeros_like(x)
    d = D // H
    for b in range(x.shape[0]):
        q, k = _lin(q_in[b], block.query), _lin(c_in[b], block.key)
        v = _lin(c_in[b], block.value) * mask[b][:, None]
        for head in range(H):
            cols = slice(head * d, (head + 1) * d)
            qh = torch.softmax(q[:, cols], dim=-1)
            kh = _masked_softmax(k[:, cols], mask[b])
            out[b, :, cols] = qh @ (kh.T @ v[:, cols])
    return x + _film(out, emb, block.proj_out)


def _channel_attention(x, emb, mask, block, variant):
    normed = _ln(x, block.norm)
    out = torch.zeros_like(x)
    d = D // H
    for b in range(x.shape[0]):
        q, k = _lin(normed[b], block.query), _lin(normed[b], block.key)
        v = _lin(normed[b], block.value) * mask[b][:, None]
        for head in range(H):
            cols = slice(head * d, (head + 1) * d)
            if variant == "grouped":
                a = torch.softmax(q[:, cols], dim=-1).T @ _masked_softmax(k[:, cols], mask[b])
            else:
                keep = mask[b][:, None].to(q.dtype)
                a = torch.softmax((q[:, cols] * keep).T @ (k[:, cols] * keep) / math.sqrt(d), dim=-1)
            out[b, :, cols] = v[:, cols] @ a.T
    return x + _film(out, emb, block.proj_out)


def _ffn(x, emb, block: FFN):
    return x + _film(_lin(F.gelu(_lin(x, block.linear1)), block.linear2), emb, block.proj_out)


@pytest.fixture
def inputs():
    generator = torch.Generator().manual_seed(5)
    x = torch.randn(2, T, D, generator=generator)
    emb = torch.randn(2, E, generator=generator)
    text = torch.randn(2, L, DT, generator=generator)
    valid = torch.tensor([[True] * T, [True, True, True, False, False]])
    text_valid = torch.tensor([[True] * L, [True, True, False, False]])
    return x, emb, valid, text, text_valid


def test_film_formula(inputs):
    x, emb, *_ = inputs
    film = _randomise(FiLM(D, E, 0.1), 1)
    torch.testing.assert_close(film(x, emb), _film(x, emb, film), rtol=1e-5, atol=1e-5)


def test_time_wise_self_attention(inputs):
    x, emb, valid, *_ = inputs
    block = _randomise(TimeWiseSelfAttention(D, H, 0.1, E), 2)
    torch.testing.assert_close(block(x, emb, valid), _linear_attention(x, x, emb, valid, block), rtol=1e-5, atol=1e-5)


def test_cross_attention(inputs):
    x, emb, _, text, text_valid = inputs
    block = _randomise(CrossAttention(D, DT, H, 0.1, E), 3)
    expected = _linear_attention(x, text, emb, text_valid, block, context_norm=block.text_norm)
    torch.testing.assert_close(block(x, text, emb, text_valid), expected, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("variant", ["grouped", "paper_softmax"])
def test_channel_wise_self_attention(inputs, variant):
    x, emb, valid, *_ = inputs
    block = _randomise(ChannelWiseSelfAttention(D, H, 0.1, E, variant=variant), 4)
    torch.testing.assert_close(block(x, emb, valid), _channel_attention(x, emb, valid, block, variant),
                               rtol=1e-5, atol=1e-5)


def test_ffn(inputs):
    x, emb, *_ = inputs
    block = _randomise(FFN(D, 16, 0.1, E), 5)
    torch.testing.assert_close(block(x, emb), _ffn(x, emb, block), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize(("chan_first", "channel_attention"), [(True, "grouped"), (False, "grouped"), (True, "paper_softmax")])
def test_layer_order(inputs, chan_first, channel_attention):
    x, emb, valid, text, text_valid = inputs
    layer = _randomise(MWNetLayer(D, DT, H, 16, 0.1, E, chan_first=chan_first, channel_attention=channel_attention), 6)
    steps = [
        lambda h: _channel_attention(h, emb, valid, layer.cwa_block, channel_attention),
        lambda h: _ffn(h, emb, layer.ffn_2),
        lambda h: _linear_attention(h, h, emb, valid, layer.sa_block),
        lambda h: _linear_attention(h, text, emb, text_valid, layer.ca_block, context_norm=layer.ca_block.text_norm),
        lambda h: _ffn(h, emb, layer.ffn_1),
    ]
    order = [0, 1, 2, 3, 4] if chan_first else [2, 3, 4, 0, 1]
    expected = x
    for index in order:
        expected = steps[index](expected)
    torch.testing.assert_close(layer(x, emb, valid, text, text_valid), expected, rtol=1e-4, atol=1e-4)
    if chan_first and channel_attention == "grouped":
        # chan_first=True and grouped channel attention are the defaults (the MCM config).
        default = _randomise(MWNetLayer(D, DT, H, 16, 0.1, E), 6)
        torch.testing.assert_close(default(x, emb, valid, text, text_valid), expected, rtol=1e-4, atol=1e-4)


def test_unknown_channel_attention_variant():
    with pytest.raises(ValueError, match=r"'grouped' or 'paper_softmax', got 'softmax'"):
        ChannelWiseSelfAttention(D, H, 0.1, E, variant="softmax")


def test_timestep_embedding_closed_form():
    t = torch.tensor([0, 3])
    emb = timestep_embedding(t, 6)
    freqs = torch.tensor([1.0, 10000.0 ** (-1 / 3), 10000.0 ** (-2 / 3)])
    expected = torch.stack([torch.cat([torch.cos(s * freqs), torch.sin(s * freqs)]) for s in (0.0, 3.0)])
    torch.testing.assert_close(emb, expected, rtol=1e-6, atol=1e-6)
    odd = timestep_embedding(t, 7)
    assert odd.shape == (2, 7)
    torch.testing.assert_close(odd[:, :6], expected, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(odd[:, 6], torch.zeros(2))
    # max_period sets the slowest frequency: 100 ** (-2 / 3) for dim 6.
    torch.testing.assert_close(timestep_embedding(t, 6, max_period=100.0)[1, 2], torch.cos(torch.tensor(3.0 * 100.0 ** (-2 / 3))))


# --- the MCM model --------------------------------------------------------------------------------

TEXT_DIM = 16


def _model(**changes):
    from mcm import MCM, MCMConfig

    config = dict(
        name="pinned", max_frames=12, latent_dim=16, ff_size=32, num_layers=2, num_heads=2,
        text_encoder="hashing", text_latent_dim=8, text_ff_size=16, text_num_layers=1, text_num_heads=2,
        hashing_dim=TEXT_DIM, feat_bias=1.0,
    )
    config.update(changes)
    model = MCM(MCMConfig(**config), text_dim=TEXT_DIM, audio_dim=4)
    return _randomise(model, 9)


def _tokens(lengths, seed=0):
    from mcm.text import TextTokens

    generator = torch.Generator().manual_seed(seed)
    longest = max(lengths)
    features = torch.randn(len(lengths), longest, TEXT_DIM, generator=generator)
    mask = torch.tensor([[i < n for i in range(longest)] for n in lengths])
    return TextTokens(features, mask)


def test_pooled_text_is_the_projected_mean_of_valid_tokens():
    model = _model()
    with torch.no_grad():
        memory = model.encode_text(_tokens([1, 3]))
        weights = memory.mask.to(memory.tokens.dtype)[:, :, None]
        mean = (memory.tokens * weights).sum(1) / weights.sum(1)
        torch.testing.assert_close(memory.pooled, model.text_proj(mean), rtol=1e-5, atol=1e-6)


def test_dropped_captions_become_the_null_caption_even_with_one_token():
    model = _model()
    with torch.no_grad():
        one_token = model.encode_text(_tokens([1, 1]), keep=torch.tensor([True, False]))
        other = model.encode_text(_tokens([1, 1], seed=1), keep=torch.tensor([False, False]))
    # The dropped row does not depend on its caption.
    torch.testing.assert_close(one_token.pooled[1], other.pooled[0])
    torch.testing.assert_close(other.pooled[0], other.pooled[1])
    assert bool(one_token.mask[1, 0])


def test_forward_accepts_max_frames_and_integer_masks():
    model = _model()
    generator = torch.Generator().manual_seed(3)
    x_t = torch.randn(2, 12, 263, generator=generator)
    t = torch.tensor([3, 700])
    with torch.no_grad():
        text = model.encode_text(_tokens([2, 3]))
        valid = torch.tensor([[True] * 12, [True] * 7 + [False] * 5])
        as_bool = model(x_t, t, text, valid=valid)
        as_int = model(x_t, t, text, valid=valid.to(torch.int64))
        all_valid = model(x_t, t, text)
        explicit = model(x_t, t, text, valid=torch.ones(2, 12, dtype=torch.bool))
    torch.testing.assert_close(as_int, as_bool)
    torch.testing.assert_close(all_valid, explicit)
    assert as_bool.shape == (2, 12, 263)


def test_forward_composes_text_time_audio_and_both_branches():
    # Reference composition of the MCM forward pass (ControlNet wiring), using the
    # model's own sub-layers (each checked above) and plain tensor algebra for the rest.
    model = _model()
    generator = torch.Generator().manual_seed(4)
    x_t = torch.randn(2, 10, 263, generator=generator)
    audio = torch.randn(2, 10, 4, generator=generator)
    t = torch.tensor([17, 640])
    valid = torch.tensor([[True] * 10, [True] * 6 + [False] * 4])
    keep = torch.tensor([True, False])
    with torch.no_grad():
        text = model.encode_text(_tokens([2, 3]))
        out = model(x_t, t, text, valid=valid, audio=audio, audio_keep=keep)
        te = model.time_embed
        emb = _lin(F.silu(_lin(timestep_embedding(t, 16), te[0])), te[2]) + text.pooled
        h = _lin(x_t, model.joint_embed) + model.sequence_embedding[:10][None]
        enc = model.control_encoder.sound_proj
        mask = valid[:, :, None].float()
        h_control = h + _lin(F.silu(_lin(audio * mask, enc[0])), enc[2])
        gate = mask * keep.float()[:, None, None]
        for layer_c, bridge, layer in zip(model.control_branch, model.zero_proj_layers, model.main_branch):
            h_control = layer_c(h_control, emb, valid, text.tokens, text.mask)
            h = layer(h + _lin(h_control, bridge) * gate, emb, valid, text.tokens, text.mask)
        expected = _lin(h, model.out)
    torch.testing.assert_close(out, expected, rtol=1e-4, atol=1e-4)


def test_model_honours_its_config():
    model = _model(chan_first=False, channel_attention="paper_softmax")
    assert model.time_embed_dim == 4 * 16
    assert all(layer.chan_first is False for layer in model.main_branch)
    assert all(layer.cwa_block.variant == "paper_softmax" for layer in model.main_branch)
    text_layer = model.textTransEncoder.layers[0]
    assert text_layer.linear1.out_features == 16 and text_layer.activation is F.gelu
    assert model.textTransEncoder.enable_nested_tensor is False


def test_control_parameters_and_freezing():
    model = _model()
    control = [p for m in (model.control_encoder, model.control_branch, model.zero_proj_layers) for p in m.parameters()]
    assert {id(p) for p in model.control_parameters()} == {id(p) for p in control}
    model.freeze_main()
    trainable = {id(p) for p in model.parameters() if p.requires_grad}
    assert trainable == {id(p) for p in control}
    from mcm import MCM, MCMConfig

    plain = MCM(MCMConfig(name="plain", max_frames=12, latent_dim=16, ff_size=32, num_layers=1, num_heads=2,
                          text_encoder="hashing", text_latent_dim=8, text_ff_size=16, text_num_layers=1,
                          text_num_heads=2, hashing_dim=TEXT_DIM), text_dim=TEXT_DIM)
    for method in (plain.freeze_main, plain.init_control_from_main):
        with pytest.raises(RuntimeError, match=r"^this model has no control branch \(built with audio_dim=None( or single_branch)?\)$"):
            method()
    assert plain.control_parameters() == []
    with torch.no_grad(), pytest.raises(ValueError, match=r"^audio was given but this model has no control branch$"):
        plain(torch.zeros(1, 4, 263), torch.tensor([3]), plain.encode_text(_tokens([2])), audio=torch.zeros(1, 4, 4))


def test_model_input_messages():
    model = _model()
    x_t = torch.zeros(2, 10, 263)
    t = torch.tensor([1, 2])
    with torch.no_grad():
        text = model.encode_text(_tokens([2, 3]))
        with pytest.raises(ValueError, match=r"^text features must have width 16, got 15$"):
            model.encode_text(type(_tokens([1]))(torch.zeros(1, 2, 15), torch.ones(1, 2, dtype=torch.bool)))
        with pytest.raises(ValueError, match=r"^every item needs at least one valid frame$"):
            model(x_t, t, text, valid=torch.tensor([[True] * 10, [False] * 10]))
        with pytest.raises(ValueError, match=r"^audio must have shape \(2, 10, 4\), got \(2, 10, 5\)$"):
            model(x_t, t, text, audio=torch.zeros(2, 10, 5))
        with pytest.raises(ValueError, match=r"^audio must have shape \(2, 10, 4\), got \(2, 9, 4\)$"):
            model(x_t, t, text, audio=torch.zeros(2, 9, 4))
