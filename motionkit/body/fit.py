"""Fit SMPL pose, orientation, translation (and optionally shape) to a joint motion, frame by frame.

1. Closed-form IK (:mod:`motionkit.body.ik`): every frame's world rotations
   from its bone directions (Kabsch for the pelvis and spine3, a twist-free
   swing for the joints with one child).  Exact to rounding when the joints
   come from a body with the fitted rest skeleton (SMPL-representable input).
2. Frames still further than ``tolerance`` from their joints (another
   skeleton, noise, a generated motion) get damped Newton steps on their own
   least squares (:mod:`motionkit.body.refine`), all such frames in one batch,
   then their rotations are taken again by the IK of the fitted joints (so the
   twist convention is the IK's everywhere).
3. With ``num_betas``: first the shape, by damped Newton steps of every
   frame's pose and the shared ``betas`` together (:mod:`motionkit.body.shape_fit`),
   then 1-2 for that shape.

There is no temporal term: each frame is the best fit of its own joints, so a
fast turn costs nothing and an exact frame stays exact.  The old solver's
glitches came from its start (the 263's yaw-only, Gaussian-smoothed heading,
90-180 degrees off the body on fast turns) that 10 evaluations of a
whole-sequence trust-region solve could not leave (``docs/export.md``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np
from array_api_compat import device
from scipy.spatial.transform import Rotation
from threadpoolctl import threadpool_limits

from ..exceptions import MissingDependencyError, ParameterError
from ..skeleton import HML_NUM_JOINTS, T2M_PARENTS
from ..util import valid_joints
from .ik import CHILDREN, FITTED_JOINTS, joint_positions, local_rotations, path_matrix, world_rotations_ik
from .kinematics import forward_kinematics
from .model_files import BodyModel
from .refine import refine_frames
from .rest import SMPL_MALE_REST_JOINTS
from .shape_fit import fit_shape

__all__ = ["SmplFit", "fit_smpl", "frame_ranges", "FITTED_JOINTS"]

#: Joint Newton steps of poses and shape at most (:func:`motionkit.body.shape_fit.fit_shape`).
_SHAPE_STEPS = 50
#: Frames the shape is fitted on at most (evenly spaced); the poses are then fitted on every frame.
_SHAPE_FRAMES = 240
_LEAVES = [joint for joint in range(HML_NUM_JOINTS) if not CHILDREN[joint]]


def frame_ranges(frames) -> list:
    """Runs of consecutive frame indices: ``[3, 4, 5, 9] -> [(3, 5), (9, 9)]``.

    >>> frame_ranges([3, 4, 5, 9])
    [(3, 5), (9, 9)]
    """
    frames = np.asarray(frames, dtype=np.int64).reshape(-1)
    if not len(frames):
        return []
    breaks = np.flatnonzero(np.diff(frames) != 1)
    starts, ends = np.r_[frames[0], frames[breaks + 1]], np.r_[frames[breaks], frames[-1]]
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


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
    errors_mm : np.ndarray, shape (T, 22)
        Distance (mm) between each fitted joint (forward kinematics of the
        returned parameters) and the input joint, per frame.
    frames_per_second : float
        Frames fitted per second of wall time.
    refined_frames : int
        Frames the closed-form IK did not place within the tolerance (refined
        by Newton steps), in the last shape round.
    """

    poses: np.ndarray
    translation: np.ndarray
    betas: np.ndarray
    rest_joints: np.ndarray
    errors_mm: np.ndarray
    frames_per_second: float
    refined_frames: int = 0

    @property
    def joint_error_mm(self) -> np.ndarray:
        """Mean error of each joint over the frames (22,), mm."""
        return self.errors_mm.mean(axis=0)

    @property
    def frame_error_mm(self) -> np.ndarray:
        """Worst joint error of each frame (T,), mm."""
        return self.errors_mm.max(axis=1)

    @property
    def mean_error_mm(self) -> float:
        return float(self.errors_mm.mean())

    @property
    def worst_error_mm(self) -> float:
        """The worst frame-joint error, mm."""
        return float(self.errors_mm.max())

    @property
    def worst(self) -> tuple:
        """``(frame, joint)`` of the worst frame-joint error."""
        frame, joint = np.unravel_index(int(np.argmax(self.errors_mm)), self.errors_mm.shape)
        return int(frame), int(joint)

    def frames_above(self, threshold_mm: float) -> np.ndarray:
        """Indices of the frames whose worst joint is more than ``threshold_mm`` off."""
        return np.flatnonzero(self.frame_error_mm > threshold_mm)

    def joints(self) -> np.ndarray:
        """The fitted 22 joints ``(T, 22, 3)`` (FK of the result), metres."""
        return forward_kinematics(
            self.poses.reshape(len(self.poses), 24, 3)[:, :HML_NUM_JOINTS],
            rest_joints=self.rest_joints, parents=T2M_PARENTS, translation=self.translation,
        )


