"""MWNet building blocks (fluide1022/MCM ``mcm/models/mwnet/*``, re-implemented).

Every sub-block is pre-LN and adds its output to the residual stream through a
FiLM block fed by the timestep (+ pooled text) embedding::

    y = x + FiLM(Block(x), emb)

Attention is the linear ("efficient") attention of MotionDiffuse: no T x T
matrix.  Padded frames are removed from every sum over time (keys set to -inf
before the softmax over time, values multiplied by the mask), so the outputs of
valid frames never depend on padded ones.

Shapes: ``x`` (B, T, D); ``emb`` (B, E) with E = 4 D; ``valid`` (B, T) bool,
True on valid frames; ``text`` (B, L, D_text); ``text_valid`` (B, L) bool.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def zero_module(module: nn.Module) -> nn.Module:
    """Set every parameter of ``module`` to zero (ControlNet's zero convolution idea)."""
    for parameter in module.parameters():
        nn.init.zeros_(parameter)
    return module


def _masked_softmax_over_time(values: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Softmax along axis 1 (time / tokens) with invalid positions at exactly zero weight."""
    return values.masked_fill(~valid[:, :, None, None], float("-inf")).softmax(dim=1)


class FiLM(nn.Module):
    """FiLM residual ("StylizationBlock" of MotionDiffuse / MCM).

    ``[gamma, beta] = Linear(SiLU(emb))``;
    ``FiLM(h, emb) = W_out Dropout(SiLU(LN(h) (1 + gamma) + beta))`` with a
    zero-initialised ``W_out``, so a fresh block adds nothing to the residual.
    """

    def __init__(self, latent_dim: int, time_embed_dim: int, dropout: float):
        super().__init__()
        self.emb_layers = nn.Sequential(nn.SiLU(), nn.Linear(time_embed_dim, 2 * latent_dim))
        self.norm = nn.LayerNorm(latent_dim)
        self.out_layers = nn.Sequential(
            nn.SiLU(), nn.Dropout(p=dropout), zero_module(nn.Linear(latent_dim, latent_dim))
        )

    def forward(self, h: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        gamma, beta = self.emb_layers(emb).unsqueeze(1).chunk(2, dim=-1)
        return self.out_layers(self.norm(h) * (1 + gamma) + beta)


class _SelfAttention(nn.Module):
    """Pre-LN Q/K/V projections of one self-attention sub-block, output through FiLM."""

    def __init__(self, latent_dim: int, num_heads: int, dropout: float, time_embed_dim: int):
        super().__init__()
        self.num_heads = num_heads
        self.norm = nn.LayerNorm(latent_dim)
        self.query = nn.Linear(latent_dim, latent_dim)
        self.key = nn.Linear(latent_dim, latent_dim)
        self.value = nn.Linear(latent_dim, latent_dim)
        self.dropout = nn.Dropout(dropout)
        self.proj_out = FiLM(latent_dim, time_embed_dim, dropout)


class TimeWiseSelfAttention(_SelfAttention):
    """Linear self-attention over time, per head of ``D / H`` channels.

    Q is softmaxed over its channels, K over valid frames; ``A = K^T V``
    (d x d per head) and ``Y = Q A`` (MotionDiffuse ``LinearTemporalSelfAttention``).
    """

    def forward(self, x, emb, valid):
        batch, frames, width = x.shape
        heads = self.num_heads
        normed = self.norm(x)
        query = self.query(normed).view(batch, frames, heads, -1).softmax(dim=-1)
        key = _masked_softmax_over_time(self.key(normed).view(batch, frames, heads, -1), valid)
        key = self.dropout(key)
        value = (self.value(normed) * valid[:, :, None]).view(batch, frames, heads, -1)
        attention = torch.einsum("bnhd,bnhl->bhdl", key, value)
        y = torch.einsum("bnhd,bhdl->bnhl", query, attention).reshape(batch, frames, width)
        return x + self.proj_out(y, emb)


class ChannelWiseSelfAttention(_SelfAttention):
    """Self-attention among the channels of each of H groups of ``C_g = D / H`` channels.

    Variants
    --------
    ``"grouped"`` (default)
        Clean channel groups (``b t (h c) -> b t h c``) with the normalisation
        of the MCM code: Q softmaxed over the group's channels per frame, K
        softmaxed over valid frames per channel, ``A = Q^T K`` (C_g x C_g,
        summed over time), ``Y[t, i] = sum_j A[i, j] V[t, j]``
        (ZeyuLing/MotionLLaMA ``Y = V A^T``).
    ``"paper_softmax"``
        The paper's formula: ``A = softmax(Q^T K / sqrt(C_g))`` over the key
        channels (padded frames zeroed before the sum over time), then
        ``Y[t, i] = sum_j A[i, j] V[t, j]``.
    """

    def __init__(self, latent_dim: int, num_heads: int, dropout: float, time_embed_dim: int, *, variant: str = "grouped"):
        if variant not in ("grouped", "paper_softmax"):
            raise ValueError(f"variant must be 'grouped' or 'paper_softmax', got {variant!r}")
        super().__init__(latent_dim, num_heads, dropout, time_embed_dim)
        self.variant = variant

    def forward(self, x, emb, valid):
        batch, frames, width = x.shape
        heads = self.num_heads
        normed = self.norm(x)
        query = self.query(normed).view(batch, frames, heads, -1)
        key = self.key(normed).view(batch, frames, heads, -1)
        value = (self.value(normed) * valid[:, :, None]).view(batch, frames, heads, -1)
        if self.variant == "grouped":
            query = query.softmax(dim=-1)
            key = self.dropout(_masked_softmax_over_time(key, valid))
            attention = torch.einsum("bthi,bthj->bhij", query, key)
        else:
            keep = valid[:, :, None, None].to(query.dtype)
            scores = torch.einsum("bthi,bthj->bhij", query * keep, key * keep)
            attention = self.dropout((scores / math.sqrt(query.shape[-1])).softmax(dim=-1))
        y = torch.einsum("bhij,bthj->bthi", attention, value).reshape(batch, frames, width)
        return x + self.proj_out(y, emb)


class CrossAttention(nn.Module):
    """Linear cross-attention from motion frames to text tokens (padded tokens masked)."""

    def __init__(self, latent_dim: int, text_latent_dim: int, num_heads: int, dropout: float, time_embed_dim: int):
        super().__init__()
        self.num_heads = num_heads
        self.norm = nn.LayerNorm(latent_dim)
        self.text_norm = nn.LayerNorm(text_latent_dim)
        self.query = nn.Linear(latent_dim, latent_dim)
        self.key = nn.Linear(text_latent_dim, latent_dim)
        self.value = nn.Linear(text_latent_dim, latent_dim)
        self.dropout = nn.Dropout(dropout)
        self.proj_out = FiLM(latent_dim, time_embed_dim, dropout)

    def forward(self, x, text, emb, text_valid):
        batch, frames, width = x.shape
        tokens = text.shape[1]
        heads = self.num_heads
        query = self.query(self.norm(x)).view(batch, frames, heads, -1).softmax(dim=-1)
        text_normed = self.text_norm(text)
        key = _masked_softmax_over_time(self.key(text_normed).view(batch, tokens, heads, -1), text_valid)
        key = self.dropout(key)
        value = (self.value(text_normed) * text_valid[:, :, None]).view(batch, tokens, heads, -1)
        attention = torch.einsum("bnhd,bnhl->bhdl", key, value)
        y = torch.einsum("bnhd,bhdl->bnhl", query, attention).reshape(batch, frames, width)
        return x + self.proj_out(y, emb)


class FFN(nn.Module):
    """``Linear -> GELU -> Dropout -> zero-initialised Linear``, then the FiLM residual."""

    def __init__(self, latent_dim: int, ff_size: int, dropout: float, time_embed_dim: int):
        super().__init__()
        self.linear1 = nn.Linear(latent_dim, ff_size)
        self.linear2 = zero_module(nn.Linear(ff_size, latent_dim))
        self.activation = nn.GELU()
        self.dropout = nn.Dropout(dropout)
        self.proj_out = FiLM(latent_dim, time_embed_dim, dropout)

    def forward(self, x, emb):
        y = self.linear2(self.dropout(self.activation(self.linear1(x))))
        return x + self.proj_out(y, emb)


class MWNetLayer(nn.Module):
    """One MWNet layer.

    ``chan_first=True`` (the MCM config): channel-wise SA -> FFN (``ffn_2``) ->
    time-wise SA -> cross-attention -> FFN (``ffn_1``).  ``chan_first=False``:
    time-wise SA -> cross-attention -> ``ffn_1`` -> channel-wise SA -> ``ffn_2``.
    Sub-module names follow fluide1022/MCM (``sa_block``, ``ca_block``,
    ``ffn_1``, ``cwa_block``, ``ffn_2``).
    """

    def __init__(
        self,
        latent_dim: int,
        text_latent_dim: int,
        num_heads: int,
        ff_size: int,
        dropout: float,
        time_embed_dim: int,
        *,
        chan_first: bool = True,
        channel_attention: str = "grouped",
    ):
        super().__init__()
        self.chan_first = chan_first
        self.sa_block = TimeWiseSelfAttention(latent_dim, num_heads, dropout, time_embed_dim)
        self.ca_block = CrossAttention(latent_dim, text_latent_dim, num_heads, dropout, time_embed_dim)
        self.ffn_1 = FFN(latent_dim, ff_size, dropout, time_embed_dim)
        self.cwa_block = ChannelWiseSelfAttention(
            latent_dim, num_heads, dropout, time_embed_dim, variant=channel_attention
        )
        self.ffn_2 = FFN(latent_dim, ff_size, dropout, time_embed_dim)

    def forward(self, x, emb, valid, text, text_valid):
        if self.chan_first:
            x = self.cwa_block(x, emb, valid)
            x = self.ffn_2(x, emb)
            x = self.sa_block(x, emb, valid)
            x = self.ca_block(x, text, emb, text_valid)
            return self.ffn_1(x, emb)
        x = self.sa_block(x, emb, valid)
        x = self.ca_block(x, text, emb, text_valid)
        x = self.ffn_1(x, emb)
        x = self.cwa_block(x, emb, valid)
        return self.ffn_2(x, emb)
