"""AMASS SMPL-H ``.npz`` files -> joint positions, as HumanML3D's ``raw_pose_processing.ipynb`` does.

Reference (EricGuo5513/HumanML3D ``amass_to_pose``; data_formats.md §4.1):

1. ``down_sample = int(fps / 20)``; ``poses[::down_sample]``, ``trans[::down_sample]``
   **before** the body model (so 59.94 FPS keeps every 2nd frame = 29.97 FPS and
   250 FPS every 12th = 20.8 FPS, both then treated as 20 FPS);
2. SMPL-H ``BodyModel`` of the file's gender with ``betas[:10]`` (DMPLs enter only
   the vertices): the 52 joints ``Jtr``;
3. ``np.dot(Jtr, [[1,0,0],[0,0,1],[0,1,0]])``: (x, y, z) -> (x, z, y), a
   reflection that :mod:`.humanml3d_build` turns into a rotation with ``x *= -1``.

Reading accepts what real AMASS files hold: ``mocap_framerate`` or
``mocap_frame_rate``, ``trans`` or ``transl``, the gender as ``str`` or
``bytes`` (0-d arrays), frame rates such as 120.00004, extra members (DMPLs,
markers) ignored; it goes through :func:`motionkit.io.load_npz`, so object
arrays, zip bombs and over-long members are refused from their headers.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..body import load_body_model, smplh_joints
from ..exceptions import MotionkitError
from ..io import load_npz
from .dataset import InputError

__all__ = ["AmassMotion", "read_amass", "model_gender", "SmplhModels", "amass_joints", "Z_UP_TO_Y_UP",
           "REFERENCE_NUM_BETAS"]

#: The reference's ``trans_matrix``: ``p @ M`` maps (x, y, z) to (x, z, y).
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
#: Shape coefficients the reference uses (``num_betas = 10``).
REFERENCE_NUM_BETAS = 10
_FPS_KEYS = ("mocap_framerate", "mocap_frame_rate", "frame_rate", "fps")
_TRANS_KEYS = ("trans", "transl")


@dataclass(frozen=True)
class AmassMotion:
    """The members of an AMASS file that joints need.

    Attributes
    ----------
    poses : np.ndarray, shape (T, 156)
        SMPL-H axis-angle poses, radians, in the file's dtype (float32 or
        float64; not yet checked for NaN: :func:`amass_joints` checks the
        frames it poses).
    trans : np.ndarray, shape (T, 3)
        Root translation, metres, z-up, in the file's dtype.
    betas : np.ndarray, shape (B,), float64
    gender : str or bytes
        As stored (``bytes`` in some real files).
    fps : float
        ``mocap_framerate`` (e.g. 120.00004577636719).
    """

    poses: np.ndarray
    trans: np.ndarray
    betas: np.ndarray
    gender: object
    fps: float


def _member_key(archive, keys, name: str, path: str) -> str:
    for key in keys:
        if key in archive.files:
            return key
    raise InputError(f"{path}: no {name} member (looked for {', '.join(keys)})")


def _member(archive, keys, name: str, path: str) -> np.ndarray:
    # CheckedNpz: header checked (numeric dtype, frames and bytes within the limits) before
    # the member is decompressed, so a zip bomb costs its header only.
    return archive[_member_key(archive, keys, name, path)]


def _float_array(value, name: str, path: str) -> np.ndarray:
    value = np.asarray(value)
    if value.dtype.kind not in "fiu":
        raise InputError(f"{path}: {name} must be numeric, got dtype {value.dtype}")
    return value


def read_amass(raw, *, path: str = "<bytes>") -> AmassMotion:
    """Read an AMASS SMPL-H ``.npz`` (bytes or a path) through :func:`motionkit.io.load_npz`.

    Every member's header is checked before its data is decompressed (numeric
    dtypes, at most ``MOTIONKIT_MAX_FRAMES`` frames and ``MOTIONKIT_MAX_INPUT_BYTES``
    bytes in all, no member listed twice); ``gender`` is read as one short
    string (``str`` or ``bytes``).  Nothing is unpickled.

    Raises
    ------
    motionkit.MotionkitError
        (:class:`motionkit.convert.InputError` or
        :class:`motionkit.io.InputFileError`): not a regular file or not an
        npz, a member over a limit, a missing member, wrong shapes, non-finite
        values, a SMPL-X (165-d) file, or a frame rate that is not a positive
        number.
    """
    if not isinstance(raw, (bytes, bytearray)) and path == "<bytes>":
        path = str(raw)
    try:
        archive = load_npz(raw, name=path)
    except OSError as error:
        raise InputError(f"{path}: cannot read ({error.strerror or error})") from None
    with archive:
        # Kept in the stored dtype: only the frames a clip uses are converted (and checked) later.
        poses = _float_array(_member(archive, ("poses",), "poses", path), "poses", path)
        trans = _float_array(_member(archive, _TRANS_KEYS, "translation", path), "trans", path)
        betas = _float_array(_member(archive, ("betas",), "betas", path), "betas", path)
        gender = archive.text(_member_key(archive, ("gender",), "gender", path))
        fps_value = np.asarray(_member(archive, _FPS_KEYS, "frame rate", path))
    betas = betas.astype(np.float64).reshape(-1)
    if poses.ndim != 2 or poses.shape[1] != 156:
        smplx = poses.ndim == 2 and poses.shape[1] == 165
        hint = " (an SMPL-X file: HumanML3D is built from the SMPL-H release)" if smplx else ""
        raise InputError(f"{path}: poses must have shape (T, 156) (SMPL-H), got {poses.shape}{hint}")
    if trans.shape != (len(poses), 3):
        raise InputError(f"{path}: trans must have shape ({len(poses)}, 3), got {trans.shape}")
    if fps_value.size != 1 or fps_value.dtype.kind not in "fiu" or not (0 < float(fps_value) < 1e5):
        raise InputError(f"{path}: the frame rate must be a positive number, got {fps_value!r}")
    if not np.all(np.isfinite(betas)):
        raise InputError(f"{path}: betas contains NaN or inf values")
    return AmassMotion(poses=poses, trans=trans, betas=betas, gender=gender, fps=float(fps_value))


def model_gender(gender, *, rule: Literal["humanml3d", "fixed"] = "humanml3d") -> str:
    """Which body model a file's gender selects.

    ``"humanml3d"``: the reference's ``bdata['gender'] == 'male'`` -- the male
    model only for the *str* ``'male'``; every other value, including the
    bytes ``b'male'`` of some real files (numpy compares bytes and str as
    unequal) and ``'neutral'``, gets the female model.  ``"fixed"``: bytes
    decoded, case and spaces ignored, ``male`` / ``female`` / ``neutral``.
    """
    if rule == "humanml3d":
        return "male" if isinstance(gender, str) and gender == "male" else "female"
    text = gender.decode("utf-8", "replace") if isinstance(gender, bytes) else str(gender)
    text = text.strip().lower()
    if text not in ("male", "female", "neutral"):
        raise InputError(f"unknown gender {gender!r} (expected male, female or neutral)")
    return text


class SmplhModels:
    """Gendered SMPL-H model files of a folder, loaded on first use.

    Looks, for gender ``g``, for ``g/model.npz`` (the AMASS / HumanML3D layout
    ``body_models/smplh/{male,female}/model.npz``), then ``SMPLH_{G}.npz``,
    ``SMPLH_{G}.pkl``, ``SMPLH_{g}.pkl`` (MANO download).  Picklable (the
    runner sends it to worker processes); each process loads what it needs.
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        self._loaded: dict = {}

    def candidates(self, gender: str) -> list:
        return [self.folder / gender / "model.npz", self.folder / f"SMPLH_{gender.upper()}.npz",
                self.folder / f"SMPLH_{gender.upper()}.pkl", self.folder / f"SMPLH_{gender}.pkl",
                self.folder / f"SMPLH_{gender}.npz"]

    def path(self, gender: str):
        """The model file used for ``gender``, or None."""
        return next((p for p in self.candidates(gender) if p.is_file()), None)

    def get(self, gender: str):
        if gender not in self._loaded:
            path = self.path(gender)
            if path is None:
                tried = ", ".join(str(p.relative_to(self.folder)) for p in self.candidates(gender))
                raise InputError(f"no SMPL-H body model for gender {gender!r} in {self.folder} (looked for {tried})")
            try:
                model = load_body_model(path)
            except MotionkitError as error:
                raise InputError(str(error)) from None
            if model.num_joints != 52:
                raise InputError(f"{path} is a {model.model_type} model ({model.num_joints} joints), not SMPL-H (52)")
            self._loaded[gender] = model
        return self._loaded[gender]

    def __getstate__(self):
        return {"folder": self.folder, "_loaded": {}}


