"""`smadrive check FILE...`: validate sources (.toml) and tables (.bin) as a board would."""

from __future__ import annotations

import click

from smadrive.commands.common import Failure, load_any


@click.command("check")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
def command(files: tuple[str, ...]) -> None:
    """Check pattern sources and tables: structure, CRC and the worst-case run of every pattern.

    Prints one line per file; exits 1 if any file fails.
    """
    failed = []
    for path in files:
        try:
            loaded = load_any(path)
        except Failure as e:
            click.echo(f"FAIL {e.message}", err=True)
            failed.append(path)
            continue
        if loaded.run_error is not None:
            click.echo(f"FAIL {path}: {loaded.run_error.message()}", err=True)
            failed.append(path)
            continue
        t = loaded.table
        click.echo(
            f"ok   {path}: crc=0x{t.crc:08X} {t.length} bytes, {t.channel_count} channels, "
            f"{len(t.patterns)} patterns, {len(t.steps)} steps"
        )
    if failed:
        raise Failure(f"{len(failed)} of {len(files)} files failed")
