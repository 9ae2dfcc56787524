"""A skeleton as data: what the HumanML3D-style representation needs to know about a body.

HumanML3D's 263 numbers per frame, KIT-ML's 251 and the body + hands 623 of
Motion-X / HumanTOMATO are one recipe on three skeletons.  The reference code
bases copy the recipe and change a handful of module globals (raw offsets,
kinematic chains, foot / face / leg indices, the contact threshold and the
target skeleton); a :class:`SkeletonSpec` holds exactly those, and
:func:`motionkit.features.joints_to_features` / ``features_to_joints`` take one.

Shipped specs (see ``docs/representation.md``):

- :data:`HML22`: HumanML3D, 22 SMPL body joints, metres, 20 FPS, 263 channels
  (EricGuo5513/HumanML3D ``paramUtil.py``, ``motion_representation.ipynb``);
- :data:`KIT21`: KIT-ML, 21 MMM joints, millimetres, 12.5 FPS, 251 channels
  (``kit_raw_offsets`` / ``kit_kinematic_chain`` and the KIT branch of
  EricGuo5513/text-to-motion ``scripts/motion_process.py``).  Its target
  skeleton is frame 0 of KIT-ML's ``joints/03950_gt.npy``, which motionkit
  does not ship: build the spec with :func:`with_target` from that file;
- :data:`BODY_HANDS52`: SMPL-H / SMPL-X body + 30 finger joints, metres,
  20 FPS, 623 channels (IDEA-Research/Motion-X ``tomato_represenation/``,
  ``t2m_body_hand_kinematic_chain``; target: frame 0 of HumanML3D's
  ``joints/000021.npy``, all 52 joints).
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np

from .exceptions import ParameterError
from .skeleton import (
    FACE_JOINTS,
    HML_LEFT_RIGHT_PAIRS,
    HML_TARGET_BONE_LENGTHS,
    LEFT_FOOT_JOINTS,
    LEG_LENGTH_JOINTS,
    RIGHT_FOOT_JOINTS,
    SMPL_JOINT_NAMES,
    T2M_KINEMATIC_CHAIN,
    T2M_PARENTS,
    T2M_RAW_OFFSETS,
)

#: Metres per unit of each supported length unit.
UNIT_METRES = MappingProxyType({"m": 1.0, "mm": 0.001})


@dataclasses.dataclass(frozen=True, eq=False)
class SkeletonSpec:
    """Everything the representation needs about one skeleton.

    Attributes
    ----------
    name : str
        Short name (``"hml22"``, ``"kit21"``, ``"body_hands52"``).
    joint_names : tuple of str, length J
    parents : np.ndarray of int, shape (J,)
        Parent of each joint, -1 for the root (joint 0); every parent comes
        before its child.
    raw_offsets : np.ndarray, shape (J, 3)
        Rest direction of every bone in the canonical frame: a signed unit
        axis (row 0, the root, is zero).
    kinematic_chain : tuple of tuple of int
        The reference's chains; the first bone of a chain is a rotation
        relative to the root rotation (the reference's rule).
    face_joints : (int, int, int, int)
        ``(r_hip, l_hip, r_shoulder, l_shoulder)`` in the reference's order
        (``face_joint_indx``).
    left_foot, right_foot : (int, int)
        Ankle and toe joints of the contact labels (``fid_l``, ``fid_r``).
    leg_joints : (int, int)
        The two joints whose bones' lengths scale the root trajectory
        (``l_idx1``, ``l_idx2``).
    up_joints : (int, int)
        Two joints along the spine (root, neck): the z-up check of the input.
    contact_threshold : float
        Squared displacement per frame under which a foot joint is in contact,
        in ``units ** 2``.
    units : {"m", "mm"}
    fps : float
        The frame rate the dataset's features are made at.
    target_lengths : np.ndarray, shape (J,), or None
        Bone lengths of the target skeleton (0 for the root); None when the
        target must be supplied (:func:`with_target`).
    target_source : str
        Where the target skeleton comes from.
    left_right_pairs : tuple of (int, int)
        Mirror pairs (left joint, right joint).
    """

    name: str
    joint_names: tuple
    parents: np.ndarray
    raw_offsets: np.ndarray
    kinematic_chain: tuple
    face_joints: tuple
    left_foot: tuple
    right_foot: tuple
    leg_joints: tuple
    up_joints: tuple
    contact_threshold: float
    units: str
    fps: float
    target_lengths: np.ndarray | None
    target_source: str
    left_right_pairs: tuple

    def __post_init__(self):
        _check_spec(self)

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self.joint_names)

    @property
    def dim(self) -> int:
        """Channels per frame: ``8 + 9 (J - 1) + 3 J`` (263, 251, 623)."""
        return 8 + 9 * (self.n_joints - 1) + 3 * self.n_joints

    @property
    def metres_per_unit(self) -> float:
        """1.0 for metres, 0.001 for millimetres."""
        return UNIT_METRES[self.units]

    def __repr__(self) -> str:
        return f"SkeletonSpec({self.name!r}, {self.n_joints} joints, {self.dim} channels, {self.units}, {self.fps} FPS)"


def _frozen(array, dtype) -> np.ndarray:
    array = np.array(array, dtype=dtype)
    array.setflags(write=False)
    return array


def _check_spec(spec: SkeletonSpec) -> None:
    """Refuse a spec the representation cannot use (one-line ParameterError)."""
    n = len(spec.joint_names)
    parents = np.asarray(spec.parents)
    offsets = np.asarray(spec.raw_offsets, dtype=np.float64)
    if parents.shape != (n,) or offsets.shape != (n, 3) or n < 2:
        raise ParameterError(f"spec {spec.name!r}: parents (J,) and raw_offsets (J, 3) must match its {n} joint names")
    if parents[0] != -1 or not (parents[1:] >= 0).all() or not (parents[1:] < np.arange(1, n)).all():
        raise ParameterError(f"spec {spec.name!r}: joint 0 must be the root and every parent must come before its child")
    if not np.array_equal(np.abs(offsets[1:]).sum(axis=1), np.ones(n - 1)) or not (np.abs(offsets[1:]).max(axis=1) == 1).all():
        raise ParameterError(f"spec {spec.name!r}: every raw offset must be a signed unit axis such as (0, -1, 0)")
    chain_parents = np.full(n, -1)
    for chain in spec.kinematic_chain:
        for parent, child in zip(chain[:-1], chain[1:]):
            chain_parents[child] = parent
    if not np.array_equal(chain_parents, parents):
        raise ParameterError(f"spec {spec.name!r}: the kinematic chains must visit every joint once, with its parent")
    named = (*spec.face_joints, *spec.left_foot, *spec.right_foot, *spec.leg_joints, *spec.up_joints,
             *(j for pair in spec.left_right_pairs for j in pair))
    if not all(0 <= int(j) < n for j in named):
        raise ParameterError(f"spec {spec.name!r}: a face / foot / leg / up / mirror joint is not one of its {n} joints")
    if spec.units not in UNIT_METRES:
        raise ParameterError(f"spec {spec.name!r}: units must be one of {tuple(UNIT_METRES)}, got {spec.units!r}")
    if spec.target_lengths is not None and np.asarray(spec.target_lengths).shape != (n,):
        raise ParameterError(f"spec {spec.name!r}: target_lengths must have shape ({n},)")


def with_target(spec: SkeletonSpec, joints, *, source: str = "user") -> SkeletonSpec:
    """``spec`` with the target skeleton of frame 0 of ``joints (T, J', 3)`` (J' >= J).

    The reference's ``tgt_skel.get_offsets_joints(example_data[0])``: every
    bone's length on frame 0, rounded to float32 (the reference stores its
    offsets in a float32 tensor).  For KIT-ML pass ``joints/03950_gt.npy``.
    """
    from .util import valid_joints

    frame0 = valid_joints(joints, min_joints=spec.n_joints, min_frames=1)[0, : spec.n_joints].astype(np.float64)
    bones = frame0[1:] - frame0[spec.parents[1:]]
    lengths = np.concatenate([[0.0], np.sqrt((bones * bones).sum(axis=1))]).astype(np.float32).astype(np.float64)
    if not (lengths[1:] > 0).all():
        raise ParameterError(f"the target skeleton of {spec.name!r} has a zero-length bone on frame 0 ({source})")
    return dataclasses.replace(spec, target_lengths=_frozen(lengths, np.float64), target_source=source)


HML22 = SkeletonSpec(
    name="hml22",
    joint_names=SMPL_JOINT_NAMES[:22],
    parents=T2M_PARENTS,
    raw_offsets=_frozen(T2M_RAW_OFFSETS, np.float64),
    kinematic_chain=T2M_KINEMATIC_CHAIN,
    face_joints=FACE_JOINTS,
    left_foot=LEFT_FOOT_JOINTS,
    right_foot=RIGHT_FOOT_JOINTS,
    leg_joints=LEG_LENGTH_JOINTS,
    up_joints=(0, 12),
    contact_threshold=0.002,
    units="m",
    fps=20.0,
    target_lengths=_frozen(HML_TARGET_BONE_LENGTHS, np.float64),
    target_source="HumanML3D joints/000021.npy, frame 0",
    left_right_pairs=HML_LEFT_RIGHT_PAIRS,
)

#: The 30 finger joints of SMPL-H (joints 22-51; SMPL-X 25-54): 15 left then
#: 15 right, each hand index, middle, pinky, ring, thumb, 3 joints each
#: (``smplx/joint_names.py``).
HAND_JOINT_NAMES = tuple(
    f"{side}_{finger}{k}"
    for side in ("left", "right")
    for finger in ("index", "middle", "pinky", "ring", "thumb")
    for k in (1, 2, 3)
)
#: Parents of the 52 SMPL-H joints (the model's ``kintree_table[0]``).
BODY_HANDS_PARENTS = _frozen(
    list(T2M_PARENTS) + [p for wrist in (20, 21) for base in range(5) for p in
                         (wrist, 22 + 15 * (wrist - 20) + 3 * base, 23 + 15 * (wrist - 20) + 3 * base)],
    np.int64,
)
#: Motion-X's finger chains (``t2m_left_hand_chain``, ``t2m_right_hand_chain``
#: of ``tomato_represenation/paramUtil.py``), in its order.
BODY_HANDS_KINEMATIC_CHAIN = T2M_KINEMATIC_CHAIN + (
    (20, 22, 23, 24), (20, 34, 35, 36), (20, 25, 26, 27), (20, 31, 32, 33), (20, 28, 29, 30),
    (21, 43, 44, 45), (21, 46, 47, 48), (21, 40, 41, 42), (21, 37, 38, 39), (21, 49, 50, 51),
)
#: Frame-0 bone lengths (m) of the 30 finger joints of HumanML3D's
#: ``joints/000021.npy`` (the target of Motion-X's ``tgt_offsets``), rounded to
#: float32; derived once from the file (``with_target``), see docs/representation.md.
_HAND_TARGET_LENGTHS = (
    0.10839950293302536, 0.03320467099547386, 0.023344995453953743, 0.11377240717411041, 0.032046087086200714,
    0.02473384700715542, 0.09919522702693939, 0.02045539580285549, 0.01981840282678604, 0.10512068122625351,
    0.0296731349080801, 0.024619417265057564, 0.055921949446201324, 0.03189130872488022, 0.027358539402484894,
    0.10787037014961243, 0.033876460045576096, 0.023438015952706337, 0.11299841850996017, 0.03209691122174263,
    0.024502722546458244, 0.09865529090166092, 0.020352566614747047, 0.019661903381347656, 0.10453426837921143,
    0.029580408707261086, 0.024668777361512184, 0.055320292711257935, 0.03227792680263519, 0.02779547870159149,
)

BODY_HANDS52 = SkeletonSpec(
    name="body_hands52",
    joint_names=SMPL_JOINT_NAMES[:22] + HAND_JOINT_NAMES,
    parents=BODY_HANDS_PARENTS,
    raw_offsets=_frozen(np.concatenate([T2M_RAW_OFFSETS, np.repeat([[1.0, 0, 0], [-1.0, 0, 0]], 15, axis=0)]),
                        np.float64),
    kinematic_chain=BODY_HANDS_KINEMATIC_CHAIN,
    face_joints=FACE_JOINTS,
    left_foot=LEFT_FOOT_JOINTS,
    right_foot=RIGHT_FOOT_JOINTS,
    leg_joints=LEG_LENGTH_JOINTS,
    up_joints=(0, 12),
    contact_threshold=0.002,
    units="m",
    fps=20.0,
    target_lengths=_frozen(np.concatenate([HML_TARGET_BONE_LENGTHS, _HAND_TARGET_LENGTHS]), np.float64),
    target_source="HumanML3D joints/000021.npy, frame 0 (52 joints)",
    left_right_pairs=HML_LEFT_RIGHT_PAIRS + tuple((22 + k, 37 + k) for k in range(15)),
)

#: KIT-ML's 21 MMM joints as text-to-motion orders them.  The reference names
#: none; the names follow its own labels (``fid_r = [14, 15]`` is the right
#: foot, so chain 0-11..15 is the right leg and 3-5-6-7 the right arm; chains
#: ``kit_kinematic_chain``: spine 0-4, arms from 3, legs from 0).  KIT's raw
#: offsets put joints 5 and 11 at +x while the reference's frame-0 turn (from
#: ``face_joint_indx = [11, 16, 5, 8]``) puts that side at -x, so the swings of
#: the hips and shoulders are near half turns: see docs/representation.md.
KIT_JOINT_NAMES = (
    "root", "torso", "chest", "neck", "head",
    "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow", "left_wrist",
    "right_hip", "right_knee", "right_ankle", "right_foot", "right_toe",
    "left_hip", "left_knee", "left_ankle", "left_foot", "left_toe",
)
KIT_KINEMATIC_CHAIN = ((0, 11, 12, 13, 14, 15), (0, 16, 17, 18, 19, 20), (0, 1, 2, 3, 4), (3, 5, 6, 7), (3, 8, 9, 10))
KIT_RAW_OFFSETS = _frozen(
    [[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0], [1, 0, 0], [0, -1, 0], [0, -1, 0], [-1, 0, 0],
     [0, -1, 0], [0, -1, 0], [1, 0, 0], [0, -1, 0], [0, -1, 0], [0, 0, 1], [0, 0, 1], [-1, 0, 0], [0, -1, 0],
     [0, -1, 0], [0, 0, 1], [0, 0, 1]],
    np.float64,
)
KIT_PARENTS = _frozen([-1, 0, 1, 2, 3, 3, 5, 6, 3, 8, 9, 0, 11, 12, 13, 14, 0, 16, 17, 18, 19], np.int64)

KIT21 = SkeletonSpec(
    name="kit21",
    joint_names=KIT_JOINT_NAMES,
    parents=KIT_PARENTS,
    raw_offsets=KIT_RAW_OFFSETS,
    kinematic_chain=KIT_KINEMATIC_CHAIN,
    face_joints=(11, 16, 5, 8),
    left_foot=(19, 20),
    right_foot=(14, 15),
    leg_joints=(17, 18),
    up_joints=(0, 3),
    contact_threshold=0.05,
    units="mm",
    fps=12.5,
    target_lengths=None,
    target_source="KIT-ML joints/03950_gt.npy, frame 0 (not shipped: pass it to with_target)",
    left_right_pairs=((8, 5), (9, 6), (10, 7), (16, 11), (17, 12), (18, 13), (19, 14), (20, 15)),
)

#: The shipped specs by name.
SPECS = MappingProxyType({spec.name: spec for spec in (HML22, KIT21, BODY_HANDS52)})


def spec_named(name: str) -> SkeletonSpec:
    """The shipped spec called ``name`` (``hml22``, ``kit21``, ``body_hands52``)."""
    if name not in SPECS:
        raise ParameterError(f"unknown skeleton {name!r}; expected one of {tuple(SPECS)}")
    return SPECS[name]


def spec_for_dim(dim: int) -> SkeletonSpec:
    """The shipped spec whose features have ``dim`` channels (263, 251 or 623)."""
    for spec in SPECS.values():
        if spec.dim == dim:
            return spec
    raise ParameterError(f"no skeleton has {dim} channels per frame; expected one of "
                         f"{tuple(spec.dim for spec in SPECS.values())} ({', '.join(SPECS)})")


def smplx_body_hand_joints(joints) -> np.ndarray:
    """The 52 body + hand joints of SMPL-X positions ``(T, >= 55, 3)``: joints 0-21 and 25-54."""
    array = np.asarray(joints)
    if array.ndim != 3 or array.shape[1] < 55:
        raise ParameterError(f"SMPL-X body + hands need (T, >= 55, 3) joints, got {array.shape}")
    return np.concatenate([array[:, :22], array[:, 25:55]], axis=1)
