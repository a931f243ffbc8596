"""`smadrive compile FILE -o OUT.bin`: compile a pattern source to a validated v1 table."""

from __future__ import annotations

import click

from smadrive.commands.common import Failure, is_binary, load_any, parse_step, write_atomic
from smadrive.table import TableError, validate


@click.command("compile")
@click.argument("source", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(dir_okay=False),
    help="table file to write (written only if the table is fully valid)",
)
@click.option(
    "--pattern",
    "patterns",
    multiple=True,
    metavar="NAME",
    help="include only this pattern (repeatable); default: all, in file order",
)
@click.option(
    "--step",
    "step",
    metavar="TIME",
    help='step interval of generated (shift) patterns, e.g. "0.2s" (default: source)',
)
def command(source: str, output: str, patterns: tuple[str, ...], step: str | None) -> None:
    """Compile SOURCE (a pattern .toml) to a table; nothing is written unless it validates."""
    if is_binary(source):
        raise Failure(f"{source}: is already a table; compile takes a pattern source (.toml)")
    loaded = load_any(source, list(patterns), parse_step(step))
    try:
        validate(loaded.data)  # the same full check a board runs, on the exact bytes written
    except TableError as e:  # pragma: no cover - compile_source already ran the run check
        raise Failure(f"{source}: compiled table fails validation: {e.message()}") from None
    try:
        write_atomic(output, loaded.data)
    except OSError as e:
        raise Failure(f"{output}: cannot write: {e.strerror}") from None
    t = loaded.table
    click.echo(
        f"{output}: crc=0x{t.crc:08X} {t.length} bytes, patterns "
        f"{', '.join(p.name for p in t.patterns)}"
    )
