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

import json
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
from .model import MCM, new_model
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


def item_generator(seed: int, position: int) -> np.random.Generator:
    """The random source of one training item: its window, timestep, noise and drops.

    Keyed by the item's position in the global stream, so the items of a step
    are the same whatever the number of processes or micro-batches.
    """
    return np.random.default_rng([int(seed), int(position)])


class GlobalOrder:
    """Which clip sits at each position of the training stream (the distributed sampler).

    The stream is the concatenation of seeded permutations of the clips (one
    per epoch).  Step ``s`` uses positions ``[s G, (s + 1) G)`` of the global
    batch ``G``; process ``rank`` of ``world`` takes micro-batch ``m`` of
    ``accum`` as the contiguous slice ``s G + (m world + rank) b + [0, b)``
    with ``b = G / (world accum)``.  Unlike ``torch.utils.data.DistributedSampler``,
    whose shard depends on the world size, the global batch of every step is
    fixed by the seed alone, so a run on 2 GPUs equals a run on 1 with the same
    global batch, and the data-order state is just the step count.
    """

    def __init__(self, num_clips: int, seed: int):
        self.num_clips = int(num_clips)
        self.seed = int(seed)
        self._epoch = -1
        self._permutation = None

    def clip(self, position: int) -> int:
        epoch, offset = divmod(int(position), self.num_clips)
        if epoch != self._epoch:
            self._permutation = np.random.default_rng([self.seed, 1 << 30, epoch]).permutation(self.num_clips)
            self._epoch = epoch
        return int(self._permutation[offset])


class DenoiserLoss(torch.nn.Module):
    """The training loss as one module (what DistributedDataParallel wraps).

    ``forward`` returns a dict of per-batch scalars whose ``"loss"`` is
    optimised; :func:`loss_terms` computes it, so an extra term is one line there.
    """

    def __init__(self, model: MCM, diffusion: GaussianDiffusion, geometry: GeometryLoss | None = None):
        super().__init__()
        self.model = model
        self.diffusion = diffusion
        self.geometry = geometry

    def forward(self, tensors: dict, text_tokens, timesteps, noise, text_keep=None, audio_keep=None) -> dict:
        return loss_terms(self.model, self.diffusion, tensors, text_tokens, timesteps, noise,
                          text_keep=text_keep, audio_keep=audio_keep, geometry=self.geometry)


def loss_terms(model: MCM, diffusion: GaussianDiffusion, tensors: dict, text_tokens, timesteps, noise, *,
               text_keep=None, audio_keep=None, geometry: GeometryLoss | None = None) -> dict:
    """``{"loss": total, "x0_mse": masked x0 MSE}`` of one batch (means over the items).

    With a :class:`~mcm.geometry_loss.GeometryLoss`, its weighted sum is added to
    ``"loss"`` and its unweighted terms are returned as ``"geometry_{name}"``.
    """
    text = model.encode_text(text_tokens, keep=text_keep)
    predictions = {}

    def model_fn(x_t, t):
        predictions["x0"] = model(x_t, t, text, valid=tensors["valid"], audio=tensors["audio"], audio_keep=audio_keep)
        return predictions["x0"]

    x0_mse = diffusion.training_loss(model_fn, tensors["motion"], timesteps, noise, valid=tensors["valid"]).mean()
    terms = {"loss": x0_mse, "x0_mse": x0_mse}
    if geometry is not None:
        weighted = geometry.terms(predictions["x0"], tensors["motion"], tensors["valid"])
        terms["loss"] = x0_mse + sum(geometry.weights[name] * weighted[name] for name in weighted)
        terms.update({f"geometry_{name}": value for name, value in weighted.items()})
    return terms


