"""`smadrive stop --port ADDRESS [--estop]`: stop the pattern, or latch an emergency stop."""

from __future__ import annotations

import click

from smadrive.commands.boardopts import handles_errors, port_option


@click.command("stop")
@port_option
@click.option(
    "--estop", is_flag=True, help="emergency stop: all off and a fault latched (`smadrive clear`)"
)
@handles_errors
def command(port, estop) -> None:
    """Stop the running pattern (all channels off), or with --estop latch a fault."""
    from smadrive import api

    with api.connect(port) as board:
        if estop:
            board.estop()
            click.echo(f"{port}: emergency stop: all channels off, fault latched")
        else:
            board.stop()
            click.echo(f"{port}: stopped, all channels off")
