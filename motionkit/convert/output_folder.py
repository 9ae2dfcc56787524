"""The output folder of a conversion: who may write it, the lock, and the leftovers of a killed run.

Rules (docs/converters.md, "What a rerun touches"):

- the folder is new, empty, or a previous motionkit output of the same source
  (``.motionkit/output.json``), never inside an input folder nor containing one;
- the folders the converter writes (``new_joint_vecs/``, ``.motionkit/`` ...)
  must be real folders: a symlinked one is refused, nothing is written through it;
- one conversion at a time: ``.motionkit/lock`` is held (``fcntl.flock``) for
  the whole run, and released by the OS if the process dies;
- a killed run may leave temporary files; only our own names
  (``.{name}.npy.*.tmp`` and the like, written by :mod:`motionkit.io` and
  :mod:`.staging`) in our own folders are removed, and only regular files.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from .. import __version__
from ..folder_layout import STATE_DIR
from ..io import save_json
from .dataset import OutputFolderError

__all__ = ["prepare_output", "OutputLock", "remove_stale_temporaries", "check_real_folders"]

_MARKER = "output.json"
_LOCK = "lock"
#: The temporary names of motionkit.io / staging: ``.{final name}.{8 random chars of mkstemp}.tmp``,
#: for the kinds of file a conversion writes.
_TEMPORARY = re.compile(r"\.[^/]+\.(?:npy|txt|json|csv)\.[A-Za-z0-9_]{8}\.tmp\Z")


def _is_within(path: Path, folder: Path) -> bool:
    try:
        path.relative_to(folder)
        return True
    except ValueError:
        return False


def _check_not_nested(out: Path, input_folders) -> None:
    for folder in input_folders:
        folder = Path(folder).resolve()
        if _is_within(out, folder):
            raise OutputFolderError(f"the output folder {out} is inside the input folder {folder}; choose another")
        if _is_within(folder, out):
            raise OutputFolderError(f"the input folder {folder} is inside the output folder {out}; choose another")


def _check_previous(out: Path, source: str) -> None:
    marker = out / STATE_DIR / _MARKER
    if not marker.is_file():
        raise OutputFolderError(
            f"the output folder {out} is not empty and is not a motionkit output; use an empty or new folder"
        )
    try:
        previous = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise OutputFolderError(f"cannot read {marker}: {error}") from None
    if not isinstance(previous, dict) or previous.get("source") != source:
        got = previous.get("source") if isinstance(previous, dict) else None
        raise OutputFolderError(
            f"the output folder {out} holds a motionkit {got!r} conversion, not {source!r}; use another folder"
        )


def prepare_output(out: Path, source: str, input_folders) -> None:
    """Check that ``out`` may be written and mark it as a motionkit output of ``source``.

    Raises
    ------
    OutputFolderError
        ``out`` is inside (or contains) an input folder, is a file, is a
        non-empty folder that is not a previous motionkit output of ``source``,
        or cannot be created / written.
    """
    out = Path(out).resolve()
    _check_not_nested(out, input_folders)
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"the output path {out} exists and is not a folder")
    try:
        if out.is_dir() and any(out.iterdir()):
            _check_previous(out, source)
            return
        out.mkdir(parents=True, exist_ok=True)
        save_json(out / STATE_DIR / _MARKER, {"tool": "motionkit", "source": source, "motionkit_version": __version__})
    except OSError as error:
        raise OutputFolderError(f"cannot write the output folder {out}: {error.strerror or error}") from None


def check_real_folders(out: Path, names) -> None:
    """Refuse to write when one of our folders under ``out`` is a symlink (or not a folder)."""
    for name in names:
        path = out / name
        if path.is_symlink() or (path.exists() and not path.is_dir()):
            raise OutputFolderError(
                f"{path} is a symlink or not a folder; motionkit writes only into real folders it created "
                "(remove or rename it)"
            )


class OutputLock:
    """``with OutputLock(out):`` -- hold ``out/.motionkit/lock`` for the run (one conversion per folder).

    The lock is an advisory ``fcntl.flock`` (released by the OS when the process
    dies, so a killed run leaves no stale lock); where ``fcntl`` is missing
    (Windows) no lock is taken.
    """

    def __init__(self, out: Path):
        self.path = Path(out) / STATE_DIR / _LOCK
        self._handle = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        try:
            self._handle = open(self.path, "a+", encoding="utf-8")
        except OSError as error:
            raise OutputFolderError(f"cannot create the lock {self.path}: {error.strerror or error}") from None
        try:
            fcntl.flock(self._handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._handle.seek(0)
            holder = self._handle.read().strip() or "unknown"
            self._handle.close()
            self._handle = None
            raise OutputFolderError(
                f"another motionkit conversion ({holder}) is writing to {self.path.parent.parent}; "
                "wait for it or choose another folder"
            ) from None
        self._handle.seek(0)
        self._handle.truncate()
        self._handle.write(f"pid {os.getpid()}\n")
        self._handle.flush()
        return self

    def __exit__(self, *exc):
        if self._handle is not None:
            self._handle.close()  # closing releases the flock
            self._handle = None
        return False


def remove_stale_temporaries(out: Path, folder_names) -> int:
    """Remove the temporary files a killed run left in our folders; returns how many.

    Only regular files (not symlinks) named like our temporaries, directly in
    ``out/{name}`` for each of ``folder_names`` that is a real folder.
    """
    removed = 0
    for name in folder_names:
        folder = out / name
        if folder.is_symlink() or not folder.is_dir():
            continue
        with os.scandir(folder) as entries:
            for entry in entries:
                if _TEMPORARY.fullmatch(entry.name) and entry.is_file(follow_symlinks=False):
                    try:
                        os.unlink(entry.path)
                        removed += 1
                    except FileNotFoundError:
                        pass
    return removed
