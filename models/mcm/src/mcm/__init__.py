"""mcm: a thin MCM (multi-condition motion synthesis) package on motionkit's arrays.

- :class:`MCM` -- MWNet main branch and a ControlNet-style audio branch
  (:mod:`mcm.model`, :mod:`mcm.layers`).
- :class:`GaussianDiffusion` -- linear schedule, x0 prediction, masked MSE,
  DDPM and DDIM (:mod:`mcm.diffusion`).
- Text encoders behind one interface (:mod:`mcm.text`).
- :func:`train`, :func:`make_trainer` (:mod:`mcm.train`) and :func:`generate`
  (:mod:`mcm.sample`); the ``mcm`` console script (:mod:`mcm.cli`).

Importing :mod:`mcm` imports torch, never the text encoders' libraries.
"""

__version__ = "0.1.0"

from .checkpoint import LoadedModel, load_checkpoint, read_checkpoint, save_checkpoint  # noqa: E402
from .config import MCMConfig, load_config, preset_names  # noqa: E402
from .diffusion import GaussianDiffusion, linear_betas, masked_mse  # noqa: E402
from .model import MCM, TextMemory, timestep_embedding  # noqa: E402
from .sample import generate, guided_model_fn, load_audio_rows  # noqa: E402
from .text import (  # noqa: E402
    HashingTextEncoder,
    MiniLMTextEncoder,
    OpenCLIPTextEncoder,
    TextEncoder,
    TextTokens,
    get_text_encoder,
)
from .train import Trainer, make_trainer, train  # noqa: E402

__all__ = [
    "GaussianDiffusion",
    "HashingTextEncoder",
    "LoadedModel",
    "MCM",
    "MCMConfig",
    "MiniLMTextEncoder",
    "OpenCLIPTextEncoder",
    "TextEncoder",
    "TextMemory",
    "TextTokens",
    "Trainer",
    "__version__",
    "generate",
    "get_text_encoder",
    "guided_model_fn",
    "linear_betas",
    "load_audio_rows",
    "load_checkpoint",
    "load_config",
    "make_trainer",
    "masked_mse",
    "preset_names",
    "read_checkpoint",
    "save_checkpoint",
    "timestep_embedding",
    "train",
]
