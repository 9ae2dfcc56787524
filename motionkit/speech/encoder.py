"""Load EMAGE's FGD motion encoder (``AESKConv_240_100.bin``) safely and compute FGD features.

The weights file of PantoMatrix's evaluation tools (``emage_evaltools/
AESKConv_240_100.bin``, downloaded by the user) is a torch pickle holding
``{"model_state": state_dict, ...}`` of a ``VAESKConv`` trained with
``DataParallel`` (keys prefixed ``module.``).  It is read through
:func:`motionkit.io.read_regular_file` (regular file, size-limited) and
unpickled by ``torch.load(weights_only=True)``, which only rebuilds tensors
and plain containers: a file that asks for anything else is refused, never
executed.  Only the encoder is kept; the decoder and the variational heads
(``decoder.*``, ``fc_mu.*``, ``fc_logvar.*``) are not needed for FGD and are
dropped.

Features (:meth:`FGDEncoder.features`): the reference cuts each sequence to a
multiple of 32 frames (``FGD.get_feature``), encodes it in float32 and keeps
one 240-d row per 16 frames.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping

import numpy as np

from ..exceptions import ParameterError
from ..io import InputFileError, read_regular_file
from ..rotations import axis_angle_to_quat, quat_to_matrix
from ..skeleton import SMPLX_NUM_JOINTS, SMPLX_PARENTS
from ..util import valid_finite, valid_int

__all__ = ["FGDEncoder", "load_fgd_encoder", "rotation_6d", "FGD_FRAME_MULTIPLE", "UNUSED_PREFIXES"]

#: Frames each sequence is cut to a multiple of before encoding (``FGD.get_feature``).
FGD_FRAME_MULTIPLE = 32
#: State-dict entries of ``VAESKConv`` that FGD does not use.
UNUSED_PREFIXES = ("decoder.", "fc_mu.", "fc_logvar.")
_BUFFERS = (".mask", ".common.0.weight")


def rotation_6d(poses) -> np.ndarray:
    """The encoder input of SMPL-X axis-angle poses: the first two rows of each rotation matrix.

    Parameters
    ----------
    poses : array_like, shape (T, 165) or (T, 55, 3)
        Axis-angle (radians) of the 55 SMPL-X joints, joint 0 = global orientation.

    Returns
    -------
    np.ndarray, shape (T, 330), float32
        Per joint ``R[0, :], R[1, :]`` (pytorch3d's ``matrix_to_rotation_6d``,
        as EMAGE's ``rc.axis_angle_to_rotation_6d``).

    >>> rotation_6d(np.zeros((1, 165)))[0, :6]
    array([1., 0., 0., 0., 1., 0.], dtype=float32)
    """
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim == 2 and poses.shape[1] == 3 * SMPLX_NUM_JOINTS:
        poses = poses.reshape(len(poses), SMPLX_NUM_JOINTS, 3)
    if poses.ndim != 3 or poses.shape[1:] != (SMPLX_NUM_JOINTS, 3):
        raise ParameterError(f"poses must have shape (T, 165) or (T, 55, 3) (SMPL-X axis-angle), got {poses.shape}")
    valid_finite(poses, "poses")
    matrices = quat_to_matrix(axis_angle_to_quat(poses))
    return matrices[:, :, :2, :].reshape(len(poses), 6 * SMPLX_NUM_JOINTS).astype(np.float32)


class FGDEncoder:
    """EMAGE's FGD feature extractor with loaded weights (build it with :func:`load_fgd_encoder`).

    Parameters
    ----------
    network : motionkit.speech.networks.SkeletonEncoder
    device : str or torch.device
    """

    def __init__(self, network, *, device="cpu"):
        from ._torch import require_torch

        self._torch = require_torch()
        self.device = self._torch.device(device)
        self.network = network.to(self.device).eval()

    @property
    def latent_dim(self) -> int:
        return self.network.latent_channels

    def features(self, rot6d, *, frame_multiple: int = FGD_FRAME_MULTIPLE) -> np.ndarray:
        """FGD features of one sequence.

        Parameters
        ----------
        rot6d : array_like, shape (T, 330)
            :func:`rotation_6d` of the sequence's poses.
        frame_multiple : int, keyword-only
            The sequence is cut to ``T - T % frame_multiple`` frames first (32,
            the reference; 16, the encoder's own stride, keeps up to 16 more
            frames).  Must be a multiple of 16.

        Returns
        -------
        np.ndarray, shape (T' / 16, 240), float32
        """
        stride = self.network.frames_per_feature
        frame_multiple = valid_int(frame_multiple, name="frame_multiple", minimum=stride)
        if frame_multiple % stride:
            raise ParameterError(f"frame_multiple must be a multiple of {stride}, got {frame_multiple}")
        array = np.asarray(rot6d, dtype=np.float32)
        channels = self.network.input_channels
        if array.ndim != 2 or array.shape[1] != channels:
            raise ParameterError(f"rot6d must have shape (T, {channels}), got {array.shape}")
        valid_finite(array, "rot6d")
        kept = len(array) - len(array) % frame_multiple
        if kept == 0:
            raise ParameterError(f"FGD needs at least {frame_multiple} frames per sequence, got {len(array)}")
        torch = self._torch
        with torch.no_grad():
            batch = torch.from_numpy(np.ascontiguousarray(array[:kept]))[None].to(self.device)
            return self.network(batch)[0].cpu().numpy()


def _read_checkpoint(source, torch) -> Mapping:
    if isinstance(source, Mapping):
        return source
    path = os.fspath(source)
    try:
        raw = read_regular_file(path)
    except InputFileError:
        raise
    except OSError as error:
        raise ParameterError(f"cannot read the FGD encoder weights {path!r}: {error.strerror or error}") from None
    try:
        # weights_only: tensors and plain containers only; a pickle asking for
        # any other object is refused instead of executed.
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several types for unreadable or unsafe files
        raise ParameterError(f"{path}: not a readable torch weights file ({type(error).__name__}: {error})") from None


def encoder_state(checkpoint) -> dict:
    """The encoder's entries of a ``VAESKConv`` checkpoint, prefixes ``module.`` and ``encoder.`` removed."""
    state = checkpoint.get("model_state", checkpoint) if isinstance(checkpoint, Mapping) else None
    if not isinstance(state, Mapping):
        raise ParameterError("the FGD weights must hold a state dict under 'model_state' (AESKConv_240_100.bin)")
    encoder, unexpected = {}, []
    for key, value in state.items():
        name = str(key).replace("module.", "")
        if name.startswith("encoder."):
            encoder[name[len("encoder."):]] = value
        elif not name.startswith(UNUSED_PREFIXES):
            unexpected.append(name)
    if unexpected or not encoder:
        raise ParameterError(
            "the FGD weights do not look like EMAGE's VAESKConv (AESKConv_240_100.bin): "
            + (f"unexpected keys {unexpected[:3]}" if unexpected else "no encoder.* keys"))
    return encoder


def _check_fixed_buffers(network, state: dict) -> None:
    """The stored masks and pooling matrices must be the ones the SMPL-X tree gives."""
    expected = network.state_dict()
    for name, value in state.items():
        if name.endswith(_BUFFERS) and name in expected:
            stored = np.asarray(value.detach().cpu().numpy() if hasattr(value, "detach") else value)
            if stored.shape != tuple(expected[name].shape) or not np.array_equal(stored, expected[name].numpy()):
                raise ParameterError(f"the FGD weights' {name} differs from the SMPL-X skeleton graph: "
                                     "not an encoder of 55 SMPL-X joints")


def load_fgd_encoder(weights, *, device="cpu") -> FGDEncoder:
    """Build EMAGE's FGD encoder from the user's ``AESKConv_240_100.bin``.

    Parameters
    ----------
    weights : str, os.PathLike or Mapping
        The weights file, or its already loaded contents (``{"model_state": ...}``
        or a bare state dict).  Keys may carry DataParallel's ``module.`` prefix.
    device : str or torch.device, keyword-only
        ``"cpu"`` or a CUDA device.

    Returns
    -------
    FGDEncoder

    Raises
    ------
    motionkit.MissingDependencyError
        torch is not installed.
    motionkit.ParameterError
        The file is missing, not a safe torch file, or its entries or shapes
        are not those of the 55-joint SMPL-X encoder.
    """
    from ._torch import require_torch

    torch = require_torch()
    from .networks import SkeletonEncoder

    state = encoder_state(_read_checkpoint(weights, torch))
    network = SkeletonEncoder(SMPLX_PARENTS)
    _check_fixed_buffers(network, state)
    try:
        network.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError) as error:
        first_line = str(error).strip().splitlines()
        raise ParameterError("the FGD weights do not match the SMPL-X VAESKConv encoder: "
                             + " ".join(line.strip() for line in first_line[:3])) from None
    return FGDEncoder(network, device=device)
