"""A short end-to-end check of the core package on one Python version (run by .ci/run).

It exercises the representation both ways on the embedded target skeleton, a resample, the dance
features and a metric, and the command-line entry point: the parts that break first when a Python
or numpy release changes behaviour.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np

import motionkit
from motionkit.features import hml263_to_joints, joints_to_hml263, kinetic_features, resample
from motionkit.metrics import fid
from motionkit.skeleton import HML_TARGET_OFFSETS, SMPL_PARENTS


def main() -> None:
    rng = np.random.default_rng(0)
    frames = 40
    # A rest pose walking forward along +z with a little noise: a valid (T, 22, 3) motion.
    offsets = np.asarray(HML_TARGET_OFFSETS, dtype=np.float64)
    rest = np.zeros((22, 3))
    rest[0] = (0.0, 0.95, 0.0)  # pelvis height in metres, y-up
    for joint in range(1, 22):
        rest[joint] = rest[SMPL_PARENTS[joint]] + offsets[joint]
    walk = rest[None] + np.linspace(0.0, 1.0, frames)[:, None, None] * np.array([0.0, 0.0, 1.0])
    walk = walk + 1e-3 * rng.standard_normal(walk.shape)
    features = joints_to_hml263(walk)
    assert features.shape == (frames - 1, 263), features.shape
    recovered = hml263_to_joints(features)
    assert recovered.shape == (frames - 1, 22, 3)
    assert np.isfinite(recovered).all()
    walk_60fps = resample(walk, 20, 60)
    assert walk_60fps.shape[1:] == (22, 3)
    kinetic = kinetic_features(walk_60fps, fps=60)
    assert np.isfinite(kinetic).all()
    bank = rng.standard_normal((32, 4))
    assert abs(fid(bank, bank)) < 1e-6
    help_text = subprocess.run(
        [sys.executable, "-m", "motionkit_cli.main", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "convert" in help_text
    print(f"smoke ok: motionkit {motionkit.__version__} on Python {sys.version.split()[0]}, numpy {np.__version__}")


if __name__ == "__main__":
    main()
