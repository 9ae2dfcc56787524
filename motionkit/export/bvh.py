"""BVH of the 22-joint SMPL body (opens in Blender: File > Import > Motion Capture).

Layout
------
- Hierarchy: the first 22 SMPL joints under their SMPL names (``pelvis`` is
  the root), each ``OFFSET`` the rest bone ``J_i - J_parent(i)`` of the
  skeleton the rotations belong to (metres); leaves (feet, head, wrists)
  end in an ``End Site`` continuing their bone by half its length.
- Channels: the root ``Xposition Yposition Zposition Zrotation Yrotation
  Xrotation``, every other joint ``Zrotation Yrotation Xrotation``: local
  rotation ``R = Rz Ry Rx`` in degrees (intrinsic ZYX), i.e. SMPL's local
  axis-angle rotation; root position = pelvis in the world (``J_0 + transl``).
- ``Frame Time`` is ``1 / fps``.  Units: metres, y-up, as SMPL.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..exceptions import ParameterError
from ..io import atomic_write
from ..skeleton import HML_JOINT_NAMES, HML_NUM_JOINTS, T2M_PARENTS

__all__ = ["write_bvh", "bvh_text"]


def _hierarchy_lines(rest: np.ndarray):
    """Hierarchy lines and the depth-first joint order the MOTION columns follow."""
    children = {joint: [c for c in range(1, HML_NUM_JOINTS) if T2M_PARENTS[c] == joint]
                for joint in range(HML_NUM_JOINTS)}
    lines, order = [], []

    def visit(joint: int, depth: int) -> None:
        order.append(joint)
        pad = "\t" * depth
        offset = np.zeros(3) if joint == 0 else rest[joint] - rest[T2M_PARENTS[joint]]
        head = "ROOT" if joint == 0 else "JOINT"
        channels = "6 Xposition Yposition Zposition" if joint == 0 else "3"
        lines.extend([f"{pad}{head} {HML_JOINT_NAMES[joint]}", pad + "{",
                      f"{pad}\tOFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}",
                      f"{pad}\tCHANNELS {channels} Zrotation Yrotation Xrotation"])
        for child in children[joint]:
            visit(child, depth + 1)
        if not children[joint]:
            tip = 0.5 * offset
            lines.extend([f"{pad}\tEnd Site", pad + "\t{", f"{pad}\t\tOFFSET {tip[0]:.6f} {tip[1]:.6f} {tip[2]:.6f}",
                          pad + "\t}"])
        lines.append(pad + "}")

    visit(0, 0)
    return lines, order


def bvh_text(poses, translation, rest_joints, fps: float) -> str:
    """The BVH file of a 22-joint SMPL motion as text (see the module docstring).

    Parameters
    ----------
    poses : array_like, shape (T, 22, 3) or (T, >= 66)
        Local axis-angle rotations (radians), SMPL joint order.
    translation : array_like, shape (T, 3)
        SMPL ``transl`` (metres).
    rest_joints : array_like, shape (>= 22, 3)
        Rest joints of the skeleton (metres).
    fps : float
        Frame rate of the motion.

    Returns
    -------
    str
    """
    from ..util import valid_fps, valid_numeric

    fps = valid_fps(fps)
    poses = valid_numeric(poses, name="poses").astype(np.float64)
    translation = valid_numeric(translation, name="translation")
    rest_joints = valid_numeric(rest_joints, name="rest_joints")
    if poses.ndim == 2 and poses.shape[1] >= 3 * HML_NUM_JOINTS:
        poses = poses[:, : 3 * HML_NUM_JOINTS].reshape(len(poses), HML_NUM_JOINTS, 3)
    if poses.ndim != 3 or poses.shape[1] < HML_NUM_JOINTS or poses.shape[2] != 3:
        raise ParameterError(f"poses must have shape (T, 22, 3) or (T, 66+) axis-angle, got {poses.shape}")
    poses = poses[:, :HML_NUM_JOINTS]
    translation = np.asarray(translation, dtype=np.float64)
    rest = np.asarray(rest_joints, dtype=np.float64)[:HML_NUM_JOINTS]
    if translation.shape != (len(poses), 3) or rest.shape != (HML_NUM_JOINTS, 3):
        raise ParameterError(f"translation must be ({len(poses)}, 3) and rest_joints (22, 3), got "
                             f"{translation.shape} and {rest.shape}")
    if not np.all(np.isfinite(poses)) or not np.all(np.isfinite(translation)):
        raise ParameterError("poses / translation must be finite")
    if len(poses) == 0:
        raise ParameterError("poses have no frames")
    lines, order = _hierarchy_lines(rest)
    angles = Rotation.from_rotvec(poses[:, order].reshape(-1, 3)).as_euler("ZYX", degrees=True)
    angles = angles.reshape(len(poses), -1)
    motion = np.concatenate([translation + rest[0], angles], axis=1)
    table = io.StringIO()
    np.savetxt(table, motion, fmt="%.6f")
    header = ["HIERARCHY", *lines, "MOTION", f"Frames: {len(poses)}", f"Frame Time: {1.0 / fps:.8f}"]
    return "\n".join(header) + "\n" + table.getvalue()


def write_bvh(path, poses, translation, rest_joints, fps: float) -> None:
    """Write :func:`bvh_text` to ``path`` atomically."""
    text = bvh_text(poses, translation, rest_joints, fps)
    atomic_write(Path(path), lambda handle: handle.write(text.encode("ascii")))