class Trainer:
    """One stage of training: batches, loss, optimiser step, checkpoint.

    Parameters
    ----------
    windows : motionkit.data.MotionWindows
        Training windows (with audio for the control stage).
    model : MCM
    config : MCMConfig
        Training settings (lr, *global* batch sizes, drop probabilities,
        ``precision``, ``grad_accum``...).
    text_encoder : TextEncoder
    stage : {"text", "control"}
    device : str
    seed : int
        Seeds the data order and every item's window, timestep, noise and drops.
    audio_stats : (mean, std), optional
        Stored in the checkpoint (the windows already apply them).
    distributed : bool
        Wrap the loss in DistributedDataParallel over the initialised default
        process group (``torch.distributed``); each process computes its
        shard of the global batch.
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
        distributed: bool = False,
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
        self.seed = int(seed)
        self.audio_stats = audio_stats
        self.diffusion = GaussianDiffusion(
            config.diffusion_steps, beta_start=config.beta_start, beta_end=config.beta_end
        )
        self.parameters = parameters
        self.optimizer = torch.optim.AdamW(
            parameters, lr=config.lr, betas=tuple(config.adam_betas), weight_decay=config.weight_decay
        )
        self.rank, self.world_size = 0, 1
        self.loss_module = DenoiserLoss(
            self.model, self.diffusion, geometry=GeometryLoss.from_config(config, windows.mean, windows.std)
        )
        self.geometry_terms: dict = {}  # the last batch's unweighted geometric terms
        self.train_module = self.loss_module
        if distributed:
            import torch.distributed as dist

            self.rank, self.world_size = dist.get_rank(), dist.get_world_size()
            device_ids = [torch.device(device).index] if str(device).startswith("cuda") else None
            self.train_module = torch.nn.parallel.DistributedDataParallel(self.loss_module, device_ids=device_ids)
        self.micro_batch = _micro_batch(self.batch_size, self.world_size, int(config.grad_accum))
        self.order = GlobalOrder(len(windows), self.seed)
        self.scaler = _grad_scaler(config.precision, device)
        self.step_count = 0
        self.losses: list[float] = []

    @property
    def geometry(self) -> GeometryLoss | None:
        """The optional geometric loss (``None`` unless a ``geometry_*_weight`` is set)."""
        return self.loss_module.geometry

    @geometry.setter
    def geometry(self, value: GeometryLoss | None) -> None:
        self.loss_module.geometry = value

    @property
    def batch_size(self) -> int:
        """The global batch of one optimiser step (all processes and micro-batches)."""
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
        """Mean masked x0 MSE of a batch (a dict from ``MotionWindows.batch``), on this process only."""
        return self._loss_dict(self.loss_module, batch, timesteps, noise, text_keep, audio_keep)["loss"]

    def _loss_dict(self, module, batch, timesteps, noise, text_keep=None, audio_keep=None) -> dict:
        tensors = self._tensors(batch)
        tokens = self.text_encoder(tensors["caption"]).to(self.device)
        keep = [None if k is None else k.to(self.device) for k in (text_keep, audio_keep)]
        with _autocast(self.config.precision, self.device):
            terms = module(tensors, tokens, timesteps.to(self.device), noise.to(self.device), *keep)
        prefix = "geometry_"
        self.geometry_terms.update({k[len(prefix):]: float(v.detach()) for k, v in terms.items() if k.startswith(prefix)})
        return {name: value.float() for name, value in terms.items()}

    def micro_batch_items(self, step: int, micro: int) -> dict:
        """This process's items of micro-batch ``micro`` of optimiser step ``step`` (0-based)."""
        first = step * self.batch_size + (micro * self.world_size + self.rank) * self.micro_batch
        items, timesteps, noise, text_keep, audio_keep = [], [], [], [], []
        for position in range(first, first + self.micro_batch):
            rng = item_generator(self.seed, position)
            items.append(self.windows.item(self.order.clip(position), rng))
            timesteps.append(int(rng.integers(0, self.diffusion.num_steps)))
            noise.append(rng.standard_normal((self.windows.max_frames, self.config.nfeats), dtype=np.float32))
            text_keep.append(rng.random() >= self.config.text_drop_prob)
            audio_keep.append(rng.random() >= self.config.audio_drop_prob)
        batch = _collate(items, self.windows.with_audio)
        keep_audio = None
        if self.stage == "control" and self.config.audio_drop_prob > 0:
            keep_audio = torch.tensor(audio_keep)
        return {
            "batch": batch,
            "timesteps": torch.tensor(timesteps, dtype=torch.long),
            "noise": torch.from_numpy(np.stack(noise)),
            "text_keep": torch.tensor(text_keep),
            "audio_keep": keep_audio,
        }

    def step(self) -> float:
        """One optimiser step on the next global batch; returns its loss (this process's shard)."""
        self.model.train()
        accum = int(self.config.grad_accum)
        self.optimizer.zero_grad(set_to_none=True)
        total = 0.0
        for micro in range(accum):
            draw = self.micro_batch_items(self.step_count, micro)
            last = micro == accum - 1
            sync = self.train_module.no_sync() if (self.world_size > 1 and not last) else _nothing()
            with sync:
                terms = self._loss_dict(self.train_module, draw["batch"], draw["timesteps"], draw["noise"],
                                        draw["text_keep"], draw["audio_keep"])
                self.scaler.scale(terms["loss"] / accum).backward()
            total += float(terms["loss"].detach()) / accum
        self.scaler.unscale_(self.optimizer)
        if self.config.grad_clip and self.config.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.parameters, self.config.grad_clip)
        self.scaler.step(self.optimizer)
        self.scaler.update()
        self.step_count += 1
        self.losses.append(total)
        return total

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

    def training_state(self) -> dict:
        """What ``--resume`` needs beyond the weights: optimiser, scaler, step, seed."""
        return {
            "optimizer": self.optimizer.state_dict(),
            "scaler": self.scaler.state_dict(),
            "step": self.step_count,
            "seed": self.seed,
            "losses": list(self.losses),
        }

    def load_training_state(self, state: dict) -> None:
        """Continue where :meth:`training_state` was taken (same data order, optimiser moments).

        Raises
        ------
        ValueError
            The state does not fit this model and optimiser (another config,
            a damaged checkpoint).
        """
        try:
            self.optimizer.load_state_dict(state["optimizer"])
            if state.get("scaler"):
                self.scaler.load_state_dict(state["scaler"])
        except (KeyError, TypeError, ValueError, RuntimeError, AttributeError, IndexError) as error:
            detail = " ".join(str(error).split())[:200]
            raise ValueError(f"the checkpoint's training state does not fit this model ({type(error).__name__}: "
                             f"{detail})") from None
        self.step_count = int(state["step"])
        self.seed = int(state["seed"])
        self.order = GlobalOrder(len(self.windows), self.seed)
        self.losses = [float(v) for v in state.get("losses", [])]

    def save(self, path, *, data_dir=None) -> Path | None:
        """Write a checkpoint (with the training state); only process 0 writes."""
        if self.rank != 0:
            return None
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
            training_state=self.training_state(),
        )


