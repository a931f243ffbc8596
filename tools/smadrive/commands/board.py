"""`smadrive board ADDRESS`: start an emulated board and keep it running for other commands."""

from __future__ import annotations

import time

import click

from smadrive.commands.boardopts import handles_errors


@click.command("board")
@click.argument("address")
@handles_errors
def command(address) -> None:
    """Start the emulated board ADDRESS (posix://..., qemu://..., twin://...) and print the
    plain address other commands can use (--port), until Ctrl-C stops it.

    \b
    smadrive board "qemu://?channels=9"        # prints e.g. socket://127.0.0.1:40123
    smadrive flash out/bf.bin --port socket://127.0.0.1:40123
    """
    from smadrive.boards import EMULATED, open_board

    if address.split("://", 1)[0] not in EMULATED:
        raise click.BadParameter("give posix://, qemu:// or twin:// (with options)", "ADDRESS")
    b = open_board(address)
    try:
        b.port.close()  # the board stays; each command opens its own connection
        b.port = None
        flash = f", flash {b.flash}" if b.flash else ""
        click.echo(f"{b.kind} board ({b.channels} channels{flash}) at:")
        click.echo(b.serial_url, color=False)
        click.echo("Ctrl-C stops it", err=True)
        while b.alive():
            time.sleep(0.2)
        raise click.ClickException(f"{address}: the board exited ({b.proc.returncode})")
    except KeyboardInterrupt:
        click.echo(f"{address}: stopped", err=True)
    finally:
        b.close()
