"""`smadrive flash FILE --port ADDRESS`: upload a table with progress, verify, skip if the same."""

from __future__ import annotations

import click

from smadrive.commands.boardopts import handles_errors, load_table, port_option


@click.command("flash")
@click.argument("file", type=click.Path(dir_okay=False))
@port_option
@click.option("--pattern", "patterns", multiple=True, metavar="NAME", help="sources: only these")
@click.option("--step", metavar="TIME", help='sources: step of shift patterns, e.g. "0.2s"')
@click.option("--force", is_flag=True, help="upload even if the board holds the same CRC")
@click.option("--no-verify", is_flag=True, help="skip the identify after the upload")
@click.option("--progress/--no-progress", default=True, help="progress bar on stderr")
@handles_errors
def command(file, port, patterns, step, force, no_verify, progress) -> None:
    """Upload FILE (a table .bin, or a source .toml compiled on the fly) to the board.

    The table is checked on the host first (structure, CRC, every limit), then against the
    board (channel count, tick, size). If the board already holds a table with the same CRC
    nothing is sent. A running pattern is stopped. After the upload the board is asked which
    table it holds (verify). On any failure the board keeps its old table.
    """
    from tqdm import tqdm

    from smadrive import api
    from smadrive.commands.common import parse_step

    t = load_table(file, list(patterns), parse_step(step))
    with api.connect(port) as board:
        info = board.info()
        click.echo(
            f"{port}: {info.board} ({info.channels} channels, firmware {info.firmware}), "
            f"table {info.crc_text}"
        )
        bar = None

        def on_progress(done: int, total: int) -> None:
            nonlocal bar
            if bar is None:  # only once bytes flow: checks that refuse print no empty bar
                bar = tqdm(
                    total=total, unit="B", unit_scale=True, desc="flash", disable=not progress
                )
            bar.update(done - bar.n)

        try:
            r = board.flash(
                t.data, force=force, verify=not no_verify, progress=on_progress, name=t.path
            )
        finally:
            if bar is not None:
                bar.close()
        if r.skipped:
            click.echo(f"{t.path}: the board already holds crc 0x{r.crc:08X}: nothing sent")
            return
        rate = r.length / r.seconds if r.seconds > 0 else 0.0
        click.echo(
            f"{t.path}: flashed crc 0x{r.crc:08X}, {r.length} bytes in {r.seconds:.2f} s "
            f"({rate / 1000:.1f} kB/s, {r.retransmits} retransmits) to slot {r.slot}"
            f"{', verified' if not no_verify else ''}"
            f"{'; a running pattern was stopped first' if r.stopped_run else ''}"
        )
        if r.fault:
            click.echo(
                f"note: fault {r.fault} is still latched: nothing runs until "
                f"`smadrive clear --port {port}`",
                err=True,
            )
