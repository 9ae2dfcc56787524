"""SMPL-family bodies in numpy: forward kinematics, the embedded rest skeleton, model files.

- :func:`forward_kinematics`, :func:`smpl_joints`, :func:`smplx_body_joints`, :func:`smplh_joints` (52)
- :data:`SMPL_MALE_REST_JOINTS` (24, 3): SMPL MALE at zero shape (AIST++'s fitting model)
- :func:`fit_smpl`: SMPL parameters of a joint motion (closed-form IK per frame, Newton steps where
  it is not exact); :func:`resample_smpl_params`: slerp SMPL parameters to another frame rate
- :func:`lbs_vertices`, :func:`load_skinning_model`: linear blend skinning (mesh vertices)
- :func:`load_body_model`: official ``.pkl`` / ``.npz`` files without chumpy
- :func:`safe_load_pickle`: the restricted unpickler (never executes code)
"""

from .fit import SmplFit, fit_smpl, frame_ranges
from .kinematics import SMPLH_PARENTS_52, forward_kinematics, smpl_joints, smplh_joints, smplx_body_joints
from .lbs import SkinningModel, lbs_vertices, load_skinning_model
from .model_files import BodyModel, load_body_model
from .pose_resample import resample_smpl_params
from .rest import SMPL_MALE_REST_JOINTS, SMPL_MALE_REST_OFFSETS, SMPL_MALE_REST_PELVIS, SMPL_PARENTS_24
from .safe_pickle import Placeholder, UnsafePickleError, safe_load_pickle, to_array

__all__ = [
    "forward_kinematics",
    "fit_smpl",
    "SmplFit",
    "frame_ranges",
    "resample_smpl_params",
    "smpl_joints",
    "smplx_body_joints",
    "smplh_joints",
    "SMPLH_PARENTS_52",
    "BodyModel",
    "load_body_model",
    "SkinningModel",
    "lbs_vertices",
    "load_skinning_model",
    "SMPL_MALE_REST_JOINTS",
    "SMPL_MALE_REST_OFFSETS",
    "SMPL_MALE_REST_PELVIS",
    "SMPL_PARENTS_24",
    "Placeholder",
    "UnsafePickleError",
    "safe_load_pickle",
    "to_array",
]
