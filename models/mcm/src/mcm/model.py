"""The MCM denoiser: MWNet main branch plus an optional ControlNet-style audio branch.

Forward pass for ``x_t`` (B, T, 263), timesteps ``t`` (B,), text memory and a
frame mask (fluide1022/MCM ``mcm/models/mcm.py``, re-implemented):

1. ``emb = time_embed(sinusoid(t)) + text_proj(pooled text)``, (B, 4 D).
2. ``h = joint_embed(x_t) + sequence_embedding[:T]``.
3. Text-only: ``h`` passes through the main MWNet layers, then ``out(h)``
   predicts x0.
4. With audio: the control branch (a copy of the main layers, initialised from
   the *trained* main weights by :meth:`MCM.init_control_from_main`) receives
   ``h + control_encoder(audio)``; after control layer i a zero-initialised
   bridge ``zero_proj_layers[i]`` adds its output to the input of main layer i.

All the zero-initialised parts (FiLM output layers, FFN second layers, the
output head, the audio encoder's last layer and the bridges) make a fresh
control branch leave the main branch's output exactly unchanged.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import torch
from torch import nn

from .config import MCMConfig
from .layers import MWNetLayer, zero_module
from .text import TextTokens

CONTROL_PREFIXES = ("control_encoder.", "control_branch.", "zero_proj_layers.")
#: What the single-branch ablation trains: the main branch itself and the audio projection.
SINGLE_BRANCH_PREFIXES = ("main_branch.", "control_encoder.")


def timestep_embedding(timesteps: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sinusoidal timestep embedding, cosines first then sines (MotionDiffuse / MCM)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=timesteps.device) / half)
    args = timesteps.float()[:, None] * freqs[None]
    embedding = torch.cat([torch.cos(args), torch.sin(args)], dim=-1)
    if dim % 2:
        embedding = torch.cat([embedding, torch.zeros_like(embedding[:, :1])], dim=-1)
    return embedding


@dataclass
class TextMemory:
    """Text condition after the trainable text stack."""

    tokens: torch.Tensor  # (B, L, text_latent_dim), cross-attention memory
    mask: torch.Tensor  # (B, L) bool
    pooled: torch.Tensor  # (B, 4 D), added to the timestep embedding


class AudioEncoder(nn.Module):
    """Per-frame ``Linear(A, D) -> SiLU -> zero-initialised Linear(D, D)``."""

    def __init__(self, audio_dim: int, latent_dim: int):
        super().__init__()
        self.sound_proj = nn.Sequential(
            nn.Linear(audio_dim, latent_dim), nn.SiLU(), zero_module(nn.Linear(latent_dim, latent_dim))
        )

    def forward(self, audio: torch.Tensor) -> torch.Tensor:
        return self.sound_proj(audio)


class MCM(nn.Module):
    """MWNet denoiser predicting x0.

    Parameters
    ----------
    config : MCMConfig
    text_dim : int
        Width of the frozen text encoder's token features.
    audio_dim : int or None
        Width of the audio-feature rows; ``None`` builds the text-only model
        (no control branch).
    """

    def __init__(self, config: MCMConfig, *, text_dim: int, audio_dim: int | None = None):
        super().__init__()
        self.config = config
        self.text_dim = int(text_dim)
        self.audio_dim = None if audio_dim is None else int(audio_dim)
        latent = config.latent_dim
        time_dim = 4 * latent
        self.time_embed_dim = time_dim

        # Text stack on top of the frozen encoder (MCM: Linear -> 4-layer transformer -> LN).
        self.text_pre_proj = nn.Linear(self.text_dim, config.text_latent_dim)
        encoder_layer = nn.TransformerEncoderLayer(
            d_model=config.text_latent_dim,
            nhead=config.text_num_heads,
            dim_feedforward=config.text_ff_size,
            dropout=config.dropout,
            activation="gelu",
            batch_first=True,
        )
        self.textTransEncoder = nn.TransformerEncoder(
            encoder_layer, num_layers=config.text_num_layers, enable_nested_tensor=False
        )
        self.text_ln = nn.LayerNorm(config.text_latent_dim)
        self.text_proj = nn.Linear(config.text_latent_dim, time_dim)
        #: The caption used when the text is dropped (classifier-free guidance).
        self.null_text_token = nn.Parameter(torch.zeros(self.text_dim))

        self.joint_embed = nn.Linear(config.nfeats, latent)
        self.sequence_embedding = nn.Parameter(torch.randn(config.max_frames, latent))
        self.time_embed = nn.Sequential(nn.Linear(latent, time_dim), nn.SiLU(), nn.Linear(time_dim, time_dim))
        self.main_branch = nn.ModuleList([self._layer() for _ in range(config.num_layers)])
        self.out = zero_module(nn.Linear(latent, config.nfeats))

        if self.audio_dim is not None:
            self.control_encoder = AudioEncoder(self.audio_dim, latent)
        if self.audio_dim is not None and not config.single_branch:
            self.control_branch = copy.deepcopy(self.main_branch)
            self.zero_proj_layers = nn.ModuleList(
                [zero_module(nn.Linear(latent, latent)) for _ in range(config.num_layers)]
            )

    def _layer(self) -> MWNetLayer:
        c = self.config
        return MWNetLayer(
            c.latent_dim,
            c.text_latent_dim,
            c.num_heads,
            c.ff_size,
            c.dropout,
            self.time_embed_dim,
            chan_first=c.chan_first,
            channel_attention=c.channel_attention,
        )

    @property
    def has_control(self) -> bool:
        return self.audio_dim is not None

    # -- control-stage helpers ---------------------------------------------------
    def init_control_from_main(self) -> None:
        """Copy the (trained) main-branch weights into the control branch.

        Call after loading the text-stage weights; fluide1022/MCM copies at
        construction time (random weights) instead.
        """
        if not self.has_control or self.single_branch:
            raise RuntimeError("this model has no control branch (built with audio_dim=None or single_branch)")
        self.control_branch.load_state_dict(self.main_branch.state_dict())

    @property
    def single_branch(self) -> bool:
        """The ablation: audio projection added to the main branch's input, no control branch."""
        return self.has_control and bool(self.config.single_branch)

    @property
    def control_prefixes(self) -> tuple:
        """Parameter-name prefixes the control stage trains."""
        return SINGLE_BRANCH_PREFIXES if self.single_branch else CONTROL_PREFIXES

    def control_parameters(self) -> list[nn.Parameter]:
        """Parameters trained in the control stage: audio encoder, control branch, bridges
        (single-branch ablation: audio encoder and main branch)."""
        return [p for name, p in self.named_parameters() if name.startswith(self.control_prefixes)]

    def freeze_main(self) -> None:
        """Freeze everything but the control parts (``requires_grad=False``, never ``no_grad``).

        Gradients still flow *through* the frozen main branch to the bridges
        and the control branch (ZeyuLing/MotionLLaMA's ``no_grad`` blocks them).
        """
        if not self.has_control:
            raise RuntimeError("this model has no control branch (built with audio_dim=None)")
        prefixes = self.control_prefixes
        for name, parameter in self.named_parameters():
            parameter.requires_grad_(name.startswith(prefixes))

    # -- conditioning -------------------------------------------------------------
    def encode_text(self, tokens: TextTokens, *, keep: torch.Tensor | None = None) -> TextMemory:
        """Run the text stack on encoder tokens.

        Parameters
        ----------
        tokens : TextTokens
            (B, L, text_dim) features and (B, L) mask from a text encoder.
        keep : (B,) bool tensor, optional
            False rows get the learned null caption (classifier-free guidance).
        """
        features = tokens.features.to(self.null_text_token.device, self.null_text_token.dtype)
        mask = tokens.mask.to(features.device)
        if features.shape[-1] != self.text_dim:
            raise ValueError(f"text features must have width {self.text_dim}, got {features.shape[-1]}")
        if keep is not None:
            # Dropped rows: the null token first, nothing else.  Written with torch.where so that
            # the null token is in the graph of every training step (DDP needs every trainable
            # parameter to take part, also in steps that drop nothing).
            drop = ~keep.to(device=features.device, dtype=torch.bool)
            first = torch.zeros_like(mask)
            first[:, 0] = True
            null = torch.where(first[:, :, None], self.null_text_token, torch.zeros_like(features))
            features = torch.where(drop[:, None, None], null, features)
            mask = torch.where(drop[:, None], first, mask)
        hidden = self.text_pre_proj(features)
        hidden = self.textTransEncoder(hidden, src_key_padding_mask=~mask)
        hidden = self.text_ln(hidden)
        weights = mask.to(hidden.dtype)[:, :, None]
        pooled = (hidden * weights).sum(dim=1) / weights.sum(dim=1).clamp_min(1.0)
        return TextMemory(hidden, mask, self.text_proj(pooled))

    def forward(
        self,
        x_t: torch.Tensor,
        timesteps: torch.Tensor,
        text: TextMemory,
        *,
        valid: torch.Tensor | None = None,
        audio: torch.Tensor | None = None,
        audio_keep: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Predict x0.

        Parameters
        ----------
        x_t : (B, T, 263) tensor
            Noisy normalised motion; T <= ``config.max_frames``.
        timesteps : (B,) int tensor
        text : TextMemory
            From :meth:`encode_text`.
        valid : (B, T) bool tensor, optional
            True on valid frames (default: all valid).
        audio : (B, T, A) tensor, optional
            Audio-feature rows aligned with the frames; needs a control branch.
            ``None`` runs the main branch alone.
        audio_keep : (B,) bool tensor, optional
            False rows ignore the audio (their output is the main branch's).

        Returns
        -------
        (B, T, 263) tensor
        """
        batch, frames, _ = x_t.shape
        if frames > self.config.max_frames:
            raise ValueError(f"at most {self.config.max_frames} frames, got {frames}")
        if valid is None:
            valid = torch.ones(batch, frames, dtype=torch.bool, device=x_t.device)
        valid = valid.to(torch.bool)
        if not bool(valid.any(dim=1).all()):
            raise ValueError("every item needs at least one valid frame")
        dtype = self.joint_embed.weight.dtype
        emb = self.time_embed(timestep_embedding(timesteps, self.config.latent_dim).to(dtype)) + text.pooled
        h = self.joint_embed(x_t) + self.sequence_embedding[:frames][None]

        controls = None
        if audio is not None:
            if not self.has_control:
                raise ValueError("audio was given but this model has no control branch")
            if audio.shape[:2] != (batch, frames) or audio.shape[-1] != self.audio_dim:
                raise ValueError(
                    f"audio must have shape ({batch}, {frames}, {self.audio_dim}), got {tuple(audio.shape)}"
                )
            frame_mask = valid[:, :, None].to(h.dtype)
            gate = frame_mask
            if audio_keep is not None:
                gate = gate * audio_keep.to(h.dtype)[:, None, None]
            if self.single_branch:
                h = h + self.control_encoder(audio * frame_mask) * gate
                audio = None
        if audio is not None:
            h_control = h + self.control_encoder(audio * frame_mask)
            controls = []
            for layer, bridge in zip(self.control_branch, self.zero_proj_layers):
                h_control = layer(h_control, emb, valid, text.tokens, text.mask)
                controls.append(bridge(h_control) * gate)

        for index, layer in enumerate(self.main_branch):
            if controls is not None:
                h = h + controls[index]
            h = layer(h, emb, valid, text.tokens, text.mask)
        return self.out(h)


#: Largest model built (parameters; env ``MCM_MAX_PARAMETERS``); the paper config's is 140 M
#: (text stage) and 270 M (control).  A config or checkpoint claiming more (a 68 GB allocation)
#: is refused before anything is allocated.
DEFAULT_MAX_PARAMETERS = 1_000_000_000


def parameter_count(config: MCMConfig, *, text_dim: int, audio_dim: int | None = None) -> int:
    """Parameters of ``MCM(config, text_dim=..., audio_dim=...)``, counted on the meta device (no memory)."""
    with torch.device("meta"):
        return sum(p.numel() for p in MCM(config, text_dim=text_dim, audio_dim=audio_dim).parameters())


def new_model(config: MCMConfig, *, text_dim: int, audio_dim: int | None = None) -> MCM:
    """``MCM(config, ...)`` after checking its size against ``MCM_MAX_PARAMETERS`` (ValueError when larger)."""
    import os

    limit = int(os.environ.get("MCM_MAX_PARAMETERS") or DEFAULT_MAX_PARAMETERS)
    count = parameter_count(config, text_dim=text_dim, audio_dim=audio_dim)
    if count > limit:
        raise ValueError(f"the model of this config has {count} parameters ({4 * count / 2**30:.1f} GiB), more than "
                         f"the limit of {limit} (raise it with MCM_MAX_PARAMETERS)")
    return MCM(config, text_dim=text_dim, audio_dim=audio_dim)
