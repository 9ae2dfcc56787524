"""``--mirror`` for ``convert aist++`` (and the generic scan wrapper used by ``convert beat``)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from click.testing import CliRunner

from cli.main import cli
from motionkit.aist_names import music_id_of
from motionkit.features import joints_to_hml263
from motionkit.features.mirror import mirror_joints
from motionkit.synthetic import make_aist_corpus


@pytest.fixture(scope="module")
def mirrored(tmp_path_factory):
    root = tmp_path_factory.mktemp("aist") / "aist"
    info = make_aist_corpus(root, durations=(2.0, 2.5), music_ids=("mBR0", "mHO2"), seed=5, num_val=0,
                            num_test=1, num_ignored=0)
    out = root.parent / "out"
    result = CliRunner().invoke(cli, ["convert", "aist++", str(root), str(out), "--jobs", "1", "--quiet",
                                      "--mirror", "--allow-empty-split"])  # a 1-train 1-test corpus
    assert result.exit_code == 0, result.output
    return out, info


@pytest.mark.slow  # ~14 s: the audio features of the corpus
def test_mirrored_copies_of_aist_clips(mirrored):
    out, info = mirrored
    with open(out / "index.csv", newline="") as handle:
        rows = {row["id"]: row for row in csv.DictReader(handle)}
    for name in info["names"]:
        mirror = "M" + name
        assert rows[mirror]["music_id"] == rows[name]["music_id"] == music_id_of(mirror)
        assert rows[mirror]["split"] == rows[name]["split"]
        joints60 = np.load(out / "joints60" / f"{name}.npy")
        np.testing.assert_array_equal(np.load(out / "joints60" / f"{mirror}.npy"), mirror_joints(joints60))
        # the 263 of the mirrored clip = the 263 of the mirrored joints (60 -> 20 FPS by stride 3)
        expected = joints_to_hml263(mirror_joints(joints60)[::3, :22].astype(np.float64))
        np.testing.assert_allclose(np.load(out / "new_joint_vecs" / f"{mirror}.npy"), expected, atol=1e-4)
        np.testing.assert_array_equal(np.load(out / "audio_features" / f"{mirror}.npy"),
                                      np.load(out / "audio_features" / f"{name}.npy"))
        assert (out / "texts" / f"{mirror}.txt").is_file()
    test_ids = (out / "full_test.txt").read_text().split()
    assert len(test_ids) == 2 and {i.lstrip("M") for i in test_ids} == {test_ids[0].lstrip("M")}


def test_music_id_of_mirrored_names():
    assert music_id_of("MgBR_sBM_cAll_d04_mBR0_ch01") == "mBR0"
    assert music_id_of("path/MgHO_sFM_cAll_d20_mHO2_ch09.npy") == "mHO2"
    assert music_id_of("Mtake_01") is None
