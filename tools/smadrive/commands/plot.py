"""`smadrive plot FILE --pattern NAME -o OUT.png`: timing diagram of a pattern (PNG, SVG, PDF)."""

from __future__ import annotations

import click

from smadrive.commands.boardopts import handles_errors
from smadrive.errors import SmadriveError


@click.command("plot")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--pattern", required=True, metavar="NAME", help="pattern to draw")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="image")
@click.option("--step", metavar="TIME", help='sources: step of shift patterns, e.g. "0.2s"')
@click.option("--repetitions", type=click.IntRange(1, 1000), help="cycles to draw")
@click.option("--duration", metavar="TIME", help='time span to draw, e.g. "10s"')
@click.option(
    "--record",
    "record_file",
    type=click.Path(exists=True, dir_okay=False),
    help="edges recorded by `smadrive record`, drawn over the schedule",
)
@handles_errors
def command(file, pattern, output, step, repetitions, duration, record_file) -> None:
    """Draw the timing diagram of PATTERN of FILE (a .bin or a .toml) to OUTPUT."""
    from smadrive.api import read_record
    from smadrive.commands.common import load_any, parse_step
    from smadrive.plot import timing_diagram

    loaded = load_any(file, None, parse_step(step))
    recorded = read_record(record_file)[1] if record_file else None
    try:
        path = timing_diagram(
            loaded.table,
            pattern,
            output,
            repetitions=repetitions,
            duration=parse_step(duration, "--duration") if duration else None,
            recorded=recorded,
        )
    except KeyError as e:
        raise SmadriveError(f"{file}: {e.args[0]}", "pick one with --pattern NAME") from None
    except (OSError, ValueError) as e:
        raise SmadriveError(f"{output}: cannot write the plot: {e}") from None
    click.echo(f"{path}: timing diagram of {pattern}")
