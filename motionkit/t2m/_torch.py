"""Import torch for the evaluator bridge, or say how to install it."""

from __future__ import annotations

from .._optional_torch import install_hint
from .._optional_torch import require_torch as _require_torch

INSTALL_HINT = install_hint("the T2M evaluator bridge")


def require_torch():
    """Return the ``torch`` module, or raise :class:`motionkit.MissingDependencyError`."""
    return _require_torch(INSTALL_HINT)
