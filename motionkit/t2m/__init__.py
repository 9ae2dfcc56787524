"""motionkit.t2m: bridge to the pretrained T2M text/motion evaluator (optional torch).

The evaluator of Guo et al. (CVPR 2022) embeds HumanML3D motions and captions
into a shared 512-d space; :mod:`motionkit.metrics.t2m` scores those embeddings.

- :func:`load_evaluator` -- read ``text_mot_match/model/finest.tar`` plus the
  evaluator's own mean/std (``Comp_v6_KLD01/meta``) into a :class:`T2MEvaluator`
  with :meth:`~T2MEvaluator.embed_motions` and :meth:`~T2MEvaluator.embed_texts`.
- :mod:`motionkit.t2m.text` -- token arrays (GloVe vectors + POS one-hots) for
  the text encoder, numpy only.
- :mod:`motionkit.t2m.networks` -- the torch modules (imported on first use).

Importing this package does not import torch; the functions that need it raise
:class:`motionkit.MissingDependencyError` with an install hint when it is missing.
"""

from .evaluator import (CHECKPOINT_KEYS, EVALUATORS, MAX_MOTION_LENGTH, UNIT_LENGTH, T2MEvaluator, load_evaluator,
                        load_public_evaluator)
from .text import POS_CATEGORIES, encode_captions, encode_tokens, load_word_vectors

__all__ = [
    "T2MEvaluator",
    "load_evaluator",
    "load_public_evaluator",
    "EVALUATORS",
    "CHECKPOINT_KEYS",
    "MAX_MOTION_LENGTH",
    "UNIT_LENGTH",
    "POS_CATEGORIES",
    "encode_tokens",
    "encode_captions",
    "load_word_vectors",
]
