"""Import torch for the FGD encoder bridge, or say how to install it."""

from __future__ import annotations

from ..exceptions import MissingDependencyError

INSTALL_HINT = (
    "the FGD motion encoder needs PyTorch: pip install 'motionkit[torch]' "
    "(CPU-only build: pip install torch --index-url https://download.pytorch.org/whl/cpu)"
)


def require_torch():
    """Return the ``torch`` module, or raise :class:`motionkit.MissingDependencyError`."""
    try:
        import torch
    except ImportError as error:  # pragma: no cover - exercised by monkeypatching in tests
        raise MissingDependencyError(INSTALL_HINT) from error
    return torch
