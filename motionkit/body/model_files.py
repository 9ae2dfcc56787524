"""Official SMPL / SMPL-H / SMPL-X model files -> shape-aware rest joints (no chumpy, no torch).

Only what joint positions need is read: ``v_template`` (V, 3), ``shapedirs``
(V, 3, K), ``J_regressor`` (J, V) and ``kintree_table`` (2, J).  Rest joints
for a shape are ``J = J_regressor @ (v_template + shapedirs . betas)``
(smplx ``lbs.py``: ``vertices2joints(J_regressor, v_shaped)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import MotionkitError, ParameterError
from ..io import load_npz
from ..util import sha256_file
from .safe_pickle import safe_load_pickle, to_array

__all__ = ["BodyModel", "load_body_model"]

_MODEL_TYPE_BY_JOINTS = {24: "smpl", 52: "smplh", 55: "smplx"}
_REQUIRED_KEYS = ("v_template", "shapedirs", "J_regressor", "kintree_table")


@dataclass(frozen=True)
class BodyModel:
    """The parts of a SMPL-family model file that determine joint positions.

    Attributes
    ----------
    model_type : str
        ``"smpl"`` (24 joints), ``"smplh"`` (52) or ``"smplx"`` (55).
    parents : np.ndarray, shape (J,), int64
        Kinematic tree, root = -1.
    template_joints : np.ndarray, shape (J, 3)
        ``J_regressor @ v_template`` (rest joints at zero shape), metres.
    joint_shapedirs : np.ndarray, shape (J, 3, K)
        ``J_regressor @ shapedirs`` for the K *shape* directions (SMPL-X
        expression directions are left out, as in smplx): how each shape
        coefficient moves each joint.
    path : str
        The file it came from.
    sha256 : str
        Checksum of that file (recorded in converter manifests).
    """

    model_type: str
    parents: np.ndarray
    template_joints: np.ndarray
    joint_shapedirs: np.ndarray
    path: str = ""
    sha256: str = ""
    num_vertices: int = field(default=0)

    @property
    def num_joints(self) -> int:
        return len(self.parents)

    @property
    def num_shape_coeffs(self) -> int:
        return self.joint_shapedirs.shape[2]

    def rest_joints(self, betas=None) -> np.ndarray:
        """Rest joint positions (J, 3) in metres for shape coefficients ``betas``.

        Parameters
        ----------
        betas : array_like, shape (B,), optional
            Shape coefficients; ``B`` may be smaller than the model's ``K``
            (missing ones are zero).  ``None`` means the mean shape.

        Returns
        -------
        np.ndarray, shape (J, 3), float64
        """
        if betas is None:
            return self.template_joints.copy()
        betas = np.asarray(betas, dtype=np.float64).reshape(-1)
        if len(betas) > self.num_shape_coeffs:
            # Extra coefficients beyond the model's would be silently dropped by
            # smplx too; say so instead of guessing.
            if np.any(betas[self.num_shape_coeffs :] != 0):
                raise ParameterError(
                    f"betas has {len(betas)} non-zero coefficients but the {self.model_type} model {self.path} "
                    f"has only {self.num_shape_coeffs} shape directions (BEAT2 needs SMPLX_NEUTRAL_2020 with 300)"
                )
            betas = betas[: self.num_shape_coeffs]
        if not np.all(np.isfinite(betas)):
            raise ParameterError("betas contains NaN or inf values")
        return self.template_joints + self.joint_shapedirs[:, :, : len(betas)] @ betas


def _read_npz(path: Path, keys=_REQUIRED_KEYS) -> dict:
    """Arrays ``keys`` of an ``.npz``, each header checked before its data is read.

    Object members (a sparse regressor saved with ``np.savez``) are pickles:
    they are read with the restricted unpickler.
    """
    arrays = {}
    with load_npz(path) as archive:
        for name in keys:
            if name not in archive:
                continue
            header = archive.header(name, allow_object=True)
            if header.dtype != np.dtype(object):
                arrays[name] = archive[name]
                continue
            value = safe_load_pickle(archive.pickled_payload(name), allow_object_arrays=True)
            if isinstance(value, np.ndarray) and value.dtype == object and value.size == 1:
                value = value.item()
            arrays[name] = to_array(value)
    return arrays


def _model_arrays(raw: dict, path) -> tuple:
    """``v_template``, ``shapedirs``, ``J_regressor`` (float64) and ``kintree_table`` (int64) of a read model."""
    missing = [key for key in _REQUIRED_KEYS if key not in raw]
    if missing:
        raise MotionkitError(f"body model {path} lacks {', '.join(missing)}")
    try:
        return (to_array(raw["v_template"]).astype(np.float64), to_array(raw["shapedirs"]).astype(np.float64),
                to_array(raw["J_regressor"]).astype(np.float64), to_array(raw["kintree_table"]).astype(np.int64))
    except TypeError as error:
        raise MotionkitError(f"body model {path}: {error}") from error
    except ValueError as error:  # e.g. strings where numbers belong
        raise MotionkitError(f"body model {path}: non-numeric model arrays ({error})") from error


def load_body_model(path) -> BodyModel:
    """Load an official SMPL / SMPL-H / SMPL-X model file without chumpy.

    Parameters
    ----------
    path : str or os.PathLike
        ``SMPL_*.pkl`` (Python-2 pickle with chumpy and scipy.sparse objects,
        read by a restricted unpickler that never executes code),
        ``SMPLX_*.npz`` / ``SMPLX_*.pkl`` or ``SMPLH_*.npz``.

    Returns
    -------
    BodyModel

    Raises
    ------
    motionkit.MotionkitError
        The file is missing, unreadable, unsafe, or lacks a required key.
    """
    path = Path(path)
    if not path.exists():  # a FIFO or device is refused by the reader, with its kind
        raise MotionkitError(f"body model file not found: {path}")
    try:
        if path.suffix == ".npz":
            raw = _read_npz(path)
        else:
            raw = safe_load_pickle(path)
            if not isinstance(raw, dict):
                raise MotionkitError(f"{path}: expected a dict of model arrays, got {type(raw).__name__}")
    except MotionkitError as error:
        if str(path) in str(error):
            raise
        raise type(error)(f"body model {path}: {error}") from None
    except Exception as error:  # corrupt zip / pickle: one clear message
        raise MotionkitError(f"cannot read body model {path}: {error}") from error
    v_template, shapedirs, j_regressor, kintree = _model_arrays(raw, path)
    num_vertices = v_template.shape[0]
    if v_template.shape != (num_vertices, 3) or shapedirs.shape[:2] != (num_vertices, 3):
        raise MotionkitError(
            f"body model {path}: v_template {v_template.shape} and shapedirs {shapedirs.shape} disagree"
        )
    if shapedirs.ndim == 2:
        shapedirs = shapedirs[:, :, None]
    if j_regressor.ndim != 2 or j_regressor.shape[1] != num_vertices:
        raise MotionkitError(
            f"body model {path}: J_regressor has shape {j_regressor.shape}, expected (J, {num_vertices})"
        )
    num_joints = j_regressor.shape[0]
    model_type = _MODEL_TYPE_BY_JOINTS.get(num_joints, f"{num_joints}-joint")
    parents = kintree[0, :num_joints].copy()
    parents[0] = -1  # stored as uint32 max in the official files
    template_joints = j_regressor @ v_template
    # Keep the shape directions only: SMPL-X files append the expression
    # directions (smplx: 300 shape + 100 expression when there are >= 400
    # columns, else 10 + 10); SMPL-H has 16 shape directions.
    num_coeffs = shapedirs.shape[2]
    if model_type == "smplx":
        num_shape = 300 if num_coeffs >= 400 else min(num_coeffs, 10)
    elif model_type == "smplh":
        num_shape = min(num_coeffs, 16)
    else:
        num_shape = num_coeffs
    joint_shapedirs = np.einsum("jv,vck->jck", j_regressor, shapedirs[:, :, :num_shape])
    return BodyModel(
        model_type=model_type,
        parents=parents,
        template_joints=template_joints,
        joint_shapedirs=joint_shapedirs,
        path=str(path),
        sha256=sha256_file(path),
        num_vertices=num_vertices,
    )
