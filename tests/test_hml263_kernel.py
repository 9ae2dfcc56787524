"""The compiled loops of the 263 representation compute what their Python source says.

numba compiles ``motionkit/features/_hml263_kernel.py`` without fast-math, so
every rounding must be the IEEE operation the Python code spells; the same
functions run as plain Python (numpy scalars) under ``NUMBA_DISABLE_JIT=1``.
The outputs of the two, on a real HumanML3D clip, must agree bit for bit, on
the common path and on the path of bones that point against their rest
direction (the swing overrides).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from motionkit.features import hml263_to_joints, joints_to_hml263

_SCRIPT = """
import sys
import numpy as np
from motionkit.features import hml263_to_joints, joints_to_hml263
joints = np.load(sys.argv[1])
out = {}
for name, clip in (("clip", joints), ("opposite", joints.copy())):
    if name == "opposite":
        # Left knee straight above the left hip on frames 3 and 7: the thigh against its rest direction (-y).
        clip[[3, 7], 4] = clip[[3, 7], 1] + [0.0, 0.4, 0.0]
    for variant in ("humanml3d", "fixed"):
        features = joints_to_hml263(clip, variant=variant)
        out[f"{name}/{variant}"] = features
        out[f"{name}/{variant}/joints"] = hml263_to_joints(features[None], variant=variant)[0]
np.savez(sys.argv[2], **out)
"""


def _features(clip_path, out_path, *, disable_jit: bool) -> dict:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
    subprocess.run([sys.executable, "-c", _SCRIPT, str(clip_path), str(out_path)], env=env, check=True, timeout=300)
    with np.load(out_path) as arrays:
        return {name: arrays[name] for name in arrays.files}


def test_compiled_kernels_equal_their_python_source_bit_for_bit(humanml3d_dir, tmp_path):
    clip_path = tmp_path / "clip.npy"
    np.save(clip_path, np.load(humanml3d_dir / "joints" / "000021.npy")[:48, :22])
    compiled = _features(clip_path, tmp_path / "compiled.npz", disable_jit=False)
    python = _features(clip_path, tmp_path / "python.npz", disable_jit=True)
    assert compiled.keys() == python.keys()
    for name, array in compiled.items():
        assert array.dtype == python[name].dtype, name
        np.testing.assert_array_equal(array.view(np.uint8), python[name].view(np.uint8), err_msg=name)
    # The overrides changed the rotations of the opposite frames only (and their velocities' neighbours not at all).
    changed = np.flatnonzero((compiled["opposite/humanml3d"] != compiled["clip/humanml3d"]).any(axis=1))
    assert set(changed) <= {2, 3, 6, 7}, changed


def test_inverse_kernel_computes_float32_features_in_float64(humanml3d_dir):
    # The released float32 features give float32 joints computed in float64:
    # the float64 result rounded once, as a batch or one by one.
    features = np.load(humanml3d_dir / "new_joint_vecs" / "012314.npy")
    assert features.dtype == np.float32
    exact = hml263_to_joints(features.astype(np.float64))
    assert exact.dtype == np.float64
    joints = hml263_to_joints(features)
    assert joints.dtype == np.float32
    np.testing.assert_array_equal(joints, exact.astype(np.float32))
    batch = hml263_to_joints(np.stack([features, features[::-1]]))
    np.testing.assert_array_equal(batch[0], joints)
    np.testing.assert_array_equal(batch[1], hml263_to_joints(np.ascontiguousarray(features[::-1])))


def test_every_float_layout_gives_the_float64_result(humanml3d_dir):
    # The kernels read native float32 / float64 as they are (any strides); other
    # dtypes go through float64, which holds their values exactly.
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:60]
    as_float64 = joints_to_hml263(joints.astype(np.float64))
    for variant in (joints, joints.astype(">f8"), joints[::-1][::-1], np.asfortranarray(joints)):
        np.testing.assert_array_equal(joints_to_hml263(variant), joints_to_hml263(np.ascontiguousarray(variant)))
    np.testing.assert_array_equal(joints_to_hml263(joints.astype(">f8")), as_float64)
    half = joints.astype(np.float16)
    np.testing.assert_array_equal(joints_to_hml263(half), joints_to_hml263(half.astype(np.float64)))
    features = joints_to_hml263(joints)
    for variant in (features.astype(">f4"), features.astype(np.float16), features[:, ::-1][:, ::-1]):
        # Native float32 gives float32 joints, everything else float64; both computed in float64.
        joints_back = hml263_to_joints(variant)
        assert joints_back.dtype == (np.float32 if variant.dtype == np.float32 else np.float64)
        np.testing.assert_array_equal(joints_back, hml263_to_joints(variant.astype(np.float64)).astype(joints_back.dtype))

