"""Music and speech analysis at the motion frame rate (librosa is imported lazily, on first use).

- :func:`music_beats`: beat frames of a music signal, as the AIST++ dance
  protocols compute them (Bailando, FACT);
- :func:`audio_features`: the 35-d EDGE baseline feature rows the converters
  write to ``audio_features/``; :func:`rows_for_motion` cuts them to a clip;
- :func:`speech_onsets`, :func:`load_speech`: the speech onsets of the co-speech
  beat consistency (EMAGE's BC, 16 kHz).
"""

from .beats import BEAT_VARIANTS, music_beats
from .constants import HOP_LENGTH
from .features import AUDIO_COLUMNS, AUDIO_FEATURE_DIM, AUDIO_RECIPE, audio_features, rows_for_motion
from .onsets import SPEECH_SR, load_speech, speech_onsets

__all__ = [
    "music_beats",
    "BEAT_VARIANTS",
    "audio_features",
    "rows_for_motion",
    "AUDIO_FEATURE_DIM",
    "AUDIO_RECIPE",
    "AUDIO_COLUMNS",
    "HOP_LENGTH",
    "speech_onsets",
    "load_speech",
    "SPEECH_SR",
]
