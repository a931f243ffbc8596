"""A grid of twin runs over patterns and step intervals (the paper's Fig. 7: BF, BG, BFG at
0.1 .. 1.0 s, distance in 10 s), on local processes; results as a table, CSV/JSON and a plot.

    from smadrive.sweep import sweep
    cells = sweep("tools/patterns/circular.toml", ["BF", "BG", "BFG"], [0.1, 0.2, 0.5])

Each cell compiles one pattern at one step and runs `smatwin run` (smadrive.simulate), in a
concurrent.futures process pool (`workers`, default 2: the machine is shared), or, given a
scheduler address (`scheduler="tcp://host:8786"`), as tasks on a Dask cluster (the optional
`cluster` extra: dask.distributed). Cluster workers run the same `_run_cell`, so they need
smadrive installed and `smatwin` built at the same paths (a shared checkout) or `SMATWIN` set.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from smadrive.errors import ClusterError, DependencyMissingError, ExitCode, SmadriveError

FIG7_PATTERNS = ["BF", "BG", "BFG"]
FIG7_STEPS = [round(0.1 * k, 1) for k in range(1, 11)]


@dataclass
class Cell:
    pattern: str
    step_s: float
    distance_mm: float | None = None
    jump_height_mm: float | None = None
    valid: bool = False
    wall_s: float = 0.0
    warnings: list[str] = field(default_factory=list)
    error: str | None = None
    refused: bool = False  # the compiler refused the table: it breaks a coil limit
    distance_std: float | None = None  # with an ensemble: the spread over its runs


def _run_cell(
    path: str, pattern: str, step: float, duration: float, scene: str | None, ensemble=None
) -> Cell:
    from smadrive.simulate import simulate

    c = Cell(pattern, step)
    try:
        r = simulate(path, pattern, step=step, duration=duration, scene=scene, ensemble=ensemble)
    except SmadriveError as e:
        c.error = e.line()
        c.refused = e.code == ExitCode.TABLE_REFUSED
        return c
    c.distance_mm = r.get("distance_mm")
    c.jump_height_mm = r.get("jump_height_mm")
    c.valid = bool(r.get("valid"))
    c.wall_s = float(r.get("command_wall_s", 0.0))
    c.warnings = list(r.get("warnings", []))
    if r.get("distance_stats"):
        c.distance_std = r["distance_stats"].get("std")
    return c


def check_scheduler(scheduler: str | None) -> None:
    """With a scheduler address, dask.distributed must be importable; say how to get it."""
    if scheduler is None:
        return
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise DependencyMissingError(
            f"sweep --scheduler {scheduler}: running on a Dask cluster needs dask.distributed, "
            "which is not installed",
            'pip install -e "tools[cluster]" (scripts/setup does), or run without --scheduler',
        ) from None


def _connect(scheduler: str, timeout: float):
    """A dask.distributed Client on `scheduler`, with at least one worker; ClusterError if not."""
    from distributed import Client

    hint = (
        "start one with `dask scheduler` and `dask worker ADDRESS` on each machine, "
        "or run without --scheduler (local processes)"
    )
    try:
        client = Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as e:
        raise ClusterError(
            f"sweep --scheduler {scheduler}: cannot reach the Dask scheduler "
            f"within {timeout:g} s ({type(e).__name__}: {e})",
            hint,
        ) from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (OSError, TimeoutError):
        client.close()
        raise ClusterError(
            f"sweep --scheduler {scheduler}: the scheduler has no workers after {timeout:g} s",
            hint,
        ) from None
    return client


def _sweep_cluster(scheduler, grid, args, progress, timeout) -> dict[tuple[str, float], Cell]:
    from distributed import as_completed as completed

    client = _connect(scheduler, timeout)
    results: dict[tuple[str, float], Cell] = {}
    try:
        # pure=False: a cell is a run of an external program, never deduplicated by Dask
        futs = [client.submit(_run_cell, args[0], p, s, *args[1:], pure=False) for p, s in grid]
        where = {f.key: cell for f, cell in zip(futs, grid, strict=True)}
        for f in completed(futs):
            try:
                c = f.result()
            except Exception as e:  # a worker died or could not run the cell: name the cell
                p, s = where[f.key]
                c = Cell(p, s, error=f"on the cluster: {type(e).__name__}: {e}")
            results[(c.pattern, c.step_s)] = c
            if progress:
                progress(c)
    finally:
        client.close()
    return results


def sweep(
    path: str | Path,
    patterns: list[str],
    steps: list[float],
    *,
    duration: float = 10.0,
    scene: str | Path | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[Cell], None] | None = None,
    ensemble: int | None = None,
    connect_timeout: float = 10.0,
) -> list[Cell]:
    """Run every (pattern, step) cell; returns the cells in grid order (patterns, then steps).

    A cell whose table breaks a coil limit is `refused` (a board would refuse it too): a
    result, not a failure."""
    check_scheduler(scheduler)
    grid = [(p, s) for p in patterns for s in steps]
    results: dict[tuple[str, float], Cell] = {}
    sc = None if scene is None else str(scene)
    if scheduler is not None:
        # a worker's working directory is its own: send absolute paths (a shared checkout)
        where = (str(Path(path).resolve()), duration, sc and str(Path(sc).resolve()), ensemble)
        results = _sweep_cluster(scheduler, grid, where, progress, connect_timeout)
    elif workers <= 1:
        for p, s in grid:
            c = _run_cell(str(path), p, s, duration, sc, ensemble)
            results[(p, s)] = c
            if progress:
                progress(c)
    else:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            futs = [ex.submit(_run_cell, str(path), p, s, duration, sc, ensemble) for p, s in grid]
            for f in as_completed(futs):
                c = f.result()
                results[(c.pattern, c.step_s)] = c
                if progress:
                    progress(c)
    return [results[k] for k in grid]


def table_text(cells: list[Cell]) -> str:
    """Distance in mm, one row per pattern, one column per step ('-' where a cell failed)."""
    patterns = list(dict.fromkeys(c.pattern for c in cells))
    steps = list(dict.fromkeys(c.step_s for c in cells))
    by = {(c.pattern, c.step_s): c for c in cells}
    head = "distance [mm]  " + "".join(f"{s:>8g}s" for s in steps)
    lines = [head]
    for p in patterns:
        row = f"{p:<15}"
        for s in steps:
            c = by[(p, s)]
            v = c.distance_mm
            mark = "" if c.valid else "*"
            text = "refused" if c.refused else "-" if v is None else f"{v:.1f}{mark}"
            row += f"{text:>9}"
        lines.append(row)
    best = max(
        (c for c in cells if c.valid and c.distance_mm is not None),
        default=None,
        key=lambda c: c.distance_mm,
    )
    if best is not None:
        lines.append(f"best: {best.pattern} at {best.step_s:g} s: {best.distance_mm:.1f} mm")
    if any(not c.valid and c.error is None for c in cells):
        lines.append("* the twin marked the run not valid (see the CSV's warnings)")
    if any(c.refused for c in cells):
        lines.append("refused: the table breaks a coil limit at that step (board would refuse)")
    if any(c.error and not c.refused for c in cells):
        lines.append("-: the run failed (see the CSV's error column)")
    return "\n".join(lines) + "\n"


def write_results(cells: list[Cell], out_csv: Path | None, out_json: Path | None) -> None:
    if out_csv is not None:
        out_csv.parent.mkdir(parents=True, exist_ok=True)
        with open(out_csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                [
                    "pattern",
                    "step_s",
                    "distance_mm",
                    "distance_std_mm",
                    "jump_height_mm",
                    "valid",
                    "wall_s",
                    "warnings",
                    "error",
                ]
            )
            for c in cells:
                w.writerow(
                    [
                        c.pattern,
                        c.step_s,
                        c.distance_mm,
                        c.distance_std,
                        c.jump_height_mm,
                        int(c.valid),
                        f"{c.wall_s:.3f}",
                        " | ".join(c.warnings),
                        c.error or "",
                    ]
                )
    if out_json is not None:
        out_json.parent.mkdir(parents=True, exist_ok=True)
        out_json.write_text(json.dumps([asdict(c) for c in cells], indent=1) + "\n")


def plot_cells(cells: list[Cell], out: Path, duration: float) -> Path:
    """Distance against step interval, one line per pattern (like the paper's Fig. 7)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    styles = [("o", "-"), ("s", "--"), ("^", ":"), ("D", "-."), ("v", "-")]
    for k, p in enumerate(dict.fromkeys(c.pattern for c in cells)):
        marker, line = styles[k % len(styles)]
        ok = [c for c in cells if c.pattern == p and c.valid and c.distance_mm is not None]
        if ok:
            xs, ys = [c.step_s for c in ok], [c.distance_mm for c in ok]
            (h,) = ax.plot(xs, ys, marker=marker, ls=line, label=p, mfc="none")
            if any(c.distance_std for c in ok):  # ensemble means: their spread as error bars
                ax.errorbar(
                    xs,
                    ys,
                    yerr=[c.distance_std or 0 for c in ok],
                    fmt="none",
                    ecolor=h.get_color(),
                    capsize=3,
                    lw=0.8,
                )
            refused = [c.step_s for c in cells if c.pattern == p and c.refused]
            if refused:  # where the table breaks a coil limit: no run, a board refuses it
                ax.plot(refused, [0] * len(refused), "x", color=h.get_color(), ms=8)
    if any(c.refused for c in cells):
        ax.plot([], [], "x", color="0.3", label="refused (breaks a limit)")
    ax.set_xlabel("step interval [s]")
    ax.set_ylabel(f"distance in {duration:g} s [mm]")
    ax.set_title("crawl distance by pattern and step interval (twin)", fontsize=10)
    ax.grid(color="0.9")
    ax.legend()
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def timed(fn, *a, **kw):
    t0 = time.monotonic()
    r = fn(*a, **kw)
    return r, time.monotonic() - t0
