"""Motion features: the HumanML3D 263-dim representation, resampling, dance features.

Model repositories import these names; they are the package's contract.
"""

from .resample import resample, resampled_length
from .kinetic import kinetic_features
from .geometric import geometric_features
from .beats import aist_music_tempo, kinematic_beats, music_beats

__all__ = [
    "resample",
    "resampled_length",
    "kinetic_features",
    "geometric_features",
    "kinematic_beats",
    "music_beats",
    "aist_music_tempo",
]
