"""A small, independent BVH reader with forward kinematics, for the export round-trip tests.

Written from the BVH format description (hierarchy of OFFSET / CHANNELS, one
MOTION row per frame, rotation channels applied in the order they are listed),
not from motionkit's writer.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def read_bvh(text: str) -> dict:
    """Parse BVH text.

    Returns ``names``, ``parents``, ``offsets`` (J, 3), ``channels`` (per joint), ``frame_time``, ``motion``.
    """
    tokens = text.split()
    names, parents, offsets, channels, stack = [], [], [], [], []
    position, last = 0, None
    while tokens[position] != "MOTION":
        token = tokens[position]
        if token in ("ROOT", "JOINT"):
            names.append(tokens[position + 1])
            parents.append(stack[-1] if stack else -1)
            last = len(names) - 1
            position += 2
        elif token == "End":  # End Site: an offset without channels
            last = None
            position += 2
        elif token == "{":
            stack.append(last)
            position += 1
        elif token == "}":
            stack.pop()
            position += 1
        elif token == "OFFSET":
            values = [float(v) for v in tokens[position + 1 : position + 4]]
            if last is not None:
                offsets.append(values)
            position += 4
        elif token == "CHANNELS":
            count = int(tokens[position + 1])
            channels.append(tokens[position + 2 : position + 2 + count])
            position += 2 + count
        else:
            position += 1
    num_frames = int(tokens[position + 2])
    frame_time = float(tokens[position + 5])
    motion = np.array(tokens[position + 6 :], dtype=np.float64).reshape(num_frames, -1)
    return {"names": names, "parents": parents, "offsets": np.array(offsets), "channels": channels,
            "frame_time": frame_time, "motion": motion}


def bvh_positions(bvh: dict) -> np.ndarray:
    """World positions (T, J, 3) of every joint, in file order."""
    motion = bvh["motion"]
    num_frames, num_joints = len(motion), len(bvh["names"])
    positions = np.zeros((num_frames, num_joints, 3))
    world = [None] * num_joints
    column = 0
    for joint in range(num_joints):
        local = Rotation.identity(num_frames)
        translation = np.zeros((num_frames, 3))
        for channel in bvh["channels"][joint]:
            values = motion[:, column]
            column += 1
            axis = channel[0].lower()
            if channel.endswith("position"):
                translation[:, "xyz".index(axis)] = values
            else:  # each listed rotation applies after (to the right of) the ones before it
                local = local * Rotation.from_euler(axis, values[:, None], degrees=True)
        parent = bvh["parents"][joint]
        offset = bvh["offsets"][joint]
        if parent < 0:
            positions[:, joint] = offset + translation
            world[joint] = local
        else:
            positions[:, joint] = positions[:, parent] + world[parent].apply(offset) + translation
            world[joint] = world[parent] * local
    return positions
