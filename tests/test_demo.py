"""``motionkit demo``: the README's first command works offline and produces a usable folder."""

import numpy as np
from click.testing import CliRunner

from motionkit.data import ConvertedFolder
from motionkit_cli.main import cli


def test_demo_synthesises_converts_and_summarises(tmp_path):
    result = CliRunner().invoke(cli, ["demo", "--workdir", str(tmp_path), "--sequences", "4", "--jobs", "1"])
    assert result.exit_code == 0, result.output
    out = tmp_path / "out"
    assert "3 converted" in result.output and "1 ignored" in result.output
    ids = (out / "all.txt").read_text().split()
    assert len(ids) == 3
    for clip in ids:
        assert clip in result.output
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
