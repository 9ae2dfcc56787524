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
