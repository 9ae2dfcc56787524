"""motionkit.parallel.map_jobs: order, in-process equals pooled, crashes name their item."""

from __future__ import annotations

import os
import signal
import sys

import numpy as np
import pytest

from motionkit.features import joints_to_hml263
from motionkit.features.batch import batch_joints_to_hml263
from motionkit.parallel import WorkerCrash, map_jobs
from motionkit.synthetic import jumping, turning, walking


def _scaled(factor, value):
    return factor * value


def _crash_on_three(state, value):
    if value == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return value + state


def test_results_in_order_in_process_and_in_a_pool():
    items = list(range(23))
    assert map_jobs(_scaled, items, state=3, jobs=1) == [3 * i for i in items]
    assert map_jobs(_scaled, items, state=3, jobs=2) == [3 * i for i in items]
    assert map_jobs(_scaled, [], state=3, jobs=2) == []


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_a_crashed_worker_fails_only_its_item():
    results = map_jobs(_crash_on_three, list(range(6)), state=10, jobs=2)
    assert [r for i, r in enumerate(results) if i != 3] == [10, 11, 12, 14, 15]
    assert isinstance(results[3], WorkerCrash) and "died" in results[3].message


def test_batch_features_equal_one_by_one():
    sequences = [walking(), turning(), jumping()]
    batched = batch_joints_to_hml263(sequences, jobs=2)
    for sequence, features in zip(sequences, batched):
        np.testing.assert_array_equal(features, joints_to_hml263(sequence))
