"""Placeholder: `motionkit eval` is being written (replace this module)."""

import click


@click.command("eval")
def eval_command() -> None:
    """Not implemented yet."""
    raise click.ClickException("motionkit eval is not implemented yet")
