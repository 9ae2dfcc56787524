"""Placeholder: `motionkit demo` is being written (replace this module)."""

import click


@click.command("demo")
def demo() -> None:
    """Not implemented yet."""
    raise click.ClickException("motionkit demo is not implemented yet")
