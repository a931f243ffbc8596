"""`smadrive record --port ADDRESS -o FILE`: telemetry (edges, events) to JSON lines or CSV."""

from __future__ import annotations

import click

from smadrive.commands.boardopts import handles_errors, port_option


@click.command("record")
@port_option
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="file")
@click.option("--duration", metavar="TIME", help='board time to record, e.g. "5s"')
@click.option("--run", "pattern", metavar="PATTERN", help="start this pattern, stop it at the end")
@click.option("--until-end", is_flag=True, help="end when the run ends (finite patterns)")
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["jsonl", "csv"]),
    help="default: csv for *.csv, else jsonl",
)
@click.option("--flash", "file", type=click.Path(dir_okay=False), help="flash FILE first")
@handles_errors
def command(port, output, duration, pattern, until_end, fmt, file) -> None:
    """Record the board's telemetry to OUTPUT (format: docs/tools.md).

    With --run the pattern is started after telemetry is on (so the first edge is recorded)
    and stopped at the end. --duration counts board time from the run's start.
    """
    from smadrive import api
    from smadrive.commands.boardopts import load_table
    from smadrive.commands.common import parse_step

    seconds = parse_step(duration, "--duration") if duration else None
    if seconds is None and not until_end:
        raise click.UsageError("give --duration or --until-end")
    target = None
    if pattern is not None:
        target = int(pattern) if pattern.isdigit() else pattern
    with api.connect(port) as board:
        if file:
            board.flash(load_table(file).data)
        r = board.record(output, seconds, fmt=fmt, pattern=target, until_end=until_end)
    click.echo(
        f"{r.path}: {r.events} events ({r.edges} edges) over {r.board_seconds:.3f} s of board "
        f"time in {r.wall_seconds:.2f} s; {r.gaps} telemetry gaps, {r.lost} events lost"
        f"{'; the run ended' if r.run_ended else ''}"
    )
