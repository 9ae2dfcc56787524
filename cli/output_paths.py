"""Output-path checks shared by ``fit`` and ``export``: never overwrite by surprise, never through a link."""

from __future__ import annotations

from pathlib import Path

import click


def checked_output(path, *, overwrite: bool) -> Path:
    """``path`` if it may be written: not a symlink, and absent unless ``overwrite``."""
    path = Path(path)
    if path.is_symlink():
        raise click.ClickException(f"{path} is a symbolic link; refusing to write through it")
    if path.exists() and not overwrite:
        raise click.ClickException(f"{path} exists (use --overwrite to replace it)")
    if path.exists() and path.is_dir():
        raise click.ClickException(f"{path} is a directory")
    return path
