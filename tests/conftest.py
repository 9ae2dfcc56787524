"""Shared fixtures: the real HumanML3D sample beside the checkout, seeded RNGs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
#: Real files of the public HumanML3D release, kept beside (never inside) the repository.
SHARED_DATA_DIR = REPO_ROOT.parent / "shared" / "data"
HUMANML3D_SAMPLE_DIR = SHARED_DATA_DIR / "humanml3d"
#: Two real AIST++ SMPL fits (``motions/``) with their triangulated keypoints (``keypoints3d/``).
AISTPP_SAMPLE_DIR = SHARED_DATA_DIR / "aistpp"
#: Two real AMASS SMPL-H sample files.
AMASS_SAMPLE_DIR = SHARED_DATA_DIR / "amass"
#: Arrays produced by running the reference implementations (see tests/data/README.md).
TEST_DATA_DIR = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def humanml3d_dir() -> Path:
    """Folder of the real HumanML3D sample; the test is skipped when it is absent."""
    if not (HUMANML3D_SAMPLE_DIR / "new_joint_vecs" / "012314.npy").is_file():
        pytest.skip(f"real HumanML3D sample not found at {HUMANML3D_SAMPLE_DIR}")
    return HUMANML3D_SAMPLE_DIR


@pytest.fixture(scope="session")
def aistpp_dir() -> Path:
    """Folder of the two real AIST++ fits; the test is skipped when it is absent."""
    if not (AISTPP_SAMPLE_DIR / "motions" / "gBR_sBM_cAll_d04_mBR2_ch08.pkl").is_file():
        pytest.skip(f"real AIST++ sample not found at {AISTPP_SAMPLE_DIR}")
    return AISTPP_SAMPLE_DIR


@pytest.fixture(scope="session")
def amass_dir() -> Path:
    """Folder of the two real AMASS SMPL-H samples; the test is skipped when it is absent."""
    if not (AMASS_SAMPLE_DIR / "amass_sample_smplh.npz").is_file():
        pytest.skip(f"real AMASS sample not found at {AMASS_SAMPLE_DIR}")
    return AMASS_SAMPLE_DIR


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh, seeded random generator per test."""
    return np.random.default_rng(20261214)


@pytest.fixture(scope="session")
def test_data_dir() -> Path:
    return TEST_DATA_DIR


@pytest.fixture(scope="session")
def t2m_r_precision_reference() -> np.ndarray:
    """``r_precision`` of ``t2m/metrics_reference.npz`` as the reference gives it with this numpy.

    Text 41 (row 9 of the second batch of 32) is exactly as far from motion 40 as from its own
    motion 41 (``motion[40] = motion[41]``), and no motion is nearer.  Which of two equal distances
    ``np.argsort`` (the reference's unstable default sort) puts first is numpy's implementation
    detail: numpy 2.4, with which the stored numbers were made, puts 41 first (a hit at k = 1);
    numpy 1.24 puts 40 first, and the reference then counts one top-1 hit fewer.  The tie is
    ranked here by the reference's own recipe (``utils/metrics.py``: ``-2 a.b^T + |a|^2 + |b|^2``,
    ``np.argsort(dist, axis=1)``), never by motionkit's code, and the stored top-1 is moved by that
    one hit of 96 when this numpy orders it the other way.
    """
    with np.load(TEST_DATA_DIR / "t2m" / "metrics_reference.npz") as data:
        text = data["text"].astype(np.float64)[32:64]
        motion = data["motion"].astype(np.float64)[32:64]
        expected = data["r_precision"].copy()
    dist = np.sqrt(-2 * np.dot(text, motion.T) + np.sum(np.square(text), axis=1, keepdims=True)
                   + np.sum(np.square(motion), axis=1))
    row, own, twin = 9, 9, 8
    assert dist[row, own] == dist[row, twin] and dist[row].min() == dist[row, own]  # the tie, as described
    if np.argsort(dist, axis=1)[row, 0] != own:
        expected[0] = (round(expected[0] * 96) - 1) / 96  # hits / samples, as r_precision divides
    return expected


# Hypothesis profiles of the property-based fuzz suite (tests/test_fuzz_api.py):
# "ci" (default, short) and "thorough" (pytest --hypothesis-profile=thorough).
# Registered here because the hypothesis plugin loads the requested profile
# before test modules are imported.
try:
    from hypothesis import HealthCheck, Phase, settings
except ImportError:  # the test extra is not installed: the fuzz suite skips
    pass
else:
    _FUZZ_HEALTH = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]
    # No shrinking in CI: a failure is reported as found (the known failures of
    # other owners' functions are xfailed and would otherwise shrink for minutes).
    settings.register_profile("ci", max_examples=30, deadline=None, suppress_health_check=_FUZZ_HEALTH,
                              database=None, derandomize=True,
                              phases=[Phase.explicit, Phase.reuse, Phase.generate])
    settings.register_profile("thorough", max_examples=2000, deadline=None, suppress_health_check=_FUZZ_HEALTH)
    settings.load_profile("ci")


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory):
    """``motionkit demo -n 4`` run once per session, as a user would: ``(WORKDIR, terminal output)``, the
    corpus in WORKDIR/aist and the folder in WORKDIR/out.  Shared by test_demo, the loader-contract and
    the end-to-end chain tests (issue 20)."""
    from click.testing import CliRunner

    from motionkit_cli.main import cli

    workdir = tmp_path_factory.mktemp("demo")
    result = CliRunner().invoke(cli, ["demo", "--workdir", str(workdir), "--sequences", "4", "--jobs", "2"])
    assert result.exit_code == 0, result.output
    return workdir, result.output


@pytest.fixture(scope="session")
def demo_folder(demo_run) -> Path:
    """WORKDIR of :func:`demo_run`."""
    return demo_run[0]
