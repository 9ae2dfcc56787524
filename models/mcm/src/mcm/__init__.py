"""mcm: a thin MCM (multi-condition motion synthesis) package on motionkit's arrays.

- :class:`MCM` -- MWNet main branch and a ControlNet-style audio branch
  (:mod:`mcm.model`, :mod:`mcm.layers`).
- :class:`GaussianDiffusion` -- linear schedule, x0 prediction, masked MSE,
  DDPM and DDIM (:mod:`mcm.diffusion`).
- Text encoders behind one interface (:mod:`mcm.text`).
- :func:`train`, :func:`make_trainer` (:mod:`mcm.train`: DDP, autocast, gradient
  accumulation, resume) and :func:`generate` (:mod:`mcm.sample`; any length through
  :mod:`mcm.longform`'s in-painted overlapping windows); the ``mcm`` console script
  (:mod:`mcm.cli`).
- The paper's evaluations: :mod:`mcm.eval_aist` (music-to-dance, Bailando protocol) and
  :mod:`mcm.eval_t2m` (text-to-motion, T2M protocol).

Importing :mod:`mcm` imports torch, never the text encoders' libraries.
"""

__version__ = "0.1.0"

from .checkpoint import LoadedModel, load_checkpoint, read_checkpoint, save_checkpoint  # noqa: E402
from .config import MCMConfig, load_config, preset_names  # noqa: E402
from .diffusion import GaussianDiffusion, linear_betas, masked_mse  # noqa: E402
from .longform import WindowPlan, plan_windows  # noqa: E402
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
    "WindowPlan",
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
    "plan_windows",
    "preset_names",
    "read_checkpoint",
    "save_checkpoint",
    "timestep_embedding",
    "train",
]
