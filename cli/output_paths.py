"""The one output rule of every command that writes (motionkit and mcm).

A target that exists is replaced only with ``--overwrite``; a symbolic link is
never written through (even with ``--overwrite``: the link may point anywhere);
a folder is never replaced by a file.  Checked before any work is done, so a
refused run costs nothing.  The writes themselves are atomic
(:mod:`motionkit.io`).  ``motionkit convert`` has its own, stricter rules for
its output folder (``motionkit/convert/output_folder.py``).
"""

from __future__ import annotations

from pathlib import Path

import click


def checked_output(path, *, overwrite: bool) -> Path:
    """``path`` if it may be written: not a symlink, not a folder, and absent unless ``overwrite``."""
    path = Path(path)
    if path.is_symlink():
        raise click.ClickException(f"{path} is a symbolic link; refusing to write through it")
    if path.is_dir():
        raise click.ClickException(f"{path} is a directory")
    if path.exists() and not overwrite:
        raise click.ClickException(f"{path} exists (use --overwrite to replace it)")
    return path


def checked_output_folder(folder, names, *, overwrite: bool) -> Path:
    """``folder`` if the entries ``names`` a run writes in it may be written (each: :func:`checked_output`,
    folders among them included), and ``folder`` itself is no symlink or file."""
    folder = Path(folder)
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise click.ClickException(f"{folder} must be a folder (not a file or a symbolic link)")
    for name in names:
        target = folder / name
        if target.is_symlink():
            raise click.ClickException(f"{target} is a symbolic link; refusing to write through it")
        if target.exists() and not overwrite:
            raise click.ClickException(f"{target} exists (use --overwrite to replace it)")
    return folder