def _validated(joints, rest_joints, body_model, num_betas: int, tolerance: float, shape_prior: float):
    positions = valid_joints(joints, min_joints=HML_NUM_JOINTS, min_frames=1)[:, :HML_NUM_JOINTS]
    positions = np.asarray(positions, dtype=np.float64)
    rest = np.asarray(rest_joints if body_model is None else body_model.rest_joints(), dtype=np.float64)
    if rest.ndim != 2 or rest.shape[0] < HML_NUM_JOINTS or rest.shape[1] != 3:
        raise ParameterError(f"rest_joints must have shape (>= 22, 3), got {rest.shape}")
    if not np.all(np.isfinite(rest)):
        raise ParameterError("rest_joints contains NaN or inf values")
    if num_betas and body_model is None:
        raise ParameterError("fitting the shape (num_betas > 0) needs a body_model (see load_body_model)")
    if body_model is not None and num_betas > body_model.num_shape_coeffs:
        raise ParameterError(
            f"num_betas={num_betas} but {body_model.path} has {body_model.num_shape_coeffs} shape directions"
        )
    if not (isinstance(tolerance, (int, float, np.floating)) and np.isfinite(tolerance) and tolerance > 0):
        raise ParameterError(f"tolerance must be a positive number of metres, got {tolerance!r}")
    if not (isinstance(shape_prior, (int, float, np.floating)) and np.isfinite(shape_prior) and shape_prior >= 0):
        raise ParameterError(f"shape_prior must be a number >= 0, got {shape_prior!r}")
    return positions, rest[:HML_NUM_JOINTS]


def _namespace(backend: str, device: str):
    """``(xp, to_array)`` of a backend: the array namespace and a numpy -> float64 array function."""
    from .._array_api import NUMPY

    if backend in ("numpy", "scipy"):
        return NUMPY, lambda array: np.asarray(array, dtype=np.float64)
    if backend != "torch":
        raise ParameterError(f"backend must be 'numpy' or 'torch' (or 'scipy', the former name of 'numpy'), "
                             f"got {backend!r}")
    try:
        import torch
    except ImportError as error:
        raise MissingDependencyError("backend='torch' needs torch: pip install torch") from error
    from array_api_compat import array_namespace

    try:
        probe = torch.zeros(1, dtype=torch.float64, device=device)
    except (RuntimeError, AssertionError, TypeError) as error:
        raise ParameterError(f"torch device {device!r} cannot be used: {error}") from error
    return array_namespace(probe), lambda array: torch.tensor(np.array(array, dtype=np.float64), device=probe.device)


def _to_numpy(array) -> np.ndarray:
    return array.detach().cpu().numpy() if hasattr(array, "detach") else np.asarray(array)


def _fit_poses(xp, targets, rest, path, *, max_iterations: int, tolerance: float):
    """World rotations, translation and the number of refined frames for one rest skeleton."""
    world, translation = world_rotations_ik(xp, targets, rest)
    world, translation, refined = refine_frames(xp, world, translation, targets, rest, path,
                                                max_iterations=max_iterations, tolerance=tolerance)
    if len(refined):
        # The Newton steps leave the bones right but not the IK's twist convention: take it again.
        index = xp.asarray(np.asarray(refined, dtype=np.int64), device=device(world))
        fitted = joint_positions(xp, world[index], translation[index], rest, path)
        world[index], translation[index] = world_rotations_ik(xp, fitted, rest)
    return world, translation, len(refined)



def _fit_shape(xp, to_array, targets, body_model: BodyModel, num_betas: int, path, *, shape_prior: float,
               max_iterations: int, tolerance: float):
    """Shape by joint Newton steps of poses and betas, then every frame's pose for that shape."""
    template = to_array(body_model.template_joints[:HML_NUM_JOINTS])
    directions = to_array(body_model.joint_shapedirs[:HML_NUM_JOINTS, :, :num_betas])
    # The shape is shared: evenly spaced frames are enough to find it, and bound its cost.  The prior
    # is scaled so that it weighs against those frames as it would against all of them.
    num_frames = targets.shape[0]
    chosen = np.unique(np.linspace(0, num_frames - 1, min(num_frames, _SHAPE_FRAMES)).astype(np.int64))
    subset = targets[xp.asarray(chosen, device=device(targets))]
    betas = fit_shape(xp, subset, template, directions, path, max_iterations=_SHAPE_STEPS,
                      shape_prior=shape_prior * float(np.sqrt(len(chosen) / num_frames)))
    rest = template + xp.matmul(directions, betas)
    world, translation, refined = _fit_poses(xp, targets, rest, path, max_iterations=max_iterations,
                                             tolerance=tolerance)
    return betas, rest, world, translation, refined


