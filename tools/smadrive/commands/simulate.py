"""`smadrive simulate FILE --pattern NAME [--step] [--duration] [--json] [--plot]`: the twin."""

from __future__ import annotations

import json

import click

from smadrive.commands.boardopts import handles_errors
from smadrive.errors import SimulationError


@click.command("simulate")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--pattern", required=True, metavar="NAME", help="pattern to play")
@click.option(
    "--step",
    metavar="TIME",
    help='step interval of a shift pattern, e.g. "0.2s" (with --pattern NAME@Tk: step k lasts it)',
)
@click.option("--duration", default="10s", show_default=True, metavar="TIME", help="sim time")
@click.option("--scene", type=click.Path(exists=True, dir_okay=False), help="twin scene .toml")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object")
@click.option("--plot", is_flag=True, help="write the trajectory plot and a ring animation")
@click.option("--out-dir", default="out", show_default=True, help="where --plot writes")
@click.option(
    "--ensemble",
    type=click.IntRange(2, 1000),
    metavar="N",
    help="N runs from perturbed starts; report the mean and spread (chaotic gaits)",
)
@click.option(
    "--set",
    "sets",
    multiple=True,
    metavar="'KEY = VALUE'",
    help="override a scene key, e.g. --set 'terrain.slope = \"10 deg\"' (repeatable)",
)
@handles_errors
def command(file, pattern, step, duration, scene, as_json, plot, out_dir, ensemble, sets) -> None:
    """Predict what PATTERN of FILE (.toml or .bin) makes the robot do, with the twin.

    Prints the distance crawled and the jump height (--json: the twin's whole result with at
    least distance_mm, jump_height_mm, sim_s, wall_s, warnings). Exits 11 if the twin's run
    is not valid (its warnings say why).
    """
    from smadrive.commands.common import parse_step
    from smadrive.simulate import simulate

    step_s = parse_step(step)
    dur = parse_step(duration, "--duration")
    if ensemble and plot:
        raise click.UsageError("--plot draws one run: drop --ensemble or --plot")
    res = simulate(
        file,
        pattern,
        step=step_s,
        duration=dur,
        scene=scene,
        plot_dir=out_dir if plot else None,
        ensemble=ensemble,
        sets=list(sets),
    )
    if as_json:
        click.echo(json.dumps(res))
    else:
        d, j = res.get("distance_mm"), res.get("jump_height_mm")
        if ensemble and res.get("distance_stats"):
            st = res["distance_stats"]
            click.echo(
                f"{pattern}{f' at {step_s:g} s steps' if step_s else ''}, {ensemble} runs: "
                f"distance {st['mean']:.1f} +- {st['std']:.1f} mm (min {st['min']:.1f}, max "
                f"{st['max']:.1f}), jump height {j:.1f} mm ({res['command_wall_s']:.2f} s)"
            )
        else:
            click.echo(
                f"{pattern}{f' at {step_s:g} s steps' if step_s else ''}: "
                f"distance {d if d is None else f'{d:.1f}'} mm, jump height "
                f"{j if j is None else f'{j:.1f}'} mm in {res['sim_s']:g} s simulated "
                f"({res['wall_s']:.2f} s twin, {res['command_wall_s']:.2f} s total)"
            )
        if res.get("octant_start") or res.get("octant_end"):  # the sphere twin reports them
            click.echo(f"octant {res.get('octant_start')} -> {res.get('octant_end')}")
        for w in res.get("warnings", []):
            click.echo(f"warning: {w}", err=True)
        for k, v in res.get("plots", {}).items():
            click.echo(f"{k}: {v}")
    if not res.get("valid", True):
        raise SimulationError(
            f"the twin's run of {pattern} is not valid: {'; '.join(res.get('warnings', []))}",
            "see the warnings; try a smaller --step or a shorter --duration",
        )
