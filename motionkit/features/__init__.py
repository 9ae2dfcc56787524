"""Motion features: the HumanML3D 263-dim representation, resampling, dance features.

Model repositories import these names; they are the package's contract.
"""

from .humanml3d import (
    VARIANTS,
    canonical_positions,
    features_to_joints,
    foot_contacts,
    hml263_to_joints,
    joints_to_features,
    joints_to_hml263,
    mean_std,
    recover_root,
)
from .layout import HML263_DIM, HML263_LAYOUT, body_channels, layout, split_features, split_hml263
from .resample import resample, resampled_length
from .kinetic import kinetic_features
from .geometric import geometric_features
from .beats import aist_music_tempo, kinematic_beats, music_beats

__all__ = [
    "joints_to_hml263",
    "hml263_to_joints",
    "joints_to_features",
    "features_to_joints",
    "layout",
    "split_features",
    "body_channels",
    "mean_std",
    "canonical_positions",
    "recover_root",
    "foot_contacts",
    "VARIANTS",
    "HML263_LAYOUT",
    "HML263_DIM",
    "split_hml263",
    "resample",
    "resampled_length",
    "kinetic_features",
    "geometric_features",
    "kinematic_beats",
    "music_beats",
    "aist_music_tempo",
]
