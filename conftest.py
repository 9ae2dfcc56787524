"""Repository-level pytest hooks (the test fixtures live in tests/conftest.py)."""

from __future__ import annotations

import pytest

# Docstring examples that do not run yet, in modules another helper owns (issue 9: doctests that run).
# strict=True: once the example is made runnable, the XPASS fails and this entry must go.
_KNOWN_BROKEN_DOCTESTS = {
    "motionkit.features.humanml3d.joints_to_hml263": "its example uses an undefined joints_20fps",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        reason = _KNOWN_BROKEN_DOCTESTS.get(item.name)
        if reason is not None and type(item).__name__ == "DoctestItem":
            item.add_marker(pytest.mark.xfail(reason=reason, strict=True))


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
    yield
    torch.set_num_threads(previous)
