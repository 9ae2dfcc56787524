"""Stage a clip's output files, then make them visible together.

Every file of a clip is first written completely (and fsynced) under a
temporary name in its destination folder; only when *all* of them are written
are they renamed into place.  A clip that fails at any stage therefore leaves
nothing behind and needs no deletion: its earlier outputs, if any, stay as they
were.  Temporary names are ``.{final name}.{random}.tmp`` (the pattern that
:func:`motionkit.convert.output_folder.remove_stale_temporaries` cleans up after
a killed run).
"""

from __future__ import annotations

import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

__all__ = ["ClipFiles"]


def _write_temporary(path: Path, data: bytes) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
    except BaseException:
        os.unlink(temporary)
        raise
    return temporary


def _npy_bytes(array: np.ndarray) -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, np.asarray(array), allow_pickle=False)
    return buffer.getvalue()


class ClipFiles:
    """The files of one clip: ``add_npy`` / ``add_text``, then ``commit()`` (all or nothing).

    Parameters
    ----------
    writer : concurrent.futures.Executor, optional
        Pool writing the temporaries concurrently (their fsyncs overlap).
    """

    def __init__(self, writer: ThreadPoolExecutor | None = None):
        self._pending: list[tuple[Path, bytes]] = []
        self._writer = writer

    def add_npy(self, path: Path, array: np.ndarray) -> None:
        self._pending.append((Path(path), _npy_bytes(array)))

    def add_text(self, path: Path, text: str) -> None:
        self._pending.append((Path(path), text.encode("utf-8")))

    def commit(self) -> None:
        """Write every file under a temporary name, then rename them all into place.

        On any error no file of the clip has been renamed and every temporary
        written so far is removed; the error is re-raised.
        """
        staged: list[tuple[str, Path]] = []
        try:
            if self._writer is None:
                for path, data in self._pending:
                    staged.append((_write_temporary(path, data), path))
            else:
                futures = [(self._writer.submit(_write_temporary, path, data), path) for path, data in self._pending]
                errors = []
                for future, path in futures:
                    try:
                        staged.append((future.result(), path))
                    except BaseException as error:  # collect all, so every temporary is known
                        errors.append(error)
                if errors:
                    raise errors[0]
        except BaseException:
            for temporary, _ in staged:
                try:
                    os.unlink(temporary)
                except FileNotFoundError:
                    pass
            raise
        for temporary, path in staged:
            os.replace(temporary, path)
        self._pending = []
