"""SMPL-family bodies in numpy: forward kinematics, the embedded rest skeleton, model files.

- :func:`forward_kinematics`, :func:`smpl_joints`, :func:`smplx_body_joints`, :func:`smplh_joints` (52)
- :data:`SMPL_MALE_REST_JOINTS` (24, 3): SMPL MALE at zero shape (AIST++'s fitting model)
- :func:`load_body_model`: official ``.pkl`` / ``.npz`` files without chumpy
- :func:`safe_load_pickle`: the restricted unpickler (never executes code)
"""

from .kinematics import SMPLH_PARENTS_52, forward_kinematics, smpl_joints, smplh_joints, smplx_body_joints
from .model_files import BodyModel, load_body_model
from .rest import SMPL_MALE_REST_JOINTS, SMPL_MALE_REST_OFFSETS, SMPL_MALE_REST_PELVIS, SMPL_PARENTS_24
from .safe_pickle import Placeholder, UnsafePickleError, safe_load_pickle, to_array

__all__ = [
    "forward_kinematics",
    "smpl_joints",
    "smplx_body_joints",
    "smplh_joints",
    "SMPLH_PARENTS_52",
    "BodyModel",
    "load_body_model",
    "SMPL_MALE_REST_JOINTS",
    "SMPL_MALE_REST_OFFSETS",
    "SMPL_MALE_REST_PELVIS",
    "SMPL_PARENTS_24",
    "Placeholder",
    "UnsafePickleError",
    "safe_load_pickle",
    "to_array",
]
