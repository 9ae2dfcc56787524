"""Dataset converters: AIST++ and BEAT2 -> HumanML3D-layout folders (see docs/converters.md).

- :func:`aist_conversion`, :func:`beat_conversion` scan a dataset folder and
  describe the job; :func:`run_conversion` runs it (process pool, resumable).
- :func:`audio_features`: the 35-d librosa recipe at the motion frame rate.
- :func:`make_aist_corpus`: a synthetic AIST++-layout corpus (demo, tests).
"""

from .aistpp import aist_conversion, music_bpm, parse_sequence_name
from .audio import AUDIO_FEATURE_DIM, AUDIO_RECIPE, audio_features
from .beat2 import beat_conversion
from .demo import make_aist_corpus, synthesize_dance
from .runner import Conversion, InputError, OutputFolderError, run_conversion

__all__ = [
    "aist_conversion",
    "beat_conversion",
    "run_conversion",
    "Conversion",
    "InputError",
    "OutputFolderError",
    "audio_features",
    "AUDIO_FEATURE_DIM",
    "AUDIO_RECIPE",
    "make_aist_corpus",
    "synthesize_dance",
    "music_bpm",
    "parse_sequence_name",
]
