"""Mean/Std z-normalisation of HumanML3D 263-dim features.

The converted folder's ``Mean.npy`` / ``Std.npy`` are the dataset statistics
(HumanML3D ``cal_mean_variance`` convention).  Text-to-motion style training
additionally divides the std of the root channels ``[0:4]`` (rotation velocity,
xz velocity, height) and of the foot contacts ``[259:263]`` by ``feat_bias``,
which amplifies those channels by ``feat_bias`` in normalised space
(EricGuo5513/text-to-motion ``data/dataset.py``: default 5; MotionDiffuse and
MCM use 25).  ``feat_bias=1`` is plain dataset normalisation.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_features, valid_finite

#: Channels whose std is divided by ``feat_bias``: root rotation velocity (0),
#: root xz velocity (1:3), root height (3) and the four foot contacts (259:263).
FEAT_BIAS_SLICES = (slice(0, 4), slice(259, 263))

N_FEATURES = 263


def _valid_stats(mean, std) -> tuple[np.ndarray, np.ndarray]:
    mean = np.asarray(mean, dtype=np.float32)
    std = np.asarray(std, dtype=np.float32)
    if mean.shape != (N_FEATURES,) or std.shape != (N_FEATURES,):
        raise ParameterError(
            f"mean and std must have shape ({N_FEATURES},), got {mean.shape} and {std.shape}"
        )
    valid_finite(mean, "mean")
    valid_finite(std, "std")
    if np.any(std <= 0):
        bad = np.flatnonzero(std <= 0)
        raise ParameterError(
            f"std must be > 0 on every channel, got {std[bad[0]]} at channel {bad[0]} "
            f"({len(bad)} channels <= 0)"
        )
    return mean, std


def training_std(std, *, feat_bias: float = 1.0) -> np.ndarray:
    """Std with the root and foot-contact channels divided by ``feat_bias``.

    Parameters
    ----------
    std : array_like, shape (263,)
        Dataset std (``Std.npy``).
    feat_bias : float, keyword-only
        Divisor of ``std[0:4]`` and ``std[259:263]``; 1 leaves ``std`` unchanged.

    Returns
    -------
    np.ndarray, shape (263,), float32
        A new array.
    """
    std = np.array(std, dtype=np.float32)
    if std.shape != (N_FEATURES,):
        raise ParameterError(f"std must have shape ({N_FEATURES},), got {std.shape}")
    feat_bias = float(feat_bias)
    if not np.isfinite(feat_bias) or feat_bias <= 0:
        raise ParameterError(f"feat_bias must be a positive number, got {feat_bias!r}")
    for channels in FEAT_BIAS_SLICES:
        std[channels] = std[channels] / np.float32(feat_bias)
    return std


def normalize(features, mean, std) -> np.ndarray:
    """Z-normalise features: ``(features - mean) / std``.

    Parameters
    ----------
    features : array_like, shape (..., T, 263)
        Raw HumanML3D features.
    mean, std : array_like, shape (263,)
        Statistics (``std`` possibly from :func:`training_std`).

    Returns
    -------
    np.ndarray, shape (..., T, 263), float32
    """
    features = valid_features(features, dim=N_FEATURES)
    mean, std = _valid_stats(mean, std)
    return ((features - mean) / std).astype(np.float32, copy=False)


def denormalize(features_normalized, mean, std) -> np.ndarray:
    """Invert :func:`normalize`: ``features_normalized * std + mean``.

    Parameters
    ----------
    features_normalized : array_like, shape (..., T, 263)
    mean, std : array_like, shape (263,)
        The statistics used to normalise.

    Returns
    -------
    np.ndarray, shape (..., T, 263), float32
        Raw features, as ``motionkit eval`` and ``hml263_to_joints`` expect.
    """
    features_normalized = valid_features(features_normalized, dim=N_FEATURES, name="features_normalized")
    mean, std = _valid_stats(mean, std)
    return (features_normalized * std + mean).astype(np.float32, copy=False)
