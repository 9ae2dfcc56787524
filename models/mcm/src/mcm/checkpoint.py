"""Checkpoints: weights plus everything needed to sample without the data folder.

A checkpoint is a ``torch.save`` dict of tensors and plain Python values (it
loads with ``weights_only=True``):

``format``            "mcm-checkpoint/1"
``stage``             "text" or "control"
``config``            :meth:`MCMConfig.to_dict`
``state_dict``        MCM weights (no text-encoder weights)
``text_encoder``      encoder description (name, dim, ...)
``audio_dim``         width of the audio rows, or None
``mean``, ``std``     (263,) the normalisation the model was trained in
                      (``std`` includes ``feat_bias``)
``audio_mean``, ``audio_std``  (A,) audio-row normalisation, or None
``data_dir``, ``step``, ``losses``  provenance
``training_state``    optimiser, gradient-scaler, step and seed (``mcm train --resume``), or None
``motionkit_version``, ``mcm_version``, ``torch_version``
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from motionkit import ParameterError
from motionkit.io import atomic_write, open_regular_file

from .config import MCMConfig
from .diffusion import GaussianDiffusion
from .model import MCM, CONTROL_PREFIXES, new_model
from .text import TextEncoder, get_text_encoder

FORMAT = "mcm-checkpoint/1"


def _versions() -> dict:
    import motionkit

    from . import __version__

    return {
        "motionkit_version": motionkit.__version__,
        "mcm_version": __version__,
        "torch_version": str(torch.__version__),
    }


def _tensor(array):
    return None if array is None else torch.as_tensor(np.asarray(array, dtype=np.float32))


def save_checkpoint(
    path,
    model: MCM,
    *,
    stage: str,
    text_encoder: TextEncoder,
    mean,
    std,
    audio_mean=None,
    audio_std=None,
    data_dir=None,
    step: int = 0,
    losses=(),
    training_state: dict | None = None,
) -> Path:
    """Write a checkpoint atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    payload = {
        "format": FORMAT,
        "stage": stage,
        "config": model.config.to_dict(),
        "state_dict": {key: value.detach().cpu() for key, value in model.state_dict().items()},
        "text_encoder": text_encoder.describe(),
        "text_dim": model.text_dim,
        "audio_dim": model.audio_dim,
        "mean": _tensor(mean),
        "std": _tensor(std),
        "audio_mean": _tensor(audio_mean),
        "audio_std": _tensor(audio_std),
        "data_dir": None if data_dir is None else str(data_dir),
        "step": int(step),
        "losses": [float(loss) for loss in losses],
        "training_state": training_state,
        **_versions(),
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    # motionkit's atomic writer: temporary file + fsync + rename, and a full disk (or any
    # write error) is one OutputFileError line naming the file, not a traceback.
    atomic_write(path, lambda handle: handle.write(buffer.getbuffer()))
    return path


def read_checkpoint(path) -> dict:
    """Load a checkpoint dict (tensors on the CPU); refuses other files.

    The file must be a regular file within ``MOTIONKIT_MAX_INPUT_BYTES``
    (:func:`motionkit.io.open_regular_file`: a FIFO cannot hang the load);
    it is unpickled with ``weights_only=True`` and its entries are checked
    (:func:`checked_payload`).

    Raises
    ------
    FileNotFoundError
        No such file.
    motionkit.ParameterError
        Anything else: a special file, over the limit, not a torch archive,
        not an MCM checkpoint, entries of the wrong type.
    """
    path = Path(path)
    if not os.path.lexists(path):
        raise FileNotFoundError(f"checkpoint {path} not found")
    try:
        with open_regular_file(path) as handle:
            payload = torch.load(handle, map_location="cpu", weights_only=True)
    except (ParameterError, FileNotFoundError):
        raise
    except Exception as error:  # truncated file, not a torch archive, unsafe pickle, ...
        raise ParameterError(f"{path} is not a readable MCM checkpoint ({type(error).__name__})") from error
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ParameterError(f"{path} is not an MCM checkpoint (expected format {FORMAT!r})")
    return checked_payload(payload, path)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def checked_payload(payload: dict, path) -> dict:
    """``payload`` if its entries have the types :func:`save_checkpoint` writes, else a one-line error.

    A checkpoint is an input like any other: ``weights_only`` keeps code out,
    this keeps an ``AttributeError`` deep in the training loop out.
    """
    def bad(what: str):
        raise ParameterError(f"{path} is not a valid MCM checkpoint: {what}")

    if payload.get("stage") not in ("text", "control"):
        bad(f"stage {payload.get('stage')!r}")
    if not isinstance(payload.get("config"), dict):
        bad("config is not a dict")
    state = payload.get("state_dict")
    if not isinstance(state, dict) or not all(isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()):
        bad("state_dict is not a dict of tensors")
    if not _is_int(payload.get("text_dim")) or payload["text_dim"] < 1:
        bad(f"text_dim {payload.get('text_dim')!r}")
    if payload.get("audio_dim") is not None and (not _is_int(payload["audio_dim"]) or payload["audio_dim"] < 1):
        bad(f"audio_dim {payload.get('audio_dim')!r}")
    encoder = payload.get("text_encoder")
    if not isinstance(encoder, dict) or not isinstance(encoder.get("name"), str):
        bad("text_encoder is not a description with a name")
    for name in ("mean", "std"):
        value = payload.get(name)
        if not isinstance(value, torch.Tensor) or value.ndim != 1 or not bool(torch.isfinite(value).all()):
            bad(f"{name} is not a finite vector")
    for name in ("audio_mean", "audio_std"):
        if payload.get(name) is not None and not isinstance(payload[name], torch.Tensor):
            bad(f"{name} is not a tensor")
    _check_training_state(payload.get("training_state"), bad)
    return payload


def _check_training_state(state, bad) -> None:
    if state is None:
        return
    if not isinstance(state, dict) or not isinstance(state.get("optimizer"), dict):
        bad("training_state is not a dict with an optimizer state")
    if not _is_int(state.get("step")) or state["step"] < 0 or not _is_int(state.get("seed")) or state["seed"] < 0:
        bad(f"training_state step / seed {state.get('step')!r} / {state.get('seed')!r}")
    losses = state.get("losses", [])
    if not isinstance(losses, list) or not all(isinstance(v, (int, float)) for v in losses):
        bad("training_state losses is not a list of numbers")


@dataclass
class LoadedModel:
    """A model rebuilt from a checkpoint, ready to sample."""

    model: MCM
    diffusion: GaussianDiffusion
    text_encoder: TextEncoder
    meta: dict

    @property
    def config(self) -> MCMConfig:
        return self.model.config


def build_model(payload: dict, *, with_control: bool | None = None) -> MCM:
    """An MCM with the checkpoint's config and weights.

    ``with_control=True`` on a text-stage checkpoint needs ``audio_dim`` in
    the payload override and leaves the control parts fresh (zero bridges);
    call :meth:`MCM.init_control_from_main` afterwards.
    """
    config = MCMConfig.from_dict(payload["config"])
    audio_dim = payload.get("audio_dim")
    if with_control is False:
        audio_dim = None
    model = new_model(config, text_dim=int(payload["text_dim"]), audio_dim=audio_dim)
    state = payload["state_dict"]
    try:
        missing, unexpected = model.load_state_dict(state, strict=False)
    except RuntimeError as error:  # "size mismatch for ...": weights of another config
        detail = " ".join(str(error).split())
        raise ValueError(f"checkpoint weights do not fit its config ({detail[:300]})") from None
    missing_main = [key for key in missing if not key.startswith(CONTROL_PREFIXES)]
    if missing_main or unexpected:
        raise ValueError(f"checkpoint does not match the model: missing {missing_main}, unexpected {unexpected}")
    if missing and payload.get("stage") == "control":
        raise ValueError(f"control checkpoint lacks control weights: {missing[:5]}...")
    return model


def load_checkpoint(path, *, device: str = "cpu", text_encoder: TextEncoder | None = None, **encoder_options) -> LoadedModel:
    """Rebuild model, diffusion and text encoder from a checkpoint file.

    Parameters
    ----------
    path : str or pathlib.Path
    device : str
    text_encoder : TextEncoder, optional
        Overrides the recorded encoder (it must have the recorded width).
    encoder_options
        Passed to :func:`mcm.text.get_text_encoder` (e.g. ``pretrained=`` for CLIP).
    """
    payload = read_checkpoint(path)
    model = build_model(payload).to(device).eval()
    description = dict(payload["text_encoder"])
    if text_encoder is None:
        options = {**description, **encoder_options}
        name = options.pop("name")
        text_encoder = get_text_encoder(name, **options)
    if text_encoder.dim != model.text_dim:
        raise ValueError(f"text encoder width {text_encoder.dim} differs from the checkpoint's {model.text_dim}")
    config = model.config
    diffusion = GaussianDiffusion(config.diffusion_steps, beta_start=config.beta_start, beta_end=config.beta_end)
    meta = {key: value for key, value in payload.items() if key != "state_dict"}
    return LoadedModel(model, diffusion, text_encoder, meta)
