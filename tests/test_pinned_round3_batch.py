"""Where batch_joints_to_hml263 runs each sequence, its default job count, and its error messages (issue 16).

The process that converts a sequence is observed by replacing the module's
``joints_to_hml263`` with a probe that returns its process id (forked workers
inherit the replacement); the values themselves are pinned against the real
function in ``tests/test_pinned_batch.py``.
"""

from __future__ import annotations

import os
import signal
import sys

import numpy as np
import pytest

import motionkit.features.batch as batch
from motionkit import ParameterError
from motionkit.exceptions import MotionkitError

#: Process id of the test process, set by the ``probe`` fixture before each call.
_TEST_PID = [0]


def _where(sequence, **options):
    """Probe for joints_to_hml263: (process id, first coordinate, options) of one call."""
    return os.getpid(), float(np.asarray(sequence)[0, 0, 0]), options


def _crash_on_one(sequence, **options):
    """Kills its worker process on the sequence whose first coordinate is 1.0 (never the test process)."""
    marker = float(np.asarray(sequence)[0, 0, 0])
    if marker == 1.0:
        if os.getpid() == _TEST_PID[0]:
            raise AssertionError("sequence 1 was converted in the test process, not in a worker")
        os.kill(os.getpid(), signal.SIGKILL)
    return marker


def _clips(count):
    # Clip i starts at coordinate i, so each result says which clip it came from.
    return [np.full((3, 22, 3), float(i)) for i in range(count)]


@pytest.fixture
def probe(monkeypatch):
    _TEST_PID[0] = os.getpid()
    monkeypatch.setattr(batch, "joints_to_hml263", _where)
    return monkeypatch


def test_one_job_runs_in_this_process_whatever_the_default(probe):
    probe.setattr(batch, "default_jobs", lambda: 3)
    out = batch.batch_joints_to_hml263(_clips(3), jobs=1, variant="fixed")
    assert out == [(os.getpid(), 0.0, {"variant": "fixed"}), (os.getpid(), 1.0, {"variant": "fixed"}),
                   (os.getpid(), 2.0, {"variant": "fixed"})]


@pytest.mark.parametrize("count", [2, 3])
def test_two_jobs_run_every_sequence_in_a_worker(probe, count):
    out = batch.batch_joints_to_hml263(_clips(count), jobs=2)
    assert [marker for _, marker, _ in out] == [float(i) for i in range(count)]
    assert all(pid != os.getpid() for pid, _, _ in out)


def test_a_single_sequence_never_starts_a_pool(probe):
    out = batch.batch_joints_to_hml263(_clips(1), jobs=4)
    assert out == [(os.getpid(), 0.0, {})]


@pytest.mark.parametrize(("default", "in_workers"), [(1, False), (2, True)])
def test_jobs_none_uses_default_jobs(probe, default, in_workers):
    probe.setattr(batch, "default_jobs", lambda: default)
    out = batch.batch_joints_to_hml263(_clips(3))
    assert [marker for _, marker, _ in out] == [0.0, 1.0, 2.0]
    assert [pid != os.getpid() for pid, _, _ in out] == [in_workers] * 3


@pytest.mark.parametrize(("jobs", "shown"), [(0, "0"), (1.5, "1.5"), (True, "True")])
def test_bad_job_counts_are_named(jobs, shown):
    with pytest.raises(ParameterError, match=rf"^jobs must be an integer >= 1, got {shown}$"):
        batch.batch_joints_to_hml263(_clips(2), jobs=jobs)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_a_crashed_worker_names_its_sequence(monkeypatch):
    _TEST_PID[0] = os.getpid()
    monkeypatch.setattr(batch, "joints_to_hml263", _crash_on_one)
    with pytest.raises(MotionkitError, match=r"^sequence 1: the worker process died while converting this file "
                                             r"\(crash, signal or out of memory\)$"):
        batch.batch_joints_to_hml263(_clips(3), jobs=2)
