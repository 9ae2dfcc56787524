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

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from motionkit import ParameterError

from .config import MCMConfig
from .diffusion import GaussianDiffusion
from .model import MCM, CONTROL_PREFIXES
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
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        torch.save(payload, tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read_checkpoint(path) -> dict:
    """Load a checkpoint dict (tensors on the CPU); refuses other files."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} not found")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # truncated file, not a torch archive, unsafe pickle, ...
        raise ParameterError(f"{path} is not a readable MCM checkpoint ({type(error).__name__})") from error
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ParameterError(f"{path} is not an MCM checkpoint (expected format {FORMAT!r})")
    return payload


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
    model = MCM(config, text_dim=int(payload["text_dim"]), audio_dim=audio_dim)
    state = payload["state_dict"]
    missing, unexpected = model.load_state_dict(state, strict=False)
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
