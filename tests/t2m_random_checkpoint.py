"""Random evaluator weights with the layout of the public T2M checkpoint (test helper).

The layout (state-dict keys and shapes of ``movement_encoder``, ``text_encoder``
and ``motion_encoder`` in ``text_mot_match/model/finest.tar``) is stored in
``tests/data/t2m/evaluator_layout.json``, read from the reference modules.  The
weights come from the legacy ``numpy.random.RandomState``, whose stream numpy
keeps frozen, so the same checkpoint is rebuilt on every machine.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

LAYOUT_PATH = Path(__file__).resolve().parent / "data" / "t2m" / "evaluator_layout.json"


def load_layout(path=LAYOUT_PATH) -> dict:
    with open(path) as handle:
        return json.load(handle)


def random_state_arrays(layout: dict, seed: int) -> dict:
    """``{submodule: {key: float32 array}}`` with fan-in scaled normal weights."""
    source = np.random.RandomState(seed)
    state = {}
    for module in ("movement_encoder", "text_encoder", "motion_encoder"):
        arrays = {}
        for key, shape in layout[module]:
            values = source.standard_normal(shape)
            if key == "hidden":
                values = 0.5 * values  # learned initial GRU state
            elif key == "output_net.1.weight":
                values = 1.0 + 0.1 * values  # LayerNorm gain
            elif len(shape) >= 2:
                values = values / np.sqrt(np.prod(shape[1:]))
            else:
                values = 0.1 * values
            arrays[key] = values.astype(np.float32)
        state[module] = arrays
    return state


def random_checkpoint(layout: dict, seed: int) -> dict:
    """A dict shaped like ``finest.tar`` (torch tensors), for ``torch.save``."""
    import torch

    state = random_state_arrays(layout, seed)
    checkpoint = {
        module: {key: torch.from_numpy(value) for key, value in arrays.items()}
        for module, arrays in state.items()
    }
    checkpoint.update(epoch=0, iter=0)
    return checkpoint
