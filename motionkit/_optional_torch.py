"""Import torch for an optional bridge (T2M evaluator, FGD encoder), or say how to install it."""

from __future__ import annotations

from .exceptions import MissingDependencyError


def install_hint(purpose: str) -> str:
    """The message of a missing torch: ``purpose`` needs it, and how to install it."""
    return (f"{purpose} needs PyTorch: pip install 'motionkit[torch]' "
            "(CPU-only build: pip install torch --index-url https://download.pytorch.org/whl/cpu)")


def require_torch(hint: str):
    """Return the ``torch`` module, or raise :class:`motionkit.MissingDependencyError` with ``hint``."""
    try:
        import torch
    except ImportError as error:  # pragma: no cover - exercised by monkeypatching in tests
        raise MissingDependencyError(hint) from error
    return torch