def amass_joints(motion: AmassMotion, model, *, frames=None, num_joints: int = 52) -> np.ndarray:
    """SMPL-H joints of (some frames of) a motion, in the reference's (x, z, y) axes.

    Parameters
    ----------
    motion : AmassMotion
    model : motionkit.body.BodyModel
        The SMPL-H model of the subject's gender.
    frames : array_like of int, optional
        Source frame indices to pose (default all); FK is per frame, so posing
        only the frames a crop keeps gives the same positions.
    num_joints : int
        52 (hands included) or 22 (the body, all HumanML3D needs).

    Returns
    -------
    np.ndarray, shape (len(frames), num_joints, 3), float64
        ``Jtr @ Z_UP_TO_Y_UP`` with ``betas[:10]``.
    """
    frames = slice(None) if frames is None else np.asarray(frames)
    betas = motion.betas[:REFERENCE_NUM_BETAS]
    poses = np.asarray(motion.poses[frames, : 3 * num_joints], dtype=np.float64)
    trans = np.asarray(motion.trans[frames], dtype=np.float64)
    if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(trans))):
        raise InputError("poses or trans contain NaN or inf values in the frames of the clip")
    joints = smplh_joints(poses, rest_joints=model.rest_joints(betas), parents=model.parents,
                          translation=trans, num_joints=num_joints)
    return joints @ Z_UP_TO_Y_UP
