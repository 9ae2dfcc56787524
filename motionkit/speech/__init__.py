"""motionkit.speech: EMAGE's FGD motion encoder for co-speech evaluation (optional torch).

- :func:`load_fgd_encoder` -- read the user's ``AESKConv_240_100.bin`` (torch
  ``weights_only``, size-limited reader) into an :class:`FGDEncoder` whose
  :meth:`~FGDEncoder.features` gives the 240-d FGD features of a sequence;
- :func:`rotation_6d` -- SMPL-X axis-angle poses -> the encoder's 330-d input;
- :mod:`motionkit.speech.topology` -- the skeleton graph (numpy only);
- :mod:`motionkit.speech.networks` -- the torch modules (imported on first use).

Importing this package does not import torch.
"""

from .encoder import FGD_FRAME_MULTIPLE, FGDEncoder, load_fgd_encoder, rotation_6d

__all__ = ["FGDEncoder", "load_fgd_encoder", "rotation_6d", "FGD_FRAME_MULTIPLE"]
