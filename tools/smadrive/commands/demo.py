"""`smadrive demo`: the README's main job with no board: compile, QEMU board, flash, run, record,
twin prediction and plots (scripts/demo builds first, then runs this)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

from smadrive.commands.boardopts import handles_errors


def say(msg: str) -> None:
    click.secho(f"\n== {msg}", bold=True)


def edge_check(table: bytes, pattern: int, events: list[dict]) -> str:
    """Compare recorded edges with the table's schedule (from the run's first boundary)."""
    from smadrive.protocol import expected_edges

    start = next((e for e in events if e["kind"] == "run" and e["a"] == 1), None)
    if start is None:
        return "no run start recorded: edges not compared"
    got = [(e["tick"], e["channel"], e["a"]) for e in events if e["kind"] == "edge"]
    period = int.from_bytes(table[14:16], "little")
    last = max((t for t, _, _ in got), default=start["tick"])
    periods = (last - start["tick"]) // period
    want = [e for e in expected_edges(table, pattern, start["tick"], periods) if e[0] <= last]
    got = [e for e in got if e[0] < start["tick"] + periods * period]
    want = [e for e in want if e[0] < start["tick"] + periods * period]
    holds = [e for e in events if e["kind"] == "hold" and e["b"] == 1]
    for i, (g, w) in enumerate(zip(got, want, strict=False)):
        if g != w:
            why = ""
            if holds:
                h = holds[0]
                why = f"; the board's guard held channel {h['channel']} (code {h['a']}) at tick "
                why += f"{h['tick']}, {len(holds)} holds in all"
            return (
                f"{len(got)} edges recorded; they differ from the schedule from edge {i}: "
                f"board {g}, schedule {w} (tick, channel, level){why}"
            )
    if len(got) != len(want):
        return f"{len(got)} edges recorded, the schedule has {len(want)} in the same periods"
    return f"all {len(got)} recorded edges match the table's schedule to the tick"


@click.command("demo")
@click.option(
    "--source",
    help="pattern source (default: the repository's tools/patterns/circular.toml)",
)
@click.option("--pattern", default="BF", show_default=True)
@click.option("--board", "address", default="qemu://?channels=9", show_default=True)
@click.option("--run-for", default="5s", show_default=True, metavar="TIME", help="board time")
@click.option("--duration", default="10s", show_default=True, metavar="TIME", help="twin time")
@click.option("--out-dir", default="out", show_default=True)
@handles_errors
def command(source, pattern, address, run_for, duration, out_dir) -> None:
    """Run the whole path with no board attached and print the prediction and the plots."""
    from smadrive import api
    from smadrive.boards import ROOT
    from smadrive.commands import check as check_cmd
    from smadrive.commands import compile as compile_cmd
    from smadrive.commands import show as show_cmd
    from smadrive.commands.common import parse_step
    from smadrive.plot import timing_diagram
    from smadrive.simulate import replay, simulate
    from smadrive.table import decode

    # Bad times are usage errors before anything starts (not after the board has booted).
    seconds = parse_step(run_for, "--run-for")
    dur = parse_step(duration, "--duration")
    if source is None:
        source = str(ROOT / "tools" / "patterns" / "circular.toml")
        try:
            source = str(Path(source).relative_to(Path.cwd()))
        except ValueError:
            pass  # not below the working directory: keep the absolute path
    t_all = time.monotonic()
    ctx = click.get_current_context()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(source).stem
    all_bin = out / f"{stem}.bin"
    table_bin = out / f"{stem}-{pattern}.bin"

    say(f"smadrive check {source}")
    ctx.invoke(check_cmd.command, files=(source,))
    say(f"smadrive compile {source} -o {all_bin}")
    ctx.invoke(compile_cmd.command, source=source, output=str(all_bin), patterns=(), step=None)
    say(f"smadrive show {all_bin}")
    ctx.invoke(show_cmd.command, file=str(all_bin), canonical=False, patterns=(), step=None)
    say(f"smadrive compile {source} --pattern {pattern} -o {table_bin}")
    ctx.invoke(
        compile_cmd.command, source=source, output=str(table_bin), patterns=(pattern,), step=None
    )
    data = table_bin.read_bytes()
    table = decode(data)
    timing = timing_diagram(table, pattern, out / f"{stem}-{pattern}-timing.png")
    click.echo(f"timing diagram: {timing}")

    say(f"board {address}: boot, identify")
    rec = out / f"{stem}-{pattern}-edges.jsonl"
    with api.connect(address) as board:
        info = board.info()
        click.echo(
            f"{info.board}: {info.channels} channels, firmware {info.firmware}, protocol "
            f"{info.protocol}, window {info.window}, table {info.crc_text}"
        )
        say(f"smadrive flash {table_bin} (upload over the emulated UART, verify)")
        from tqdm import tqdm

        bar = tqdm(total=len(data), unit="B", unit_scale=True, desc="flash")
        try:
            r = board.flash(data, progress=lambda d, _t: bar.update(d - bar.n), name=str(table_bin))
        finally:
            bar.close()
        if r.skipped:
            click.echo(f"the board already holds crc 0x{r.crc:08X}: nothing sent")
        else:
            click.echo(
                f"flashed crc 0x{r.crc:08X}, {r.length} bytes in {r.seconds:.2f} s, verified by "
                f"identify: {board.info().crc_text}"
            )
        say(f"smadrive record --run {pattern} --duration {run_for} -o {rec}")
        rr = board.record(rec, seconds, pattern=pattern)
        click.echo(
            f"{rr.events} events, {rr.edges} edges over {rr.board_seconds:.2f} s of board time "
            f"({rr.wall_seconds:.1f} s wall); {rr.gaps} gaps, {rr.lost} lost"
        )
    _, events = api.read_record(rec)
    click.echo(edge_check(data, table.pattern_index(pattern), events))
    overlay = timing_diagram(
        table,
        pattern,
        out / f"{stem}-{pattern}-recorded.png",
        duration=seconds,
        recorded=events,
        title=f"{pattern}: schedule and the edges recorded on {info.board} ({address})",
    )

    say(f"twin: smatwin replay of the {rr.edges} recorded edges")
    rep = replay(data, pattern, rec)
    (out / f"{stem}-{pattern}-replay.json").write_text(json.dumps(rep) + "\n")
    if rep.get("match"):
        click.echo(
            f"the twin's schedule of the same table matches all {rep['edges_matched']} "
            f"recorded edges; the motion they cause: {rep['distance_mm']:.1f} mm in "
            f"{rep['sim_s']:.2f} s"
        )
    else:
        click.echo(f"the recorded edges differ from the twin's schedule: {rep['first_mismatch']}")
    say(f"twin: smadrive simulate {table_bin} --pattern {pattern} --duration {duration}")
    res = simulate(  # the very table that was flashed
        str(table_bin),
        pattern,
        duration=dur,
        plot_dir=out,
        plot_prefix=f"{stem}-{pattern}",
    )
    (out / f"{stem}-{pattern}-prediction.json").write_text(json.dumps(res) + "\n")
    for w in res.get("warnings", []):
        click.echo(f"twin warning: {w}")

    say("result")
    if rep.get("match"):
        click.echo(
            f"replayed: the board's own edges move the robot {rep['distance_mm']:.1f} mm in "
            f"{rep['sim_s']:.2f} s of board time"
        )
    click.echo(
        f"predicted: {pattern} crawls {res['distance_mm']:.1f} mm in {res['sim_s']:g} s "
        f"(jump height {res['jump_height_mm']:.1f} mm; twin {res['wall_s']:.2f} s)"
    )
    click.echo(f"timing diagram:          {timing}")
    click.echo(f"schedule vs board edges: {overlay}")
    click.echo(f"recorded edges:          {rec}")
    click.echo(f"replay (JSON):           {out / f'{stem}-{pattern}-replay.json'}")
    click.echo(f"trajectory:              {res['plots']['trajectory']}")
    click.echo(f"ring animation:          {res['plots']['ring']}")
    click.echo(f"prediction (JSON):       {out / f'{stem}-{pattern}-prediction.json'}")
    click.echo(f"demo done in {time.monotonic() - t_all:.1f} s")
