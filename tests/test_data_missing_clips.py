"""``ConvertedFolder(missing_clips=...)``: a split list naming clips that are not in the folder (partial download)."""

from __future__ import annotations

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.data import ConvertedFolder, MotionWindows


@pytest.fixture()
def partial_download(humanml3d_dir, tmp_path):
    """The real HumanML3D clip 012314 and its statistics; train.txt also names two clips that are absent."""
    source = humanml3d_dir
    root = tmp_path / "HumanML3D"
    (root / "new_joint_vecs").mkdir(parents=True)
    for name in ("Mean.npy", "Std.npy"):
        (root / name).write_bytes((source / name).read_bytes())
    (root / "new_joint_vecs" / "012314.npy").write_bytes((source / "new_joint_vecs" / "012314.npy").read_bytes())
    (root / "train.txt").write_text("000001\n012314\nM000002\n")
    return root


def test_default_error_names_the_option(partial_download):
    folder = ConvertedFolder(partial_download)
    assert folder.split_ids("train") == ["000001", "012314", "M000002"]
    with pytest.raises(ParameterError, match=r"features of clip '000001' not found.*missing_clips='skip'"):
        MotionWindows(folder, split="train", allow_missing_text=True)


def test_skip_leaves_them_out_and_reports_how_many(partial_download):
    folder = ConvertedFolder(partial_download, missing_clips="skip")
    with pytest.warns(UserWarning, match=r"2 of 3 clips of split list train.txt are not in .* first: 000001"):
        windows = MotionWindows(folder, split="train", allow_missing_text=True)
    assert windows.ids == ["012314"]
    assert folder.missing == {"train": ["000001", "M000002"]}
    assert sorted(windows.skipped) == ["000001", "M000002"]
    real = np.load(partial_download / "new_joint_vecs" / "012314.npy")
    assert windows.lengths.tolist() == [len(real)]


def test_unknown_choice_is_refused(partial_download):
    with pytest.raises(ParameterError, match="missing_clips must be one of"):
        ConvertedFolder(partial_download, missing_clips="ignore")
