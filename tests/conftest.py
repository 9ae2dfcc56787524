"""Shared fixtures: the real HumanML3D sample beside the checkout, seeded RNGs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
#: Real files of the public HumanML3D release, kept beside (never inside) the repository.
HUMANML3D_SAMPLE_DIR = REPO_ROOT.parent / "shared" / "data" / "humanml3d"
#: Arrays produced by running the reference implementations (see tests/data/README.md).
TEST_DATA_DIR = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def humanml3d_dir() -> Path:
    """Folder of the real HumanML3D sample; the test is skipped when it is absent."""
    if not (HUMANML3D_SAMPLE_DIR / "new_joint_vecs" / "012314.npy").is_file():
        pytest.skip(f"real HumanML3D sample not found at {HUMANML3D_SAMPLE_DIR}")
    return HUMANML3D_SAMPLE_DIR


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh, seeded random generator per test."""
    return np.random.default_rng(20261214)


@pytest.fixture(scope="session")
def test_data_dir() -> Path:
    return TEST_DATA_DIR
