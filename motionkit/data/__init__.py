"""motionkit.data: a numpy-only reader of converted folders (HumanML3D layout).

For model repositories: split lists, Mean/Std normalisation (with the
text-to-motion ``feat_bias`` convention as an option), random windows of up to
196 frames with lengths and padding masks, one caption drawn per item, and the
audio-feature rows of the same frames.  Every random choice comes from an
explicit :class:`numpy.random.Generator`.  See ``docs/data_reader.md``.
"""

from .captions import Caption, parse_caption_line, read_captions
from .folder import HML_FPS, ConvertedFolder
from .normalization import FEAT_BIAS_SLICES, denormalize, normalize, training_std
from .windows import MotionWindows, Window, WindowBatch, audio_mean_std

__all__ = [
    "Caption",
    "ConvertedFolder",
    "FEAT_BIAS_SLICES",
    "HML_FPS",
    "MotionWindows",
    "Window",
    "WindowBatch",
    "audio_mean_std",
    "denormalize",
    "normalize",
    "parse_caption_line",
    "read_captions",
    "training_std",
]
