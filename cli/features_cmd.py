"""Placeholder: `motionkit features` is being written (replace this module)."""

import click


@click.command("features")
def features() -> None:
    """Not implemented yet."""
    raise click.ClickException("motionkit features is not implemented yet")
