"""Take motions elsewhere: SMPL parameter files, BVH, meshes (trimesh).

- :func:`save_smpl_params`, :func:`load_smpl_params`: AIST++ pickle / ``.npz`` of SMPL parameters
- :func:`write_bvh`: 22-joint SMPL hierarchy
- :func:`body_meshes`, :func:`skeleton_meshes`, :func:`write_mesh_sequence`, :func:`write_glb`
"""

from .bvh import write_bvh
from .smpl_params import SmplParams, load_smpl_params, save_smpl_params

__all__ = ["write_bvh", "SmplParams", "load_smpl_params", "save_smpl_params"]