def _smpl_poses(world: np.ndarray) -> np.ndarray:
    """Axis-angle SMPL poses (T, 72) of world rotations (T, 22, 3, 3); leaves and hands exactly 0."""
    from .._array_api import NUMPY

    local = local_rotations(NUMPY, world)
    poses = np.zeros((len(world), 24, 3))
    poses[:, :HML_NUM_JOINTS] = Rotation.from_matrix(local.reshape(-1, 3, 3)).as_rotvec().reshape(-1, 22, 3)
    poses[:, _LEAVES] = 0.0
    return poses.reshape(len(world), 72)


def _deprecated(smoothness, prior) -> None:
    for name, value in (("smoothness", smoothness), ("prior", prior)):
        if value is not None:
            warnings.warn(f"fit_smpl: {name} has no effect any more: the fit is per frame, with no temporal "
                          "or warm-start term (docs/export.md)", FutureWarning, stacklevel=3)


def fit_smpl(
    joints,
    *,
    rest_joints=SMPL_MALE_REST_JOINTS,
    body_model: Optional[BodyModel] = None,
    num_betas: int = 0,
    shape_prior: float = 0.01,
    max_evaluations: int = 10,
    tolerance: float = 1e-5,
    backend: Literal["numpy", "torch", "scipy"] = "numpy",
    device: str = "cpu",
    smoothness: Optional[float] = None,
    prior: Optional[float] = None,
) -> SmplFit:
    """SMPL parameters whose 22 FK joints best match a joint motion, frame by frame.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3), J >= 22
        Joint positions in metres, y-up, SMPL order (first 22 used).
    rest_joints : array_like, shape (>= 22, 3)
        Rest skeleton when no ``body_model`` is given (default: SMPL MALE,
        zero shape, the AIST++ fitting model).
    body_model : BodyModel, optional
        A user's model file (:func:`load_body_model`); needed to fit the shape.
    num_betas : int
        Shape coefficients to fit (0: keep the rest skeleton).
    shape_prior : float
        Weight of the residual ``shape_prior * betas`` (metres per unit).
    max_evaluations : int
        Newton steps at most per frame that the IK leaves further than
        ``tolerance`` (each evaluates that frame's residual once).
    tolerance : float
        Metres: frames whose every joint the IK places this close are not
        refined (default 1e-5, 0.01 mm).
    backend : {"numpy", "torch"}
        ``"torch"`` runs the same code on torch tensors on ``device`` (needs
        torch); ``"scipy"`` is the former name of ``"numpy"``.
    device : str
        torch device for ``backend="torch"`` (e.g. ``"cuda"``).
    smoothness, prior : None
        Deprecated, no effect (a ``FutureWarning`` when given): the weights of
        the former whole-sequence solver's temporal and warm-start terms.

    Returns
    -------
    SmplFit
        ``errors_mm`` holds every frame-joint error of the returned parameters.
    """
    _deprecated(smoothness, prior)
    start = time.perf_counter()
    positions, rest = _validated(joints, rest_joints, body_model, num_betas, tolerance, shape_prior)
    max_evaluations = int(max_evaluations)
    if max_evaluations < 0:
        raise ParameterError(f"max_evaluations must be >= 0, got {max_evaluations}")
    xp, to_array = _namespace(backend, device)
    targets, path = to_array(positions), to_array(path_matrix())
    betas = np.zeros(0)
    # Many tiny products: BLAS threads only add synchronisation on a loaded machine.
    with threadpool_limits(limits=1, user_api="blas"):
        if num_betas:
            betas, rest, world, translation, refined = _fit_shape(
                xp, to_array, targets, body_model, num_betas, path, shape_prior=shape_prior,
                max_iterations=max_evaluations, tolerance=tolerance)
            betas, rest = _to_numpy(betas), _to_numpy(rest)
        else:
            world, translation, refined = _fit_poses(xp, targets, to_array(rest), path,
                                                     max_iterations=max_evaluations, tolerance=tolerance)
    world, translation = _to_numpy(world), _to_numpy(translation)
    poses = _smpl_poses(world)
    fitted = forward_kinematics(poses.reshape(-1, 24, 3)[:, :HML_NUM_JOINTS], rest_joints=rest,
                                parents=T2M_PARENTS, translation=translation)
    return SmplFit(
        poses=poses, translation=translation, betas=betas, rest_joints=np.array(rest),
        errors_mm=1000.0 * np.linalg.norm(fitted - positions, axis=-1),
        frames_per_second=len(positions) / (time.perf_counter() - start), refined_frames=refined,
    )
