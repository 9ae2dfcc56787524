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
#: Channels per frame of every shipped skeleton's features (HumanML3D 263, KIT-ML 251, body + hands
#: 623; :mod:`motionkit.skeleton_spec`): the statistics' length says which one a folder holds.
FEATURE_DIMS = (HML263_DIM, 251, 623)


def _dim_of(array) -> int:
    """The feature size ``array`` (stats or features, last axis) belongs to; 263 when it is none of them."""
    shape = tuple(getattr(array, "shape", np.shape(array)))
    return shape[-1] if shape and shape[-1] in FEATURE_DIMS else N_FEATURES


def feat_bias_slices(dim: int = N_FEATURES) -> tuple:
    """The root ``[0:4]`` and foot-contact (last 4) channels of ``dim``-channel features."""
    return FEAT_BIAS_SLICES if dim == N_FEATURES else (slice(0, 4), slice(dim - 4, dim))


def _valid_stats(mean, std, dim=None) -> tuple[np.ndarray, np.ndarray]:
    mean = np.asarray(mean, dtype=np.float32)
    std = np.asarray(std, dtype=np.float32)
    dim = (mean.shape[0] if mean.ndim == 1 and mean.shape[0] in FEATURE_DIMS else N_FEATURES) if dim is None else dim
    if mean.shape != (dim,) or std.shape != (dim,):
        raise ParameterError(
            f"mean and std must have shape ({dim},), got {mean.shape} and {std.shape}"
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
        Dataset std (``Std.npy``); (251,) KIT-ML or (623,) body + hands.
    feat_bias : float, keyword-only
        Divisor of the :data:`FEAT_BIAS_SLICES` channels of ``std`` (root and
        foot contacts: the first and last 4 of any skeleton's); 1 leaves
        ``std`` unchanged.

    Returns
    -------
    np.ndarray, shape (263,), float32
        A new array.
    """
    std = np.array(std, dtype=np.float32)
    dim = _dim_of(std) if std.ndim == 1 else N_FEATURES
    if std.shape != (dim,):
        raise ParameterError(f"std must have shape ({dim},), got {std.shape}")
    feat_bias = float(feat_bias)
    if not np.isfinite(feat_bias) or feat_bias <= 0:
        raise ParameterError(f"feat_bias must be a positive number, got {feat_bias!r}")
    for channels in feat_bias_slices(dim):
        std[channels] = std[channels] / np.float32(feat_bias)
    return std


def _stats_like(xp, features, mean, std):
    """``mean``, ``std`` validated, in the namespace, dtype and device of tensor ``features``."""
    stats, dim = [], int(features.shape[-1])
    for name, value in (("mean", mean), ("std", std)):
        if namespace(value)[1]:
            value = asarray_like(xp, _valid_stats(mean, std, dim)[name == "std"], features)
        elif tuple(value.shape) != (dim,):
            raise ParameterError(f"{name} must have shape ({dim},), got {tuple(value.shape)}")
        stats.append(value)
    return stats


def _affine_inputs(features, mean, std, name):
    """(xp, is_numpy, features, mean, std) validated for either direction (263, or a shipped skeleton's size)."""
    xp, is_numpy = namespace(features)
    if is_numpy:
        mean, std = _valid_stats(mean, std)
        return (xp, True, valid_features(features, dim=mean.shape[0], name=name)) + (mean, std)
    features = valid_tensor(features, name=name, min_ndim=2, last_dim=_dim_of(features))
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
