"""``motionkit demo``: the README's first command works offline and produces a usable folder."""

import numpy as np

from motionkit.data import ConvertedFolder


def test_demo_synthesises_converts_and_summarises(demo_run):
    workdir, output = demo_run  # motionkit demo --sequences 4 (tests/conftest.py)
    out = workdir / "out"
    assert "3 converted" in output and "1 ignored" in output
    assert "train/val/test = 1/1/1 sequences" in output
    ids = (out / "full_all.txt").read_text().split()
    assert len(ids) == 3
    for clip in ids:
        assert clip in output
        features = np.load(out / "new_joint_vecs" / f"{clip}.npy")
        joints = np.load(out / "new_joints" / f"{clip}.npy")
        assert features.shape[1] == 263 and np.isfinite(features).all()
        # Plausible bodies: feet on the floor, head well above the pelvis.
        assert abs(joints[..., 1].min()) < 1e-5
        assert (joints[:, 15, 1] - joints[:, 0, 1]).min() > 0.3
    # The data reader of model repositories opens it and agrees on lengths.
    folder = ConvertedFolder(out)
    for clip in folder.split_ids("train"):
        assert folder.audio_shape(clip)[0] == folder.features_shape(clip)[0]
        assert folder.load_captions(clip)
