"""The generic ``--mirror`` scan wrapper (used by ``convert aist++`` and ``convert beat``)."""

from __future__ import annotations

import numpy as np

from motionkit.convert.dataset import Clip, DatasetScan, Motion
from motionkit.convert.mirroring import with_mirrors
from motionkit.features.mirror import mirror_joints


class _Loader:
    def __call__(self, clip, raw):
        joints = np.arange(2 * 24 * 3, dtype=np.float64).reshape(2, 24, 3)
        return Motion(joints=joints, fps=30.0, captions=["turn left#turn/VERB left/ADV#0.0#0.0"],
                      extra_arrays={"joints60": joints, "other": np.ones((2, 5))})


def test_with_mirrors_adds_a_mirrored_copy_of_every_clip():
    clips = [Clip("a", "/x/a.npz", "a.npz", split="test", info={"speaker": 2}, track="t")]
    scan = with_mirrors(DatasetScan(clips=clips, tracks={}, loader=_Loader(), options={"audio": None}))
    assert [c.seq_id for c in scan.clips] == ["a", "Ma"] and scan.options["mirror"] is True
    mirror = scan.clips[1]
    assert (mirror.split, mirror.info, mirror.track, mirror.input_path) == ("test", {"speaker": 2}, "t", "/x/a.npz")
    plain, mirrored = scan.loader(scan.clips[0], b""), scan.loader(mirror, b"")
    np.testing.assert_array_equal(mirrored.joints, mirror_joints(plain.joints))
    np.testing.assert_array_equal(mirrored.extra_arrays["joints60"], mirror_joints(plain.joints))
    np.testing.assert_array_equal(mirrored.extra_arrays["other"], plain.extra_arrays["other"])
    assert mirrored.captions == ["turn right#turn/VERB right/ADV#0.0#0.0"] and mirrored.fps == 30.0
