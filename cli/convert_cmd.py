"""Placeholder: `motionkit convert` is being written (replace this module)."""

import click


@click.command("convert")
def convert() -> None:
    """Not implemented yet."""
    raise click.ClickException("motionkit convert is not implemented yet")
