"""``motionkit`` click application: the group and the registration of its commands.

Each command lives in its own module; errors meant for the user are raised as
:class:`click.ClickException` (one line, exit status 1) or
:class:`motionkit.MotionkitError` (turned into one by :func:`main`).
"""

from __future__ import annotations

import click

from motionkit import __version__

from .entry import MotionkitGroup, run_entry_point


@click.group(cls=MotionkitGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="motionkit")
def cli() -> None:
    """motionkit: motion datasets to HumanML3D arrays, and motion metrics."""


def _register() -> None:
    # Imported here so that ``motionkit --help`` lists every command while each
    # module stays independent of the others.
    from . import (convert_cmd, demo_cmd, eval_cmd, export_cmd, features_cmd, fit_cmd, humanml3d_cmd, kit_cmd,
                   mirror_cmd, plot_cmd, render_cmd, study_cmd)

    features_cmd.features.add_command(mirror_cmd.mirror)
    convert_cmd.convert.add_command(humanml3d_cmd.convert_humanml3d)
    convert_cmd.convert.add_command(kit_cmd.convert_kit)
    cli.add_command(features_cmd.features)
    cli.add_command(convert_cmd.convert)
    cli.add_command(eval_cmd.eval_command)
    cli.add_command(demo_cmd.demo)
    cli.add_command(render_cmd.render)
    cli.add_command(plot_cmd.plot)
    cli.add_command(fit_cmd.fit)
    cli.add_command(export_cmd.export)
    cli.add_command(study_cmd.study)


_register()


def main(argv=None) -> None:
    """Console-script entry point: library errors become one-line messages."""
    run_entry_point(cli, argv, prog_name="motionkit")


if __name__ == "__main__":  # pragma: no cover
    main()
