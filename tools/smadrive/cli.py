"""The `smadrive` command line: a thin click group; each subcommand lives in smadrive.commands."""

from __future__ import annotations

import click

from smadrive import __version__
from smadrive.commands import load_commands


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="smadrive")
def main() -> None:
    """smadrive host tools: compile, check and show pattern tables; drive boards and the twin."""


for _command in load_commands():
    main.add_command(_command)


if __name__ == "__main__":  # pragma: no cover
    main()