def _micro_batch(batch: int, world: int, accum: int) -> int:
    if batch % (world * accum):
        raise ValueError(
            f"the global batch {batch} must be divisible by processes x grad_accum = {world} x {accum}"
        )
    return batch // (world * accum)


def _collate(items: list, with_audio: bool) -> dict:
    return {
        "motion": np.stack([item["motion"] for item in items]),
        "mask": np.stack([item["mask"] for item in items]),
        "audio": np.stack([item["audio"] for item in items]) if with_audio else None,
        "caption": [item["caption"] for item in items],
        "id": [item["id"] for item in items],
    }


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _autocast(precision: str, device):
    if precision == "fp32":
        return _nothing()
    dtype = torch.bfloat16 if precision == "bf16" else torch.float16
    return torch.autocast(device_type=torch.device(device).type, dtype=dtype)


def _grad_scaler(precision: str, device):
    """A real scaler for fp16 on CUDA; otherwise a disabled one (a pass-through)."""
    kind = torch.device(device).type
    return torch.amp.GradScaler(kind, enabled=precision == "fp16" and kind == "cuda")


#: Training settings a control stage takes from ``config`` over its init checkpoint's.
TRAINING_FIELDS = (
    "lr", "adam_betas", "weight_decay", "grad_clip", "batch_size_control", "steps_control",
    "text_drop_prob", "audio_drop_prob", "log_every", "save_every", "seed", "precision", "grad_accum",
    "single_branch", "geometry_position_weight", "geometry_velocity_weight", "geometry_foot_weight",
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
    distributed: bool = False,
    resume=None,
) -> Trainer:
    """Open the data and build (or load) the model for one stage.

    For ``stage="control"``, ``init_checkpoint`` is a text-stage checkpoint
    (or a control checkpoint to continue); its model sizes win over
    ``config``, whose training settings are used when given
    (:data:`TRAINING_FIELDS`, ``single_branch`` included).

    ``resume`` is a checkpoint written by :meth:`Trainer.save`: its weights,
    config, optimiser state, seed and step are restored, so the run goes on
    exactly where it stopped (``init_checkpoint`` and ``config`` are ignored).
    """
    if stage not in STAGES:
        raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")
    folder = ConvertedFolder(data_dir)
    payload = None
    if resume is not None:
        payload = read_checkpoint(resume)
        if payload.get("training_state") is None or read_stage(payload) != stage:
            raise ValueError(f"{resume} is not a {stage}-stage checkpoint with a training state (written by mcm train)")
        config = MCMConfig.from_dict(payload["config"])
    elif stage == "control":
        if init_checkpoint is None:
            raise ValueError("the control stage starts from a text-stage checkpoint (init_checkpoint)")
        payload = read_checkpoint(init_checkpoint)
        model_config = MCMConfig.from_dict(payload["config"])
        if config is not None:
            model_config = model_config.replace(**{key: getattr(config, key) for key in TRAINING_FIELDS})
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
        _check_normalisation(payload, windows)

    torch.manual_seed(int(seed))
    if stage == "text" and resume is None:
        model = new_model(config, text_dim=text_encoder.dim)
    elif stage == "text":
        model = build_model(payload)
    else:
        payload = dict(payload, audio_dim=windows.audio_dim, config=config.to_dict())
        model = build_model(payload)
        if read_stage(payload) == "text" and not model.single_branch:
            model.init_control_from_main()
    trainer = Trainer(
        windows, model, config, text_encoder, stage=stage, device=device, seed=int(seed),
        audio_stats=audio_stats, distributed=distributed,
    )
    if resume is not None:
        trainer.load_training_state(payload["training_state"])
    return trainer


