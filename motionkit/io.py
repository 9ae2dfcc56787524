"""Atomic file writes: a file is either absent or complete, never half-written."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


def _atomic_write(path: Path, write) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The temporary file lives in the destination folder so that the final
    # rename never crosses a file-system boundary (rename is atomic only then).
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save_npy(path, array: np.ndarray) -> None:
    """Save ``array`` to ``path`` (``.npy``) atomically."""
    array = np.asarray(array)
    _atomic_write(Path(path), lambda handle: np.save(handle, array, allow_pickle=False))


def save_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    _atomic_write(Path(path), lambda handle: handle.write(text.encode("utf-8")))


def save_json(path, obj) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    save_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def load_npy(path) -> np.ndarray:
    """Load a plain ``.npy`` array; pickled object arrays are refused."""
    return np.load(Path(path), allow_pickle=False)
