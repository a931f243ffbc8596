"""`smadrive run PATTERN --port ADDRESS [--for TIME]`: start a pattern of the board's table."""

from __future__ import annotations

import time

import click

from smadrive.commands.boardopts import handles_errors, port_option
from smadrive.errors import Interrupted


@click.command("run")
@click.argument("pattern")
@port_option
@click.option("--for", "for_", metavar="TIME", help='run this long, then stop, e.g. "5s"')
@click.option("--flash", "file", type=click.Path(dir_okay=False), help="flash FILE first")
@handles_errors
def command(pattern, port, for_, file) -> None:
    """Start PATTERN (a name or an index) on the board.

    Without --for the board keeps running after the command ends (a real board; an emulated
    one started by posix:// or qemu:// ends with the command, so give --for).
    """
    from smadrive import api
    from smadrive.commands.boardopts import load_table
    from smadrive.commands.common import parse_step

    duration = parse_step(for_, "--for") if for_ else None
    target: str | int = int(pattern) if pattern.isdigit() else pattern
    with api.connect(port) as board:
        if file:
            r = board.flash(load_table(file).data)
            click.echo(f"{file}: {'already on the board' if r.skipped else 'flashed'}")
        idx = board.run(target)
        click.echo(f"{port}: running pattern {idx} ({pattern})")
        if not duration and board.board.kind != "serial":
            click.echo(
                f"note: {port} is an emulated board started for this command: it ends with "
                "it (give --for TIME to watch it run)",
                err=True,
            )
        if duration:
            t_end = time.monotonic() + duration
            try:
                while time.monotonic() < t_end:
                    board.link.poll(min(0.1, max(0.0, t_end - time.monotonic())))
                    board.link.events.clear()
            except KeyboardInterrupt:
                board.stop()  # the coils must not go on heating after the user gave up
                raise Interrupted(f"{port}: run {pattern} interrupted by Ctrl-C: stopped") from None
            board.stop()
            st = board.status()
            click.echo(f"{port}: stopped after {duration:g} s, state {st['state']}")
