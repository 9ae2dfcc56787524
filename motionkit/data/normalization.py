"""Mean/Std z-normalisation of HumanML3D 263-dim features.

The converted folder's ``Mean.npy`` / ``Std.npy`` are the dataset statistics
(HumanML3D ``cal_mean_variance`` convention).  Text-to-motion style training
additionally divides the std of the root channels (rotation velocity, xz
velocity, height: ``[0:4]``) and of the foot contacts (``[259:263]``) by ``feat_bias``,
which amplifies those channels by ``feat_bias`` in normalised space
(EricGuo5513/text-to-motion ``data/dataset.py``: default 5; MotionDiffuse and
MCM use 25).  ``feat_bias=1`` is plain dataset normalisation.

:func:`normalize` and :func:`denormalize` also take torch tensors (features,
and statistics as arrays or tensors) and return tensors on the features'
device, in their dtype, with gradients (see :mod:`motionkit._array_api`).
"""

from __future__ import annotations

import numpy as np

from .._array_api import asarray_like, namespace, valid_tensor
from ..exceptions import ParameterError
from ..features.layout import FOOT_CONTACTS, HML263_DIM, ROOT_HEIGHT, ROOT_ROT_VELOCITY
from ..util import valid_features, valid_finite

#: Channels whose std is divided by ``feat_bias``: the root channels (rotation
#: velocity, xz velocity, height) and the four foot contacts.
FEAT_BIAS_SLICES = (slice(ROOT_ROT_VELOCITY.start, ROOT_HEIGHT.stop), FOOT_CONTACTS)

#: Channels per frame (the name the folder reader uses).
N_FEATURES = HML263_DIM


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
        Divisor of the :data:`FEAT_BIAS_SLICES` channels of ``std``; 1 leaves
        ``std`` unchanged.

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


def _stats_like(xp, features, mean, std):
    """``mean``, ``std`` validated, in the namespace, dtype and device of tensor ``features``."""
    stats = []
    for name, value in (("mean", mean), ("std", std)):
        if namespace(value)[1]:
            value = asarray_like(xp, _valid_stats(mean, std)[name == "std"], features)
        elif tuple(value.shape) != (N_FEATURES,):
            raise ParameterError(f"{name} must have shape ({N_FEATURES},), got {tuple(value.shape)}")
        stats.append(value)
    return stats


def _affine_inputs(features, mean, std, name):
    """(xp, is_numpy, features, mean, std) validated for either direction."""
    xp, is_numpy = namespace(features)
    if is_numpy:
        return (xp, True, valid_features(features, dim=N_FEATURES, name=name)) + _valid_stats(mean, std)
    features = valid_tensor(features, name=name, min_ndim=2, last_dim=N_FEATURES)
    return (xp, False, features) + tuple(_stats_like(xp, features, mean, std))


def normalize(features, mean, std):
    """Z-normalise features: ``(features - mean) / std``.

    Parameters
    ----------
    features : array_like or torch.Tensor, shape (..., T, 263)
        Raw HumanML3D features.
    mean, std : array_like or torch.Tensor, shape (263,)
        Statistics (``std`` possibly from :func:`training_std`).

    Returns
    -------
    np.ndarray (float32) or torch.Tensor (the features' dtype), shape (..., T, 263)
    """
    xp, is_numpy, features, mean, std = _affine_inputs(features, mean, std, "features")
    out = (features - mean) / std
    return xp.astype(out, xp.float32, copy=False) if is_numpy else out


def denormalize(features_normalized, mean, std):
    """Invert :func:`normalize`: ``features_normalized * std + mean``.

    Parameters
    ----------
    features_normalized : array_like or torch.Tensor, shape (..., T, 263)
    mean, std : array_like or torch.Tensor, shape (263,)
        The statistics used to normalise.

    Returns
    -------
    np.ndarray (float32) or torch.Tensor (the input's dtype), shape (..., T, 263)
        Raw features, as ``motionkit eval`` and ``hml263_to_joints`` expect.
    """
    xp, is_numpy, features, mean, std = _affine_inputs(features_normalized, mean, std, "features_normalized")
    out = features * std + mean
    return xp.astype(out, xp.float32, copy=False) if is_numpy else out
