"""Skeleton constants against their sources."""

import numpy as np

from motionkit import skeleton


def test_chains_imply_the_smpl_parents():
    parents = np.full(22, -1)
    for chain in skeleton.T2M_KINEMATIC_CHAIN:
        for parent, child in zip(chain, chain[1:]):
            parents[child] = parent
    np.testing.assert_array_equal(parents, skeleton.SMPL_PARENTS[:22])
    assert len(skeleton.SMPL_JOINT_NAMES) == len(skeleton.SMPL_PARENTS) == 24
    assert all(skeleton.SMPL_PARENTS[i] < i for i in range(1, 24))


def test_embedded_target_skeleton_is_frame0_of_clip_000021(humanml3d_dir):
    frame0 = np.load(humanml3d_dir / "joints" / "000021.npy")[0, :22]
    lengths = skeleton.bone_lengths(frame0)
    # The reference rounds the lengths to float32.
    np.testing.assert_array_equal(lengths.astype(np.float32), skeleton.HML_TARGET_BONE_LENGTHS.astype(np.float32))
    np.testing.assert_allclose(
        np.linalg.norm(skeleton.HML_TARGET_OFFSETS, axis=1), skeleton.HML_TARGET_BONE_LENGTHS, rtol=0, atol=0
    )
    # Leg length used for retargeting (data_formats.md section 5.1: 0.81583 m).
    assert abs(lengths[5] + lengths[8] - 0.81583) < 1e-5
