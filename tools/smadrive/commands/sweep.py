"""`smadrive sweep FILE`: twin runs over a grid of patterns x step intervals (paper Fig. 7)."""

from __future__ import annotations

from pathlib import Path

import click

from smadrive.commands.boardopts import handles_errors
from smadrive.errors import SmadriveError


def _steps(value: str) -> list[float]:
    """'0.1..1.0/0.1' (a range) or '0.2,0.4,0.6' (a list), seconds."""
    try:
        if ".." in value:
            rng, _, inc = value.partition("/")
            a, b = (float(x.rstrip("s")) for x in rng.split(".."))
            d = float(inc.rstrip("s")) if inc else 0.1
            n = int(round((b - a) / d)) + 1
            return [round(a + i * d, 6) for i in range(n)]
        return [float(x.strip().rstrip("s")) for x in value.split(",") if x.strip()]
    except ValueError:
        raise click.BadParameter(
            f"{value!r}: expected 0.1..1.0/0.1 or 0.2,0.4", param_hint="--steps"
        ) from None


@click.command("sweep")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("--patterns", default="BF,BG,BFG", show_default=True, help="comma-separated")
@click.option("--steps", default="0.1..1.0/0.1", show_default=True, help="seconds: range or list")
@click.option("--duration", default="10s", show_default=True, metavar="TIME", help="sim time")
@click.option("--scene", type=click.Path(exists=True, dir_okay=False), help="twin scene .toml")
@click.option("--workers", default=2, show_default=True, type=click.IntRange(1, 64))
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    help="Dask scheduler, e.g. tcp://host:8786 (runs the cells on its workers)",
)
@click.option(
    "--connect-timeout", default=10.0, show_default=True, metavar="S", help="for --scheduler"
)
@click.option("--out-dir", default="out", show_default=True, help="sweep.csv/.json/.png here")
@click.option("--progress/--no-progress", default=True, help="progress bar on stderr")
@click.option(
    "--ensemble", type=click.IntRange(2, 1000), metavar="N", help="N perturbed runs per cell"
)
@handles_errors
def command(
    file,
    patterns,
    steps,
    duration,
    scene,
    workers,
    scheduler,
    connect_timeout,
    out_dir,
    progress,
    ensemble,
):
    """Run the twin on every PATTERN x STEP cell of FILE; print the distance table, write
    sweep.csv, sweep.json and sweep.png (distance against step, one line per pattern)."""
    from tqdm import tqdm

    from smadrive.commands.common import parse_step
    from smadrive.sweep import check_scheduler, plot_cells, sweep, table_text, write_results

    check_scheduler(scheduler)

    pats = [p.strip() for p in patterns.split(",") if p.strip()]
    grid = _steps(steps)
    if not pats or not grid:
        raise SmadriveError("sweep: empty grid", "give --patterns and --steps")
    dur = parse_step(duration, "--duration")
    bar = tqdm(total=len(pats) * len(grid), desc="sweep", unit="run", disable=not progress)

    def tick(cell):
        bar.set_postfix_str(f"{cell.pattern} {cell.step_s:g}s")
        bar.update(1)

    try:
        cells = sweep(
            file,
            pats,
            grid,
            duration=dur,
            scene=scene,
            workers=workers,
            scheduler=scheduler,
            progress=tick,
            ensemble=ensemble,
            connect_timeout=connect_timeout,
        )
    finally:
        bar.close()
    out = Path(out_dir)
    write_results(cells, out / "sweep.csv", out / "sweep.json")
    png = plot_cells(cells, out / "sweep.png", dur)
    click.echo(table_text(cells), nl=False)
    click.echo(f"results: {out / 'sweep.csv'}, {out / 'sweep.json'}; plot: {png}")
    failed = [c for c in cells if c.error and not c.refused]
    if failed:
        raise SmadriveError(f"sweep: {len(failed)} of {len(cells)} runs failed: {failed[0].error}")
