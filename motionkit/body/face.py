"""SMPL-X vertices of the face-only body: jaw pose and expressions, everything else at rest.

EMAGE's face metrics (PantoMatrix ``emage_utils/motion_rep_transfer.py::
get_motion_rep_numpy(..., expression_only=True)``) run SMPL-X with the clip's
betas, its ``expressions`` and its jaw pose, and zero global orientation,
body, hand and eye poses and translation.  With only the jaw (joint 22)
rotated, linear blend skinning has a closed form per frame ``t``:

- ``v_shaped = v_template + S . betas + E . psi_t`` (shape and expression
  directions), jaw joint ``J_t = J_regressor[22] @ v_shaped``;
- ``v_posed = v_shaped + P_jaw . vec(R_t - I)`` (the jaw's 9 pose-corrective
  directions; every other joint's ``R - I`` is zero);
- ``v = (sum_j w_j - w_jaw) v_posed + w_jaw (R_t (v_posed - J_t) + J_t)``: every
  other joint's skinning transform is the identity.

This is ``smplx.lbs`` for that pose, without the other 54 joints' transforms.
Vertices are produced a block of frames at a time (:func:`face_vertex_blocks`):
a one-minute clip is 1800 frames x 10475 vertices.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import MotionkitError, ParameterError
from ..rotations import axis_angle_to_quat, quat_to_matrix
from ..util import valid_finite
from .lbs import load_skinning_model
from .model_files import _read_npz
from .safe_pickle import safe_load_pickle, to_array

__all__ = ["FaceModel", "load_face_model", "face_vertices", "face_vertex_blocks", "SMPLX_JAW"]

#: Index of the jaw joint of SMPL-X (``poses[:, 66:69]`` of BEAT2).
SMPLX_JAW = 22
#: Frames per block of :func:`face_vertex_blocks` (~8 MB per float64 array for SMPL-X).
BLOCK_FRAMES = 32


@dataclass(frozen=True)
class FaceModel:
    """The parts of an SMPL-X model the face-only body needs (float64).

    Attributes
    ----------
    v_template : (V, 3)
    shape_dirs : (V, 3, K) shape directions
    expression_dirs : (V, 3, E) expression directions
    jaw_regressor : (V,) row of ``J_regressor`` for the jaw
    jaw_posedirs : (V, 3, 9) pose-corrective directions of the jaw
    jaw_weights : (V,) skinning weight of the jaw
    other_weights : (V,) sum of the other joints' weights (1 - ``jaw_weights`` for real models)
    """

    v_template: np.ndarray
    shape_dirs: np.ndarray
    expression_dirs: np.ndarray
    jaw_regressor: np.ndarray
    jaw_posedirs: np.ndarray
    jaw_weights: np.ndarray
    other_weights: np.ndarray

    @property
    def num_vertices(self) -> int:
        return self.v_template.shape[0]

    @property
    def num_expressions(self) -> int:
        return self.expression_dirs.shape[2]

    @property
    def moving_vertices(self) -> np.ndarray:
        """Indices of the vertices that the jaw or an expression can move (SMPL-X: the head).

        Every other vertex is ``v_template + S . betas`` in every frame, so two
        motions with the same betas agree there exactly.
        """
        moving = (np.any(self.expression_dirs != 0, axis=(1, 2)) | np.any(self.jaw_posedirs != 0, axis=(1, 2))
                  | (self.jaw_weights != 0))
        return np.flatnonzero(moving)


def _raw_shapedirs(path: Path) -> np.ndarray:
    raw = _read_npz(path, ("shapedirs",)) if path.suffix == ".npz" else safe_load_pickle(path)
    return to_array(raw["shapedirs"]).astype(np.float64)


def load_face_model(path) -> FaceModel:
    """Read the face-only body of a user's SMPL-X file (``SMPLX_NEUTRAL_2020.npz``).

    Expression directions are the ``shapedirs`` columns after the shape ones, as
    ``smplx`` takes them: columns 300..399 of a 400-column file, else 10..19.

    Raises
    ------
    motionkit.MotionkitError
        Not a readable SMPL-X (55-joint) model with skinning arrays and
        expression directions.
    """
    path = Path(path)
    skinning = load_skinning_model(path)
    if skinning.num_joints != 55:
        raise MotionkitError(f"{path}: face metrics need an SMPL-X model (55 joints), got {skinning.num_joints}")
    num_shape = skinning.joints_model.num_shape_coeffs
    all_dirs = _raw_shapedirs(path).reshape(skinning.num_vertices, 3, -1)
    num_expressions = 100 if num_shape == 300 else 10
    expression_dirs = all_dirs[:, :, num_shape:num_shape + num_expressions]
    if expression_dirs.shape[2] == 0:
        raise MotionkitError(f"{path}: no expression directions after the {num_shape} shape directions")
    block = slice((SMPLX_JAW - 1) * 9, SMPLX_JAW * 9)
    return FaceModel(
        v_template=skinning.v_template, shape_dirs=skinning.shapedirs, expression_dirs=expression_dirs,
        jaw_regressor=skinning.j_regressor[SMPLX_JAW], jaw_posedirs=skinning.posedirs[:, :, block],
        jaw_weights=skinning.weights[:, SMPLX_JAW],
        other_weights=skinning.weights.sum(axis=1) - skinning.weights[:, SMPLX_JAW])


def _coefficients(values, count: int, name: str, frames=None) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    array = array.reshape(-1) if frames is None else array.reshape(frames, -1)
    valid_finite(array, name)
    width = array.shape[-1]
    if width > count:
        if np.any(array[..., count:] != 0):
            raise ParameterError(f"{name} has {width} non-zero coefficients, the model only {count}")
        array = array[..., :count]
    return array


def face_vertex_blocks(model: FaceModel, jaw_pose, expressions, *, betas=None, block: int = BLOCK_FRAMES,
                       vertices=None):
    """Yield the face-only vertices ``(n, V', 3)`` of consecutive blocks of frames (see the module docstring).

    Parameters
    ----------
    model : FaceModel
    jaw_pose : array_like, shape (T, 3)
        Jaw axis-angle (radians), ``poses[:, 66:69]`` of BEAT2.
    expressions : array_like, shape (T, E)
        Expression coefficients (BEAT2: 100); coefficients beyond the model's
        must be zero.
    betas : array_like, shape (B,), optional
        Shape coefficients (missing ones are zero).
    block : int
        Frames per yielded block.
    vertices : array_like of int, optional
        Only these vertices (default all): see :attr:`FaceModel.moving_vertices`.
    """
    jaw_pose = np.asarray(jaw_pose, dtype=np.float64)
    if jaw_pose.ndim != 2 or jaw_pose.shape[1] != 3:
        raise ParameterError(f"jaw_pose must have shape (T, 3), got {jaw_pose.shape}")
    valid_finite(jaw_pose, "jaw_pose")
    expressions = _coefficients(expressions, model.num_expressions, "expressions", len(jaw_pose))
    betas = _coefficients(np.zeros(0) if betas is None else betas, model.shape_dirs.shape[2], "betas")
    chosen = np.arange(model.num_vertices) if vertices is None else np.asarray(vertices, dtype=np.int64)
    base = model.v_template[chosen] + model.shape_dirs[chosen, :, :len(betas)] @ betas
    jaw_base = model.jaw_regressor @ (model.v_template + model.shape_dirs[:, :, :len(betas)] @ betas)
    dirs = model.expression_dirs[:, :, :expressions.shape[1]]
    jaw_dirs = np.einsum("v,vce->ce", model.jaw_regressor, dirs)  # how each expression moves the jaw joint
    dirs = dirs[chosen].reshape(-1, dirs.shape[2])  # (V' 3, E): one matrix product per block
    posedirs = model.jaw_posedirs[chosen].reshape(-1, 9)
    weights = model.jaw_weights[chosen][:, None]
    others = model.other_weights[chosen][:, None]
    rotations = quat_to_matrix(axis_angle_to_quat(jaw_pose))
    for start in range(0, len(jaw_pose), block):
        part = slice(start, start + block)
        shaped = base + (expressions[part] @ dirs.T).reshape(-1, len(chosen), 3)
        jaw = (jaw_base + expressions[part] @ jaw_dirs.T)[:, None, :]
        corrective = (rotations[part] - np.eye(3)).reshape(-1, 9) @ posedirs.T
        posed = shaped + corrective.reshape(len(shaped), -1, 3)
        rotated = np.matmul(posed - jaw, np.swapaxes(rotations[part], 1, 2)) + jaw
        yield others * posed + weights * rotated


def face_vertices(model: FaceModel, jaw_pose, expressions, *, betas=None) -> np.ndarray:
    """All face-only vertices of a clip, ``(T, V, 3)`` float64 (:func:`face_vertex_blocks` joined)."""
    return np.concatenate(list(face_vertex_blocks(model, jaw_pose, expressions, betas=betas)), axis=0)
