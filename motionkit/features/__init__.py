"""Motion features: the HumanML3D 263-dim representation, resampling, dance features.

Model repositories import these names; they are the package's contract.
"""

from .resample import resample, resampled_length

__all__ = ["resample", "resampled_length"]
