"""Model, diffusion and training settings, with the ``paper`` and ``tiny`` presets.

Presets are JSON files in ``mcm/configs/``; a path to another JSON file with the
same keys works too.  A checkpoint stores its config as a dict, so a trained
model is rebuilt from the checkpoint alone.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

CHANNEL_ATTENTION_VARIANTS = ("grouped", "paper_softmax")
TEXT_ENCODERS = ("minilm", "clip", "hashing")
PRECISIONS = ("fp32", "bf16", "fp16")


@dataclass
class MCMConfig:
    """Every setting of one MCM model and its training.

    Model sizes follow fluide1022/MCM ``configs/mcm/mcm_no_control.py`` for
    the ``paper`` preset (8 layers, latent 512, 8 heads, 196 frames).
    """

    name: str = "custom"
    # -- motion and model ------------------------------------------------------
    nfeats: int = 263
    max_frames: int = 196
    latent_dim: int = 512
    ff_size: int = 1024
    num_layers: int = 8
    num_heads: int = 8
    dropout: float = 0.0
    #: "grouped" (clean channel groups, MCM code normalisation) or "paper_softmax"
    #: (softmax(Q^T K / sqrt(C_g)) over the channels of each group).
    channel_attention: str = "grouped"
    #: Layer order CS -> FFN -> TS -> CA -> FFN (True) or TS -> CA -> FFN -> CS -> FFN.
    chan_first: bool = True
    # -- text stack on top of the frozen text encoder ------------------------
    text_encoder: str = "minilm"
    text_latent_dim: int = 256
    text_ff_size: int = 2048
    text_num_layers: int = 4
    text_num_heads: int = 4
    #: Width of the hashing encoder (tests, smoke runs); other encoders report their own.
    hashing_dim: int = 64
    # -- diffusion ---------------------------------------------------------------
    diffusion_steps: int = 1000
    beta_start: float = 1e-4
    beta_end: float = 0.02
    # -- data ----------------------------------------------------------------------
    #: std of root [0:4] and foot contacts [259:263] divided by this (MCM: 25).
    feat_bias: float = 25.0
    min_frames: int = 24
    unit_length: int = 1
    # -- training -------------------------------------------------------------------
    lr: float = 1e-4
    adam_betas: tuple = (0.9, 0.99)
    weight_decay: float = 0.0
    grad_clip: float = 1.0
    batch_size_text: int = 160
    batch_size_control: int = 120
    steps_text: int = 200_000
    steps_control: int = 100_000
    #: Probability of training on the null caption (classifier-free guidance).
    text_drop_prob: float = 0.1
    #: Probability of dropping the audio in the control stage (audio guidance).
    audio_drop_prob: float = 0.0
    #: MDM's geometric losses on the recovered joints (mcm.geometry_loss): position,
    #: velocity and foot-contact weights; 0 (off) in every preset.
    geometry_position_weight: float = 0.0
    geometry_velocity_weight: float = 0.0
    geometry_foot_weight: float = 0.0
    log_every: int = 100
    save_every: int = 5000
    seed: int = 0
    # -- sampling defaults -------------------------------------------------------
    sampler: str = "ddim"
    ddim_steps: int = 50
    guidance_text: float = 1.0
    guidance_audio: float = 1.0
    # -- control stage variant -------------------------------------------------------
    #: The paper's single-branch ablation: no control branch; the audio projection is added
    #: to the main branch's input and the main branch itself is trained.
    single_branch: bool = False
    # -- scaling (mcm.train) -------------------------------------------------------------
    #: "fp32", or autocast in "bf16" / "fp16" (fp16 with a gradient scaler on CUDA).
    precision: str = "fp32"
    #: Micro-batches per optimiser step; the batch sizes above are the *global* batch
    #: (all processes, all micro-batches), so results do not depend on the GPU count.
    grad_accum: int = 1
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        self.adam_betas = tuple(self.adam_betas)
        if self.channel_attention not in CHANNEL_ATTENTION_VARIANTS:
            raise ValueError(
                f"channel_attention must be one of {CHANNEL_ATTENTION_VARIANTS}, got {self.channel_attention!r}"
            )
        if self.text_encoder not in TEXT_ENCODERS:
            raise ValueError(f"text_encoder must be one of {TEXT_ENCODERS}, got {self.text_encoder!r}")
        if self.latent_dim % self.num_heads:
            raise ValueError(f"latent_dim ({self.latent_dim}) must be divisible by num_heads ({self.num_heads})")
        if self.text_latent_dim % self.text_num_heads:
            raise ValueError(
                f"text_latent_dim ({self.text_latent_dim}) must be divisible by text_num_heads ({self.text_num_heads})"
            )
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        if int(self.grad_accum) < 1:
            raise ValueError(f"grad_accum must be >= 1, got {self.grad_accum}")
        if self.sampler not in ("ddpm", "ddim"):
            raise ValueError(f"sampler must be 'ddpm' or 'ddim', got {self.sampler!r}")

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["adam_betas"] = list(self.adam_betas)
        return data

    @classmethod
    def from_dict(cls, data: dict) -> "MCMConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown config keys: {unknown}")
        return cls(**data)

    def replace(self, **changes) -> "MCMConfig":
        return dataclasses.replace(self, **changes)


def preset_names() -> list[str]:
    """Names of the bundled presets (``paper``, ``tiny``)."""
    folder = resources.files("mcm") / "configs"
    return sorted(entry.name[: -len(".json")] for entry in folder.iterdir() if entry.name.endswith(".json"))


def load_config(name_or_path) -> MCMConfig:
    """A bundled preset by name, or a JSON file of config keys."""
    text = None
    candidate = Path(str(name_or_path))
    if candidate.suffix == ".json" and candidate.is_file():
        text = candidate.read_text(encoding="utf-8")
    else:
        entry = resources.files("mcm") / "configs" / f"{name_or_path}.json"
        if not entry.is_file():
            raise ValueError(f"unknown config {name_or_path!r}: expected one of {preset_names()} or a .json path")
        text = entry.read_text(encoding="utf-8")
    return MCMConfig.from_dict(json.loads(text))
