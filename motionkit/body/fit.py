"""Fit SMPL pose, orientation, translation (and optionally shape) to a joint motion.

Least squares over the whole sequence at once (``scipy.optimize.least_squares``,
trust-region reflective with a sparse Jacobian):

- data term: ``FK(theta_t, transl_t; betas) - x_t`` for the 22 joints (metres);
- smoothness: ``smoothness * (q_{t+1} - q_t)`` for every pose and translation
  parameter (radians, metres);
- prior: ``prior * (q_t - q0_t)`` towards the warm start, which pins the
  rotations the joints cannot see (twist about a bone).

The warm start is the swing-only pose of the 263 representation's IK rotations
(:func:`motionkit.body.warm_start.hml263_warm_start`).  The Jacobian is by
finite differences over column groups found from its sparsity (joint ``k``'s
rotation moves only its descendants in the same frame): each group is one
vectorised FK of the whole sequence, so there is no per-frame Python loop.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np
import scipy.sparse
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

from ..exceptions import ParameterError
from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS
from ..util import valid_joints
from .kinematics import forward_kinematics
from .model_files import BodyModel
from .rest import SMPL_MALE_REST_JOINTS
from .warm_start import BONE_OF_JOINT, hml263_warm_start

__all__ = ["SmplFit", "fit_smpl", "FITTED_JOINTS"]

#: The 17 joints whose rotation moves at least one of the 22 joints (leaves excluded).
FITTED_JOINTS = np.flatnonzero(BONE_OF_JOINT != 0)
_PARAMS_PER_FRAME = 3 * len(FITTED_JOINTS) + 3


@dataclass(frozen=True)
class SmplFit:
    """Result of :func:`fit_smpl`.

    Attributes
    ----------
    poses : np.ndarray, shape (T, 72)
        SMPL axis-angle poses (radians); leaves (feet, head, wrists, hands) are 0.
    translation : np.ndarray, shape (T, 3)
        SMPL ``transl``, metres.
    betas : np.ndarray, shape (B,)
        Shape coefficients (empty unless the shape was fitted).
    rest_joints : np.ndarray, shape (22, 3)
        Rest joints of the fitted body.
    joint_error_mm : np.ndarray, shape (22,)
        Mean distance (mm) over frames between fitted and input joints.
    frames_per_second : float
        Frames fitted per second of wall time.
    """

    poses: np.ndarray
    translation: np.ndarray
    betas: np.ndarray
    rest_joints: np.ndarray
    joint_error_mm: np.ndarray
    frames_per_second: float

    @property
    def mean_error_mm(self) -> float:
        return float(self.joint_error_mm.mean())

    def joints(self) -> np.ndarray:
        """The fitted 22 joints ``(T, 22, 3)`` (FK of the result), metres."""
        return forward_kinematics(
            self.poses.reshape(len(self.poses), 24, 3)[:, :HML_NUM_JOINTS],
            rest_joints=self.rest_joints, parents=T2M_PARENTS, translation=self.translation,
        )


def _descendants() -> np.ndarray:
    """(22, 22) bool: ``[k, j]`` when joint j is k or below it."""
    below = np.eye(HML_NUM_JOINTS, dtype=bool)
    for joint in range(HML_NUM_JOINTS - 1, 0, -1):  # children after parents: accumulate upwards
        below[T2M_PARENTS[joint]] |= below[joint]
    return below


def _sparsity(num_frames: int, num_betas: int) -> scipy.sparse.csr_matrix:
    """Which residual rows each parameter can move: data, smoothness, prior (, shape prior) rows."""
    moves = np.zeros((HML_NUM_JOINTS * 3, _PARAMS_PER_FRAME), dtype=bool)
    below = np.repeat(_descendants()[FITTED_JOINTS], 3, axis=1)  # (17, 66): rotation k -> rows of joints below
    moves[:, : 3 * len(FITTED_JOINTS)] = np.repeat(below, 3, axis=0).T
    moves[:, 3 * len(FITTED_JOINTS) :] = np.tile(np.eye(3, dtype=bool), (HML_NUM_JOINTS, 1))
    data = scipy.sparse.kron(scipy.sparse.eye(num_frames), scipy.sparse.csr_matrix(moves))
    num_params = num_frames * _PARAMS_PER_FRAME
    steps = num_params - _PARAMS_PER_FRAME
    difference = scipy.sparse.eye(steps, num_params) + scipy.sparse.eye(steps, num_params, k=_PARAMS_PER_FRAME)
    stacked = scipy.sparse.vstack([data, difference, scipy.sparse.eye(num_params)])
    if not num_betas:
        return stacked.tocsr()
    # Shape moves every joint of every frame (and its own prior rows).
    shape_rows = np.zeros((stacked.shape[0] + num_betas, num_betas))
    shape_rows[: data.shape[0]] = 1.0
    shape_rows[stacked.shape[0] :] = np.eye(num_betas)
    stacked = scipy.sparse.vstack([stacked, scipy.sparse.csr_matrix((num_betas, num_params))])
    return scipy.sparse.hstack([stacked, scipy.sparse.csr_matrix(shape_rows)]).tocsr()


def _rest_for(betas, rest_joints, body_model: Optional[BodyModel]) -> np.ndarray:
    if body_model is None or len(betas) == 0:
        return rest_joints
    return body_model.rest_joints(betas)[:HML_NUM_JOINTS]


def _unpack(params: np.ndarray, num_frames: int, num_betas: int):
    frames = params[: num_frames * _PARAMS_PER_FRAME].reshape(num_frames, _PARAMS_PER_FRAME)
    poses = np.zeros((num_frames, HML_NUM_JOINTS, 3))
    poses[:, FITTED_JOINTS] = frames[:, :-3].reshape(num_frames, -1, 3)
    betas = params[num_frames * _PARAMS_PER_FRAME :] if num_betas else np.zeros(0)
    return poses, frames[:, -3:], betas


def _solve(residuals, initial, num_frames: int, num_betas: int, max_evaluations: int):
    return least_squares(residuals, initial, jac_sparsity=_sparsity(num_frames, num_betas), method="trf",
                         tr_solver="lsmr", max_nfev=max_evaluations, xtol=1e-10, ftol=1e-10,
                         # Loose inner tolerances: 5x fewer LSMR steps, same fit after 10 steps.
                         tr_options={"atol": 1e-4, "btol": 1e-4})


def _validated(joints, rest_joints, body_model, num_betas: int):
    positions = valid_joints(joints, min_joints=HML_NUM_JOINTS, min_frames=2)[:, :HML_NUM_JOINTS]
    positions = np.asarray(positions, dtype=np.float64)
    rest = np.asarray(rest_joints if body_model is None else body_model.rest_joints(), dtype=np.float64)
    if rest.ndim != 2 or rest.shape[0] < HML_NUM_JOINTS or rest.shape[1] != 3:
        raise ParameterError(f"rest_joints must have shape (>= 22, 3), got {rest.shape}")
    if num_betas and body_model is None:
        raise ParameterError("fitting the shape (num_betas > 0) needs a body_model (see load_body_model)")
    if body_model is not None and num_betas > body_model.num_shape_coeffs:
        raise ParameterError(
            f"num_betas={num_betas} but {body_model.path} has {body_model.num_shape_coeffs} shape directions"
        )
    return positions, rest[:HML_NUM_JOINTS]


def fit_smpl(
    joints,
    *,
    rest_joints=SMPL_MALE_REST_JOINTS,
    body_model: Optional[BodyModel] = None,
    num_betas: int = 0,
    smoothness: float = 0.01,
    prior: float = 0.001,
    shape_prior: float = 0.01,
    max_evaluations: int = 10,
    backend: Literal["scipy", "torch"] = "scipy",
    device: str = "cpu",
) -> SmplFit:
    """SMPL parameters whose 22 FK joints best match a joint motion.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3), J >= 22, T >= 2
        Joint positions in metres, y-up, SMPL order (first 22 used).
    rest_joints : array_like, shape (>= 22, 3)
        Rest skeleton when no ``body_model`` is given (default: SMPL MALE,
        zero shape, the AIST++ fitting model).
    body_model : BodyModel, optional
        A user's model file (:func:`load_body_model`); needed to fit the shape.
    num_betas : int
        Shape coefficients to fit (0: keep the rest skeleton).
    smoothness, prior, shape_prior : float
        Weights of the temporal-difference, warm-start and ``betas`` terms
        (residual units: radians and metres per frame; metres per joint for data).
    max_evaluations : int
        Residual evaluations of the trust-region solver (about one iteration,
        i.e. one sparse Jacobian, each); the torch backend runs 20 times as
        many L-BFGS iterations.
    backend : {"scipy", "torch"}
        ``"scipy"``: sparse least squares (default, numpy only).  ``"torch"``:
        L-BFGS on the same residual over the whole sequence
        (:mod:`motionkit.body.fit_torch`; needs torch).
    device : str
        torch device for ``backend="torch"`` (e.g. ``"cuda"``).

    Returns
    -------
    SmplFit
    """
    if backend not in ("scipy", "torch"):
        raise ParameterError(f"backend must be 'scipy' or 'torch', got {backend!r}")
    for name, weight in (("smoothness", smoothness), ("prior", prior), ("shape_prior", shape_prior)):
        if isinstance(weight, bool) or not isinstance(weight, (int, float, np.number)) or not 0 <= weight < np.inf:
            raise ParameterError(f"{name} must be a finite number >= 0, got {weight!r}")  # inf / NaN: issue 21
    start = time.perf_counter()
    positions, rest = _validated(joints, rest_joints, body_model, num_betas)
    num_frames = len(positions)
    warm_poses, warm_trans = hml263_warm_start(positions, rest)
    initial = np.concatenate(
        [np.concatenate([warm_poses[:, FITTED_JOINTS].reshape(num_frames, -1), warm_trans], axis=1).ravel(),
         np.zeros(num_betas)]
    )
    anchor = initial[: num_frames * _PARAMS_PER_FRAME].copy()

    def residuals(params):
        poses, trans, betas = _unpack(params, num_frames, num_betas)
        fitted = forward_kinematics(poses, rest_joints=_rest_for(betas, rest, body_model), parents=T2M_PARENTS,
                                    translation=trans)
        frames = params[: num_frames * _PARAMS_PER_FRAME]
        parts = [(fitted - positions).ravel(), smoothness * np.diff(frames.reshape(num_frames, -1), axis=0).ravel(),
                 prior * (frames - anchor)]
        return np.concatenate(parts + ([shape_prior * betas] if num_betas else []))

    # The work is many tiny products: BLAS threads only add synchronisation (10x slower
    # with 2 threads on a loaded 2-core machine), so the solve runs single-threaded.
    if backend == "torch":
        from .fit_torch import solve_torch

        solution = solve_torch(positions, initial, fitted_joints=FITTED_JOINTS, num_betas=num_betas,
                               rest_of_betas=lambda betas: _rest_for(betas, rest, body_model),
                               weights={"smoothness": smoothness, "prior": prior, "shape_prior": shape_prior},
                               max_iterations=20 * max_evaluations, device=device)
    else:
        with threadpool_limits(limits=1, user_api="blas"):
            solution = _solve(residuals, initial, num_frames, num_betas, max_evaluations).x
    poses, trans, betas = _unpack(solution, num_frames, num_betas)
    fitted_rest = _rest_for(betas, rest, body_model)
    fitted = forward_kinematics(poses, rest_joints=fitted_rest, parents=T2M_PARENTS, translation=trans)
    smpl_poses = np.zeros((num_frames, 24, 3))
    smpl_poses[:, :HML_NUM_JOINTS] = poses
    error_mm = 1000.0 * np.linalg.norm(fitted - positions, axis=-1).mean(axis=0)
    return SmplFit(
        poses=smpl_poses.reshape(num_frames, 72), translation=trans, betas=betas, rest_joints=fitted_rest.copy(),
        joint_error_mm=error_mm, frames_per_second=num_frames / (time.perf_counter() - start),
    )
