"""`smadrive clear --port ADDRESS`: clear a latched fault (after the cause was looked at)."""

from __future__ import annotations

import click

from smadrive.commands.boardopts import handles_errors, port_option


@click.command("clear")
@port_option
@handles_errors
def command(port) -> None:
    """Clear the board's latched fault so that patterns can run again."""
    from smadrive import api

    with api.connect(port) as board:
        cleared, reason = board.clear()
        if cleared:
            click.echo(f"{port}: fault {reason} cleared")
        else:
            click.echo(f"{port}: no fault was latched")
