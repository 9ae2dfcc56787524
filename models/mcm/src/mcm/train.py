"""The two training stages on a converted folder.

Stage ``text``: the whole MWNet main branch and text stack learn x0 from
text-conditioned noisy motion.  Stage ``control``: starting from a text-stage
checkpoint, the control branch is initialised from the trained main branch,
the main branch is frozen (``requires_grad=False``; the forward pass still
carries gradients through it to the bridges), and only the audio encoder, the
control branch and the bridges are optimised.

Data come from :class:`motionkit.data.MotionWindows`; nothing is re-derived.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from motionkit.data import ConvertedFolder, MotionWindows, audio_mean_std

from .checkpoint import build_model, read_checkpoint, save_checkpoint
from .config import MCMConfig
from .diffusion import GaussianDiffusion
from .geometry_loss import GeometryLoss
from .model import MCM
from .text import TextEncoder, get_text_encoder

STAGES = ("text", "control")


@dataclass
class EvalSet:
    """A fixed batch, timesteps and noise, to compare losses across steps."""

    batch: dict
    timesteps: torch.Tensor
    noise: torch.Tensor


@dataclass
class TrainResult:
    checkpoint: Path | None
    losses: list = field(default_factory=list)
    trainer: "Trainer | None" = None


class Trainer:
    """One stage of training: batches, loss, optimiser step, checkpoint.

    Parameters
    ----------
    windows : motionkit.data.MotionWindows
        Training windows (with audio for the control stage).
    model : MCM
    config : MCMConfig
        Training settings (lr, batch sizes, drop probabilities...).
    text_encoder : TextEncoder
    stage : {"text", "control"}
    device : str
    seed : int
        Seeds the batch draws, timesteps, noise and text / audio drops.
    audio_stats : (mean, std), optional
        Stored in the checkpoint (the windows already apply them).
    """

    def __init__(
        self,
        windows: MotionWindows,
        model: MCM,
        config: MCMConfig,
        text_encoder: TextEncoder,
        *,
        stage: str,
        device: str = "cpu",
        seed: int = 0,
        audio_stats=None,
    ):
        if stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")
        if stage == "control":
            if not model.has_control:
                raise ValueError("the control stage needs a model built with audio_dim")
            if not windows.with_audio:
                raise ValueError("the control stage needs audio features in the data folder")
            model.freeze_main()
            parameters = model.control_parameters()
        else:
            parameters = [p for p in model.parameters() if p.requires_grad]
        self.windows = windows
        self.model = model.to(device)
        self.config = config
        self.text_encoder = text_encoder
        self.stage = stage
        self.device = device
        self.audio_stats = audio_stats
        self.diffusion = GaussianDiffusion(
            config.diffusion_steps, beta_start=config.beta_start, beta_end=config.beta_end
        )
        self.optimizer = torch.optim.AdamW(
            parameters, lr=config.lr, betas=tuple(config.adam_betas), weight_decay=config.weight_decay
        )
        self.rng = np.random.default_rng(seed)
        self.noise_generator = torch.Generator().manual_seed(int(seed))
        self.step_count = 0
        self.losses: list[float] = []
        self.geometry = GeometryLoss.from_config(config, windows.mean, windows.std)
        self.geometry_terms: dict = {}  # the last batch's unweighted geometric terms

    @property
    def batch_size(self) -> int:
        return self.config.batch_size_text if self.stage == "text" else self.config.batch_size_control

    def _tensors(self, batch: dict) -> dict:
        out = {
            "motion": torch.from_numpy(batch["motion"]).to(self.device),
            "valid": torch.from_numpy(batch["mask"]).to(self.device),
            "caption": batch["caption"],
        }
        out["audio"] = (
            torch.from_numpy(batch["audio"]).to(self.device)
            if self.stage == "control" and batch.get("audio") is not None
            else None
        )
        return out

    def loss(
        self,
        batch: dict,
        timesteps: torch.Tensor,
        noise: torch.Tensor,
        *,
        text_keep: torch.Tensor | None = None,
        audio_keep: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Mean masked x0 MSE of a batch (a dict from ``MotionWindows.batch``)."""
        tensors = self._tensors(batch)
        tokens = self.text_encoder(tensors["caption"]).to(self.device)
        text = self.model.encode_text(tokens, keep=text_keep)

        predicted = {}

        def model_fn(x_t, t):
            predicted["x0"] = self.model(x_t, t, text, valid=tensors["valid"], audio=tensors["audio"], audio_keep=audio_keep)
            return predicted["x0"]

        losses = self.diffusion.training_loss(
            model_fn, tensors["motion"], timesteps.to(self.device), noise.to(self.device), valid=tensors["valid"]
        )
        if self.geometry is None:
            return losses.mean()
        geometric, self.geometry_terms = self.geometry(predicted["x0"], tensors["motion"], tensors["valid"])
        return losses.mean() + geometric

    def draw_timesteps_and_noise(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        timesteps = torch.from_numpy(self.rng.integers(0, self.diffusion.num_steps, size=len(batch["id"])))
        noise = torch.randn(batch["motion"].shape, generator=self.noise_generator)
        return timesteps, noise

    def step(self) -> float:
        """One optimiser step on a fresh random batch; returns its loss."""
        self.model.train()
        batch = self.windows.random_batch(self.batch_size, self.rng)
        timesteps, noise = self.draw_timesteps_and_noise(batch)
        size = len(batch["id"])
        text_keep = torch.from_numpy(self.rng.random(size) >= self.config.text_drop_prob)
        audio_keep = None
        if self.stage == "control" and self.config.audio_drop_prob > 0:
            audio_keep = torch.from_numpy(self.rng.random(size) >= self.config.audio_drop_prob)
        loss = self.loss(batch, timesteps, noise, text_keep=text_keep, audio_keep=audio_keep)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.config.grad_clip and self.config.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(
                [p for group in self.optimizer.param_groups for p in group["params"]], self.config.grad_clip
            )
        self.optimizer.step()
        self.step_count += 1
        value = float(loss.detach())
        self.losses.append(value)
        return value

    def make_eval_set(self, batch_size: int, *, seed: int) -> EvalSet:
        """A fixed batch with fixed timesteps and noise (independent of the training stream)."""
        rng = np.random.default_rng(seed)
        batch = self.windows.random_batch(batch_size, rng)
        timesteps = torch.from_numpy(rng.integers(0, self.diffusion.num_steps, size=batch_size))
        noise = torch.from_numpy(rng.standard_normal(batch["motion"].shape).astype(np.float32))
        return EvalSet(batch, timesteps, noise)

    @torch.no_grad()
    def eval_loss(self, eval_set: EvalSet) -> float:
        """Loss on a fixed set, with every condition kept."""
        self.model.eval()
        return float(self.loss(eval_set.batch, eval_set.timesteps, eval_set.noise))

    def save(self, path, *, data_dir=None) -> Path:
        stats = self.audio_stats or (None, None)
        return save_checkpoint(
            path,
            self.model,
            stage=self.stage,
            text_encoder=self.text_encoder,
            mean=self.windows.mean,
            std=self.windows.std,
            audio_mean=stats[0],
            audio_std=stats[1],
            data_dir=data_dir,
            step=self.step_count,
            losses=self.losses,
        )


def make_trainer(
    data_dir,
    *,
    stage: str,
    config: MCMConfig | None = None,
    init_checkpoint=None,
    text_encoder: TextEncoder | None = None,
    split: str = "train",
    device: str = "cpu",
    seed: int | None = None,
    allow_missing_text: bool = False,
) -> Trainer:
    """Open the data and build (or load) the model for one stage.

    For ``stage="control"``, ``init_checkpoint`` is a text-stage checkpoint
    (or a control checkpoint to continue); its model sizes win over
    ``config``, whose training settings are used when given.
    """
    if stage not in STAGES:
        raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")
    folder = ConvertedFolder(data_dir)
    payload = None
    if stage == "control":
        if init_checkpoint is None:
            raise ValueError("the control stage starts from a text-stage checkpoint (init_checkpoint)")
        payload = read_checkpoint(init_checkpoint)
        model_config = MCMConfig.from_dict(payload["config"])
        if config is not None:
            training_fields = {
                key: getattr(config, key)
                for key in (
                    "lr", "adam_betas", "weight_decay", "grad_clip", "batch_size_control", "steps_control",
                    "text_drop_prob", "audio_drop_prob", "log_every", "save_every", "seed",
                    "geometry_position_weight", "geometry_velocity_weight", "geometry_foot_weight",
                )
            }
            model_config = model_config.replace(**training_fields)
        config = model_config
    elif config is None:
        raise ValueError("the text stage needs a config")
    if seed is None:
        seed = config.seed

    if text_encoder is None:
        if payload is not None:
            options = dict(payload["text_encoder"])
            name = options.pop("name")
            text_encoder = get_text_encoder(name, **options)
        else:
            text_encoder = get_text_encoder(config.text_encoder, dim=config.hashing_dim, device=device)

    audio_stats = None
    if stage == "control":
        if payload.get("stage") == "control" and payload.get("audio_mean") is not None:
            audio_stats = (payload["audio_mean"].numpy(), payload["audio_std"].numpy())
        else:
            audio_stats = audio_mean_std(folder, folder.split_ids(split))
    windows = MotionWindows(
        folder,
        split=split,
        max_frames=config.max_frames,
        min_frames=config.min_frames,
        unit_length=config.unit_length,
        feat_bias=config.feat_bias,
        audio=stage == "control",
        audio_stats=audio_stats,
        allow_missing_text=allow_missing_text,
    )
    if payload is not None:
        trained_std = payload["std"].numpy()
        if not np.allclose(trained_std, windows.std, rtol=1e-5) or not np.allclose(
            payload["mean"].numpy(), windows.mean, rtol=1e-5, atol=1e-6
        ):
            raise ValueError(
                "the data folder's Mean/Std (with feat_bias) differ from the ones the text stage was trained "
                "with; the control stage must use the same normalisation"
            )

    if stage == "text":
        torch.manual_seed(int(seed))
        model = MCM(config, text_dim=text_encoder.dim)
    else:
        payload = dict(payload, audio_dim=windows.audio_dim, config=config.to_dict())
        torch.manual_seed(int(seed))
        model = build_model(payload)
        if read_stage(payload) == "text":
            model.init_control_from_main()
    return Trainer(
        windows, model, config, text_encoder, stage=stage, device=device, seed=int(seed), audio_stats=audio_stats
    )


def read_stage(payload: dict) -> str:
    return str(payload.get("stage"))


def train(
    data_dir,
    *,
    stage: str,
    out,
    config: MCMConfig | None = None,
    init_checkpoint=None,
    steps: int | None = None,
    text_encoder: TextEncoder | None = None,
    device: str = "cpu",
    seed: int | None = None,
    log: Callable[[str], None] | None = None,
    allow_missing_text: bool = False,
) -> TrainResult:
    """Train one stage and write ``out`` (a checkpoint file).

    Intermediate checkpoints are written to ``out`` every
    ``config.save_every`` steps (atomically), so an interrupted run keeps its
    last save.
    """
    trainer = make_trainer(
        data_dir,
        stage=stage,
        config=config,
        init_checkpoint=init_checkpoint,
        text_encoder=text_encoder,
        device=device,
        seed=seed,
        allow_missing_text=allow_missing_text,
    )
    config = trainer.config
    if steps is None:
        steps = config.steps_text if stage == "text" else config.steps_control
    out = Path(out)
    started = time.perf_counter()
    for step in range(1, int(steps) + 1):
        loss = trainer.step()
        if log is not None and (step % max(config.log_every, 1) == 0 or step == 1 or step == steps):
            window = trainer.losses[-max(config.log_every, 1):]
            log(
                f"[{stage}] step {step}/{steps} loss {loss:.4f} (mean of last {len(window)}: "
                f"{np.mean(window):.4f}) {time.perf_counter() - started:.1f}s"
            )
        if config.save_every and step % config.save_every == 0 and step != steps:
            trainer.save(out, data_dir=data_dir)
    trainer.save(out, data_dir=data_dir)
    return TrainResult(out, list(trainer.losses), trainer)
