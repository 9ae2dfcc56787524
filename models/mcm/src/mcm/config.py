"""Model, diffusion and training settings, with the ``paper`` and ``tiny`` presets.

Presets are JSON files in ``mcm/configs/``; a path to another JSON file with the
same keys works too.  A checkpoint stores its config as a dict, so a trained
model is rebuilt from the checkpoint alone.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

#: Settings that count something: at least 1 (a negative ``max_frames`` gave a traceback deep in torch).
_POSITIVE_INTS = ("nfeats", "max_frames", "latent_dim", "ff_size", "num_layers", "num_heads", "text_latent_dim",
                  "text_ff_size", "text_num_layers", "text_num_heads", "hashing_dim", "diffusion_steps",
                  "min_frames", "unit_length", "batch_size_text", "batch_size_control", "steps_text",
                  "steps_control", "ddim_steps", "grad_accum")
#: 0 allowed (0 = never log / save); the seed seeds numpy, which refuses negative seeds.
_NON_NEGATIVE_INTS = ("log_every", "save_every", "seed")
_NON_NEGATIVE_FLOATS = ("weight_decay", "grad_clip", "geometry_position_weight", "geometry_velocity_weight",
                        "geometry_foot_weight")
_POSITIVE_FLOATS = ("lr", "feat_bias")
_PROBABILITIES = ("dropout", "text_drop_prob", "audio_drop_prob")
_FINITE_FLOATS = ("guidance_text", "guidance_audio")
#: Diffusion schedules are arrays of this length (float64, several of them).
MAX_DIFFUSION_STEPS = 100_000
#: One training batch of motion, ``batch x max_frames x nfeats`` float32, must fit this (bytes).
MAX_BATCH_BYTES = 4 << 30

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
        if not isinstance(self.adam_betas, (list, tuple)) or len(self.adam_betas) != 2:
            raise ValueError(f"adam_betas must be two numbers in [0, 1), got {self.adam_betas!r}")
        self.adam_betas = tuple(self.adam_betas)
        _check_numbers(self)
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
        if not isinstance(data, dict):
            raise ValueError(f"a config must be a JSON object of settings, got {type(data).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown config keys: {unknown}")
        return cls(**data)

    def replace(self, **changes) -> "MCMConfig":
        return dataclasses.replace(self, **changes)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_real(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_numbers(config: MCMConfig) -> None:
    """Every number of a config within what it can mean (a config file is an input: checked, one line)."""
    for name in _POSITIVE_INTS + _NON_NEGATIVE_INTS:
        value, least = getattr(config, name), 1 if name in _POSITIVE_INTS else 0
        if not _is_int(value) or value < least:
            raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    checks = [(_POSITIVE_FLOATS, lambda v: v > 0, "a number > 0"),
              (_NON_NEGATIVE_FLOATS, lambda v: v >= 0, "a number >= 0"),
              (_PROBABILITIES, lambda v: 0 <= v <= 1, "a probability in [0, 1]"),
              (_FINITE_FLOATS, lambda v: True, "a finite number")]
    for names, ok, what in checks:
        for name in names:
            value = getattr(config, name)
            if not _is_real(value) or not ok(value):
                raise ValueError(f"{name} must be {what}, got {value!r}")
    if not all(_is_real(beta) and 0 <= beta < 1 for beta in config.adam_betas):
        raise ValueError(f"adam_betas must be two numbers in [0, 1), got {list(config.adam_betas)!r}")
    if not (_is_real(config.beta_start) and _is_real(config.beta_end) and 0 < config.beta_start < config.beta_end < 1):
        raise ValueError(f"need 0 < beta_start < beta_end < 1, got {config.beta_start!r}, {config.beta_end!r}")
    if config.diffusion_steps > MAX_DIFFUSION_STEPS:
        raise ValueError(f"diffusion_steps must be at most {MAX_DIFFUSION_STEPS}, got {config.diffusion_steps}")
    largest = max(config.batch_size_text, config.batch_size_control) * config.max_frames * config.nfeats * 4
    if largest > MAX_BATCH_BYTES:
        raise ValueError(f"a batch of {largest} bytes (batch size x max_frames x nfeats float32) is more than the "
                         f"{MAX_BATCH_BYTES}-byte limit")
    for name in ("chan_first", "single_branch"):
        if not isinstance(getattr(config, name), bool):
            raise ValueError(f"{name} must be true or false, got {getattr(config, name)!r}")


def preset_names() -> list[str]:
    """Names of the bundled presets (``paper``, ``tiny``)."""
    folder = resources.files("mcm") / "configs"
    return sorted(entry.name[: -len(".json")] for entry in folder.iterdir() if entry.name.endswith(".json"))


def load_config(name_or_path) -> MCMConfig:
    """A bundled preset by name, or a JSON file of config keys."""
    import json

    from motionkit.io import read_json_file

    candidate = Path(str(name_or_path))
    if candidate.suffix == ".json" and os.path.lexists(candidate):
        try:  # a regular UTF-8 file of at most 64 MiB: a FIFO is refused, not waited on
            data = read_json_file(candidate)
        except OSError as error:
            raise ValueError(f"cannot read the config {candidate}: {error.strerror or error}") from None
    else:
        entry = resources.files("mcm") / "configs" / f"{name_or_path}.json"
        if not entry.is_file():
            raise ValueError(f"unknown config {name_or_path!r}: expected one of {preset_names()} or a .json path")
        data = json.loads(entry.read_text(encoding="utf-8"))
    try:
        return MCMConfig.from_dict(data)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name_or_path}: {error}") from None
