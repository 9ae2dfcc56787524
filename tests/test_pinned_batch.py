"""Batch featurisation returns, in order, what the single-sequence function returns (issue 16)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from motionkit.features import joints_to_hml263
from motionkit.features.batch import batch_joints_to_hml263, default_jobs


@pytest.fixture(scope="module")
def clips(humanml3d_dir):
    joints = np.load(humanml3d_dir / "joints" / "000021.npy")[:, :22]
    # Three clips of different lengths, so order and per-clip lengths are visible.
    return [joints[:40], joints[50:75], joints[100:160]]


@pytest.mark.parametrize("jobs", [1, 2])
def test_batch_equals_one_call_per_sequence_in_order(clips, jobs):
    out = batch_joints_to_hml263(clips, jobs=jobs, chunksize=1)
    assert [f.shape for f in out] == [(39, 263), (24, 263), (59, 263)]
    for features, clip in zip(out, clips):
        np.testing.assert_array_equal(features, joints_to_hml263(clip))


def test_batch_passes_options_through(clips):
    out = batch_joints_to_hml263(clips, jobs=2, variant="fixed", feet_threshold=0.01)
    for features, clip in zip(out, clips):
        np.testing.assert_array_equal(features, joints_to_hml263(clip, variant="fixed", feet_threshold=0.01))


def test_default_jobs_is_the_cpus_this_process_may_use():
    assert default_jobs() == len(os.sched_getaffinity(0))


def test_empty_and_single_batches(clips):
    assert batch_joints_to_hml263([], jobs=4) == []
    single = batch_joints_to_hml263(clips[:1], jobs=4)
    assert len(single) == 1
    np.testing.assert_array_equal(single[0], joints_to_hml263(clips[0]))


def test_default_jobs_without_affinity_uses_cpu_count(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert default_jobs() == 1
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 3)
    assert default_jobs() == 3
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert default_jobs() == 1
