"""Meshes of a motion with trimesh: SMPL bodies (linear blend skinning) or a joint skeleton.

Files
-----
- a sequence: ``<stem>_00000.obj`` (or ``.ply``), one file per frame, the
  same vertex count and faces in every file;
- one ``.glb`` scene: one node per frame, named ``frame_00000`` ... in frame
  order, each holding that frame's mesh (geometry ``mesh_00000``), all in
  the world frame (metres, y-up); the scene's ``extras`` carry ``fps`` and
  ``num_frames``.  glTF has no per-frame visibility, so a viewer shows every
  frame at once; import into Blender and key the visibility per node, or
  export a sequence instead.

Without a body-model file, :func:`skeleton_meshes` builds a capsule per bone
and a sphere per joint, so every joint motion can be exported.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import MissingDependencyError, ParameterError
from ..io import atomic_write
from ..skeleton import T2M_PARENTS
from ..util import valid_joints

__all__ = ["body_meshes", "skeleton_meshes", "write_mesh_sequence", "write_glb"]


def _trimesh():
    try:
        import trimesh
    except ImportError as error:  # pragma: no cover - trimesh is a core dependency
        raise MissingDependencyError("mesh export needs trimesh: pip install trimesh") from error
    return trimesh


def body_meshes(model, poses, *, betas=None, translation=None):
    """SMPL-family body meshes per frame.

    Parameters
    ----------
    model : motionkit.body.SkinningModel
    poses : array_like, shape (T, 3 J)
        Axis-angle of all the model's J joints.
    betas : array_like, shape (B,), optional
    translation : array_like, shape (T, 3), optional

    Returns
    -------
    vertices : np.ndarray, shape (T, V, 3)
    faces : np.ndarray, shape (F, 3)
    """
    from ..body.lbs import lbs_vertices

    vertices, _ = lbs_vertices(model, poses, betas=betas, translation=translation)
    return vertices, model.faces


def skeleton_meshes(joints, *, bone_radius: float = 0.02, joint_radius: float = 0.03):
    """Capsule-per-bone, sphere-per-joint meshes of a 22-joint motion.

    Parameters
    ----------
    joints : array_like, shape (T, J, 3), J >= 22
        Joint positions (metres); the first 22 (SMPL order) are used.
    bone_radius, joint_radius : float
        Radii in metres.

    Returns
    -------
    vertices : np.ndarray, shape (T, V, 3)
    faces : np.ndarray, shape (F, 3)
    """
    trimesh = _trimesh()
    positions = np.asarray(valid_joints(joints, min_joints=22, min_frames=1), dtype=np.float64)[:, :22]
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=joint_radius)
    # trimesh's capsule is centred on the origin along z, its caps' centres at z = +-0.5:
    # the upper half follows the child joint, the lower half stays at the parent.
    capsule = trimesh.creation.capsule(height=1.0, radius=bone_radius, count=[8, 8])
    parts_vertices, parts_faces, offset = [], [], 0
    for joint in range(22):
        parts_vertices.append(positions[:, joint, None, :] + sphere.vertices)
        parts_faces.append(sphere.faces + offset)
        offset += len(sphere.vertices)
    for child in range(1, 22):
        bone = positions[:, child] - positions[:, T2M_PARENTS[child]]
        parts_vertices.append(_placed_capsule(capsule.vertices, positions[:, T2M_PARENTS[child]], bone))
        parts_faces.append(capsule.faces + offset)
        offset += len(capsule.vertices)
    return np.concatenate(parts_vertices, axis=1), np.concatenate(parts_faces)


def _placed_capsule(vertices: np.ndarray, start: np.ndarray, bone: np.ndarray) -> np.ndarray:
    """Capsule vertices (V, 3) placed from ``start`` along ``bone`` (T, 3), per frame -> (T, V, 3)."""
    length = np.linalg.norm(bone, axis=1)
    # A zero-length bone (a frozen or degenerate skeleton) has no direction: any unit axis
    # gives the same collapsed capsule, a sphere at the joint (0 / 0 gave NaN vertices).
    axis = np.where(length[:, None] > 1e-9, bone / np.maximum(length, 1e-9)[:, None], [[0.0, 0.0, 1.0]])
    # An orthonormal frame (u, v, axis) per frame; the helper avoids being parallel to the axis.
    helper = np.where(np.abs(axis[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(axis, u)
    upper = vertices[:, 2] > 0
    along = np.where(upper[None, :], vertices[None, :, 2] - 0.5 + length[:, None], vertices[None, :, 2] + 0.5)
    return (start[:, None, :] + vertices[None, :, 0, None] * u[:, None, :]
            + vertices[None, :, 1, None] * v[:, None, :] + along[:, :, None] * axis[:, None, :])


def _finite_vertices(vertices) -> np.ndarray:
    vertices = np.asarray(vertices)
    if vertices.ndim != 3 or vertices.shape[0] < 1 or vertices.shape[2] != 3:
        raise ParameterError(f"vertices must have shape (T >= 1, V, 3), got {vertices.shape}")
    if not np.all(np.isfinite(vertices)):
        raise ParameterError("the meshes have NaN or inf vertices (the motion's values overflow); nothing written")
    return vertices


def write_mesh_sequence(directory, stem: str, vertices, faces, *, file_format: Literal["obj", "ply"] = "obj") -> list:
    """One mesh file per frame, ``<directory>/<stem>_00000.<format>`` ...; returns the paths."""
    trimesh = _trimesh()
    vertices = _finite_vertices(vertices)
    if file_format not in ("obj", "ply"):
        raise ParameterError(f"file_format must be 'obj' or 'ply', got {file_format!r}")
    paths = []
    for frame, frame_vertices in enumerate(np.asarray(vertices)):  # one file per frame: the loop is the I/O
        mesh = trimesh.Trimesh(frame_vertices, faces, process=False)
        data = mesh.export(file_type=file_format)
        data = data.encode("utf-8") if isinstance(data, str) else data
        path = Path(directory) / f"{stem}_{frame:05d}.{file_format}"
        atomic_write(path, lambda handle, data=data: handle.write(data))
        paths.append(path)
    return paths


def write_glb(path, vertices, faces, *, fps: float) -> None:
    """One ``.glb`` scene, one node per frame (see the module docstring for the layout)."""
    trimesh = _trimesh()
    vertices = _finite_vertices(vertices)
    scene = trimesh.Scene()
    for frame, frame_vertices in enumerate(np.asarray(vertices)):
        scene.add_geometry(trimesh.Trimesh(frame_vertices, faces, process=False),
                           node_name=f"frame_{frame:05d}", geom_name=f"mesh_{frame:05d}")
    scene.metadata["extras"] = {"fps": float(fps), "num_frames": len(vertices)}
    buffer = io.BytesIO(scene.export(file_type="glb"))
    atomic_write(Path(path), lambda handle: handle.write(buffer.getvalue()))
