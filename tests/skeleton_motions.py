"""Motions on the KIT-ML and body + hands skeletons, built from real and synthetic SMPL motions.

No public repository holds KIT-ML joint files, so the KIT parity inputs are
SMPL body motions moved onto KIT's 21 joints (``kit_from_smpl``): the same
anatomical points, in millimetres, turned half a turn about +y so that the
body's right side is +x as in KIT's raw offsets.  The reference and motionkit
get the same array; the parity does not depend on how it was made.
"""

from __future__ import annotations

import numpy as np

from motionkit.features import resample
from motionkit.synthetic import turning, walking

#: SMPL joint for each KIT joint (text-to-motion's order); a KIT foot joint is
#: the midpoint of SMPL's ankle and toe.
_KIT_FROM_SMPL = (0, 3, 9, 12, 15, 17, 19, 21, 16, 18, 20, 2, 5, 8, None, 11, 1, 4, 7, None, 10)
_MIDFOOT = {14: (8, 11), 19: (7, 10)}
_HALF_TURN = np.diag([-1.0, 1.0, -1.0])


def kit_from_smpl(joints: np.ndarray, *, fps: float = 20.0) -> np.ndarray:
    """``(T, >= 22, 3)`` SMPL joints (m, y-up) at ``fps`` -> ``(T', 21, 3)`` KIT joints in mm at 12.5 FPS."""
    joints = np.asarray(joints, dtype=np.float64)
    kit = np.empty((len(joints), 21, 3))
    for k, source in enumerate(_KIT_FROM_SMPL):
        kit[:, k] = joints[:, source] if source is not None else joints[:, list(_MIDFOOT[k])].mean(axis=1)
    kit = kit @ _HALF_TURN * 1000.0
    return resample(kit, fps, 12.5) if fps != 12.5 else kit


def kit_motions(amass000021: np.ndarray | None = None) -> dict:
    """Named KIT-skeleton motions (mm, 12.5 FPS); ``kit000021`` (the target) only when the real clip is given."""
    motions = {}
    if amass000021 is not None:
        motions["kit000021"] = kit_from_smpl(amass000021)
    walk = kit_from_smpl(walking(160))
    # A taller subject with longer arms: retargeting must change bone lengths, not directions.
    walk = walk * 1.15
    motions["kit_walking"] = walk
    motions["kit_turning"] = kit_from_smpl(turning(120))
    return motions
