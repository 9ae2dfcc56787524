"""Repository-level pytest settings for both test folders (the fixtures live in tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True, scope="session")
def _one_torch_thread():
    """One torch thread for the whole test process, where torch is installed.

    The CI machine has 2 cores; torch's default of one thread per core,
    oversubscribed by BLAS and other processes, turns the 16-s MCM training tests
    into minutes. Results do not depend on the thread count.
    """
    try:
        import torch
    except ImportError:
        yield
        return
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        # Only allowed before the first inter-op parallel call of the process.
        torch.set_num_interop_threads(1)
    except RuntimeError:
        pass
    yield
    torch.set_num_threads(previous)
