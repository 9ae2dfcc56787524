"""Test-process settings for the MCM tests.

Torch's CPU kernels start one intra-op thread per core.  When the machine's
cores are shared with other processes (CI runners, parallel test sessions),
those threads oversubscribe the cores and the training tests slow down by
~50x (16 s quiet, ~15 min shared).  One thread keeps them at their quiet-machine
time everywhere; the tests' tolerances and loss thresholds do not depend on the
thread count.
"""

from __future__ import annotations

import pytest

#: Threads torch may use inside the test process.
TORCH_TEST_THREADS = 1


@pytest.fixture(scope="session", autouse=True)
def _bounded_torch_threads():
    torch = pytest.importorskip("torch")
    previous = torch.get_num_threads()
    torch.set_num_threads(TORCH_TEST_THREADS)
    try:
        # Only allowed before the first inter-op parallel call of the process.
        torch.set_num_interop_threads(TORCH_TEST_THREADS)
    except RuntimeError:
        pass
    yield
    torch.set_num_threads(previous)
