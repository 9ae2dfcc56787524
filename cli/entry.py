"""Console-script wrapper shared by ``motionkit`` and the model packages' CLIs (e.g. ``mcm``)."""

from __future__ import annotations

import sys

import click

from motionkit import MotionkitError


class MotionkitGroup(click.Group):
    """A click group that turns :class:`motionkit.MotionkitError` into a one-line click error.

    The one place that does it: commands let library errors propagate (also
    under ``click.testing.CliRunner``, which does not go through
    :func:`run_entry_point`).
    """

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except MotionkitError as error:
            raise click.ClickException(str(error)) from None


#: Exit status after Ctrl-C (128 + SIGINT), distinct from 1 = "something failed".
INTERRUPTED_STATUS = 130


def run_entry_point(group: click.Group, argv=None, *, prog_name: str) -> None:
    """Run a click group so that every error meant for the user is one line, never a traceback.

    :class:`click.ClickException` and :class:`motionkit.MotionkitError` print
    ``Error: ...`` and exit 1 (usage errors 2); Ctrl-C prints ``Interrupted.``
    and exits 130; the exit code of ``click.exceptions.Exit`` is propagated
    (click returns it instead of exiting when ``standalone_mode=False``).
    """
    try:
        status = group.main(args=argv, prog_name=prog_name, standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):
        # click turns KeyboardInterrupt into Abort; both mean the user stopped us.
        click.echo("Interrupted.", err=True)
        sys.exit(INTERRUPTED_STATUS)
    except click.ClickException as error:
        error.show()
        sys.exit(error.exit_code)
    except MotionkitError as error:
        click.echo(f"Error: {error}", err=True)
        sys.exit(1)
    if isinstance(status, int) and status != 0:
        sys.exit(status)