def _check_normalisation(payload: dict, windows: MotionWindows) -> None:
    if not np.allclose(payload["std"].numpy(), windows.std, rtol=1e-5) or not np.allclose(
        payload["mean"].numpy(), windows.mean, rtol=1e-5, atol=1e-6
    ):
        raise ValueError(
            "the data folder's Mean/Std (with feat_bias) differ from the ones the text stage was trained "
            "with; the control stage must use the same normalisation"
        )


def read_stage(payload: dict) -> str:
    return str(payload.get("stage"))


class JsonLinesLog:
    """Training log, one JSON object per line (step, loss, lr, steps/s, ...); appends on resume."""

    def __init__(self, path):
        self.path = None if path is None else Path(path)

    def write(self, record: dict) -> None:
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.is_symlink():
            raise ValueError(f"refusing to write the training log through the symlink {self.path}")
        try:
            with open(self.path, "a", encoding="utf-8") as handle:
                handle.write(json.dumps(record) + "\n")
        except OSError as error:  # a full disk: one line naming the file
            from motionkit.io import OutputFileError

            raise OutputFileError(error.errno, f"cannot write {self.path}: {error.strerror or error}") from None


def distributed_context(device: str) -> tuple[bool, str]:
    """Join the ``torchrun`` process group when its environment is set.

    Returns ``(distributed, device)``: NCCL and ``cuda:LOCAL_RANK`` on CUDA
    machines, gloo on the CPU.
    """
    import os

    if int(os.environ.get("WORLD_SIZE", "1")) <= 1:
        return False, device
    import torch.distributed as dist

    if str(device).startswith("cuda"):
        local = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(local)
        device = f"cuda:{local}"
    if not dist.is_initialized():
        dist.init_process_group("nccl" if str(device).startswith("cuda") else "gloo")
    return True, device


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
    resume=None,
    log_path=None,
) -> TrainResult:
    """Train one stage and write ``out`` (a checkpoint file).

    Under ``torchrun`` (``WORLD_SIZE`` > 1) every process trains its shard
    of the global batch through DistributedDataParallel and process 0 alone
    writes.  A checkpoint (with the optimiser and data-order state, so
    ``resume=out`` continues exactly) is written to ``out`` every
    ``config.save_every`` steps (atomically) and at the end; ``steps`` is the
    total step count, resumed steps included.  ``log_path`` receives a
    JSON-lines record every ``config.log_every`` steps.
    """
    distributed, device = distributed_context(device)
    trainer = make_trainer(
        data_dir, stage=stage, config=config, init_checkpoint=init_checkpoint, text_encoder=text_encoder,
        device=device, seed=seed, allow_missing_text=allow_missing_text, distributed=distributed, resume=resume,
    )
    config = trainer.config
    if steps is None:
        steps = config.steps_text if stage == "text" else config.steps_control
    out = Path(out)
    journal = JsonLinesLog(log_path if trainer.rank == 0 else None)
    every = max(config.log_every, 1)
    started, done_at_start = time.perf_counter(), trainer.step_count
    last_time, last_step = started, trainer.step_count
    while trainer.step_count < int(steps):
        loss = trainer.step()
        step = trainer.step_count
        if step % every == 0 or step == done_at_start + 1 or step == steps:
            now = time.perf_counter()
            rate = (step - last_step) / max(now - last_time, 1e-9)
            last_time, last_step = now, step
            window = trainer.losses[-every:]
            journal.write({"step": step, "loss": loss, "loss_mean": float(np.mean(window)),
                           "lr": trainer.optimizer.param_groups[0]["lr"], "steps_per_s": rate,
                           "elapsed_s": now - started, "stage": stage, "processes": trainer.world_size})
            if log is not None and trainer.rank == 0:
                log(f"[{stage}] step {step}/{steps} loss {loss:.4f} (mean of last {len(window)}: "
                    f"{np.mean(window):.4f}) {now - started:.1f}s {rate:.2f} steps/s")
        if config.save_every and step % config.save_every == 0 and step != steps:
            trainer.save(out, data_dir=data_dir)
    trainer.save(out, data_dir=data_dir)
    return TrainResult(out, list(trainer.losses), trainer)
