"""Random FGD-encoder weights with the layout of EMAGE's ``AESKConv_240_100.bin`` (test helper).

The layout (every state-dict key and shape of the reference ``VAESKConv``, decoder
included) is stored in ``tests/data/speech/encoder_layout.json``, read from the
reference module.  Every learned entry is drawn from a legacy
``numpy.random.RandomState`` seeded by the key's CRC-32 (a frozen stream, and
independent of the key order); the fixed masks and pooling matrices are the
ones the SMPL-X tree gives (taken from ``fixed``).  The same weights were
written for the reference run that produced ``encoder_reference.npz``.
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import numpy as np

LAYOUT_PATH = Path(__file__).resolve().parent / "data" / "speech" / "encoder_layout.json"
SEED = 24


def load_layout(path=LAYOUT_PATH) -> dict:
    with open(path) as handle:
        return {key: tuple(shape) for key, shape in json.load(handle)}


def is_fixed(key: str) -> bool:
    """Masks and pooling matrices: not learned, rebuilt from the skeleton."""
    return key.endswith(".mask") or (".common." in key and key.endswith(".weight"))


def random_state(layout: dict, fixed: dict, seed: int = SEED) -> dict:
    """``{key: float32 array}`` for every key of ``layout``; ``fixed`` supplies the mask / pooling entries."""
    state = {}
    for key, shape in layout.items():
        if is_fixed(key):
            state[key] = np.asarray(fixed[key], dtype=np.float32)
            continue
        source = np.random.RandomState((zlib.crc32(key.encode()) + seed) % 2**32)
        values = source.standard_normal(shape)
        if key.endswith("residual.1.weight"):
            values = 1.0 + 0.1 * values  # GroupNorm gain
        elif len(shape) == 1:
            values = 0.1 * values
        else:
            values = values / np.sqrt(np.prod(shape[1:]))
        state[key] = values.astype(np.float32)
    return state
