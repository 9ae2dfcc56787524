"""The array seam: one implementation of the math for numpy arrays and torch tensors.

The functions a training loop calls (``hml263_to_joints``, ``recover_root``,
``foot_contacts``, ``bone_lengths``, ``normalize`` / ``denormalize``,
``resample``) are written once against the array API standard
(https://data-apis.org/array-api/) through ``array-api-compat``: ``xp`` below is
``array_api_compat.numpy`` for numpy input and the compat namespace of a tensor
otherwise.  A torch tensor stays on its device and keeps its autograd graph;
``import motionkit`` never imports torch (``array_api_compat`` only looks a
tensor's module up in ``sys.modules``).

Validation differs on purpose: numpy input goes through the usual validators of
:mod:`motionkit.util` (shape, dtype, finiteness); a tensor is checked for shape
and a floating dtype only, because a finiteness check would synchronise the
device on every training step.
"""

from __future__ import annotations

import numpy as np
from array_api_compat import array_namespace, device, is_array_api_obj, is_numpy_array

from .exceptions import ParameterError

#: The namespace numpy arrays (and array_like input) are computed with.
NUMPY = array_namespace(np.empty(0))


def namespace(array):
    """``(xp, is_numpy)`` for ``array``: the compat namespace and whether it is the numpy one."""
    if is_array_api_obj(array) and not is_numpy_array(array):
        return array_namespace(array), False
    return NUMPY, True


def valid_tensor(array, *, name: str, min_ndim: int, last_dim: int | None = None, min_frames: int = 1,
                 frame_axis: int = -2):
    """Shape and dtype check of a non-numpy array (a tensor); returns it unchanged."""
    xp = array_namespace(array)
    if not xp.isdtype(array.dtype, "real floating"):
        raise ParameterError(f"{name} must be a floating-point tensor, got dtype {array.dtype}")
    shape = tuple(array.shape)
    if len(shape) < min_ndim or (last_dim is not None and shape[-1] != last_dim):
        expected = "(..., T, %d)" % last_dim if last_dim is not None else f"at least {min_ndim} dimensions"
        raise ParameterError(f"{name} must have shape {expected}, got {shape}")
    if shape[frame_axis] < min_frames:
        raise ParameterError(f"{name} must have at least {min_frames} frames, got shape {shape}")
    return array


def asarray_like(xp, values, like):
    """``values`` (numpy or python) as an array of ``like``'s namespace, dtype and device."""
    return xp.asarray(np.asarray(values), dtype=like.dtype, device=device(like))


def take(xp, array, indices, *, axis: int):
    """``array`` gathered at integer ``indices`` (numpy / python ints) along ``axis``."""
    return xp.take(array, xp.asarray(np.asarray(indices, dtype=np.int64), device=device(array)), axis=axis)


def valid_frame_mask(xp, like, *, lengths=None, mask=None, n_frames: int):
    """Boolean ``(B, T)`` mask of valid frames from ``lengths (B,)`` or ``mask (B, T)``; None if neither.

    ``like`` is a ``(B, T, ...)`` array: the mask is put on its device.
    """
    if lengths is not None and mask is not None:
        raise ParameterError("pass either lengths or mask, not both")
    if lengths is None and mask is None:
        return None
    if len(like.shape) != 3:
        raise ParameterError(f"lengths / mask need a batch of shape (B, T, C), got shape {tuple(like.shape)}")
    batch = tuple(like.shape[:1])
    if lengths is not None:
        lengths_np = np.asarray(lengths.tolist() if hasattr(lengths, "tolist") else lengths)
        if lengths_np.shape != batch or not np.issubdtype(lengths_np.dtype, np.integer):
            raise ParameterError(f"lengths must be integers of shape {batch}, got {lengths_np.dtype} {lengths_np.shape}")
        if np.any(lengths_np < 0) or np.any(lengths_np > n_frames):
            raise ParameterError(f"lengths must lie in [0, {n_frames}], got {lengths_np.min()} .. {lengths_np.max()}")
        frames = np.arange(n_frames)[None, :] < lengths_np[:, None]
        return xp.asarray(frames, device=device(like))
    if tuple(mask.shape) != batch + (n_frames,):
        raise ParameterError(f"mask must have shape {batch + (n_frames,)}, got {tuple(mask.shape)}")
    if is_numpy_array(mask) and not is_numpy_array(like):
        return xp.asarray(np.asarray(mask, dtype=bool), device=device(like))
    return xp.astype(mask, xp.bool) if not is_numpy_array(like) else np.asarray(mask, dtype=bool)


def masked(xp, values, frame_mask, *, trailing: int):
    """``values (B, T, ...)`` with frames outside ``frame_mask (B, T)`` set to 0 (no gradient flows there)."""
    if frame_mask is None:
        return values
    expanded = xp.reshape(frame_mask, tuple(frame_mask.shape) + (1,) * trailing)
    return xp.where(expanded, values, xp.zeros_like(values))
