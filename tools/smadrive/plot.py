"""Timing diagrams of patterns (coil on/off against time, like the paper's Figs. 3, 8, 19).

    from smadrive.plot import timing_diagram
    timing_diagram(table, "BF", "out/bf-timing.png", repetitions=2)

One row per channel (named by its coil), a bar where the coil is on, shaded by its PWM duty,
step boundaries as thin lines; optionally the edges recorded from a board (smadrive record)
drawn over it, so schedule and board can be compared by eye. Matplotlib with the Agg backend
(no display needed); the file type follows the extension (.png, .svg, .pdf).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from smadrive.table import Table  # noqa: E402


def schedule(table: Table, pattern: int, repetitions: int) -> list[tuple[float, float, list[int]]]:
    """(start s, duration s, duties) of every step of `repetitions` runs through the pattern."""
    tick = table.tick_us * 1e-6
    out = []
    t = 0.0
    for _ in range(repetitions):
        for dur, duties in table.pattern_steps(pattern):
            out.append((t, dur * tick, list(duties)))
            t += dur * tick
    return out


def _pattern_index(table: Table, pattern: str | int) -> int:
    if isinstance(pattern, int):
        if not 0 <= pattern < len(table.patterns):
            raise KeyError(f"pattern index {pattern} (the table has {len(table.patterns)})")
        return pattern
    try:
        return table.pattern_index(pattern)
    except KeyError:
        names = ", ".join(p.name for p in table.patterns)
        raise KeyError(f"no pattern {pattern!r} (the table has {names})") from None


def recorded_levels(events: list[dict], channels: int) -> list[list[tuple[float, float]]]:
    """On-intervals (start s, end s) per channel from recorded edge events, relative to the
    first run start (or the first event)."""
    if not events:
        return [[] for _ in range(channels)]
    t0 = next((e["t_s"] for e in events if e["kind"] == "run" and e["a"] == 1), events[0]["t_s"])
    end = events[-1]["t_s"] - t0
    on: list[float | None] = [None] * channels
    out: list[list[tuple[float, float]]] = [[] for _ in range(channels)]
    for e in events:
        if e["kind"] != "edge" or not 0 <= e["channel"] < channels:
            continue
        c, t = e["channel"], e["t_s"] - t0
        if e["a"] and on[c] is None:
            on[c] = t
        elif not e["a"] and on[c] is not None:
            out[c].append((on[c], t))
            on[c] = None
    for c in range(channels):
        if on[c] is not None:
            out[c].append((on[c], end))
    return out


def timing_diagram(
    table: Table,
    pattern: str | int,
    out: str | Path,
    *,
    repetitions: int | None = None,
    duration: float | None = None,
    recorded: list[dict] | None = None,
    title: str | None = None,
    channels: list[int] | None = None,
) -> Path:
    """Draw the timing diagram of one pattern to `out`; returns the path written.

    `repetitions` (default: the pattern's own count, or 2 for a pattern that repeats until
    stopped) or `duration` (seconds, rounded up to whole repetitions) set the time span.
    """
    p = _pattern_index(table, pattern)
    pat = table.patterns[p]
    tick = table.tick_us * 1e-6
    cycle = sum(d for d, _ in table.pattern_steps(p)) * tick
    if duration is not None:
        repetitions = max(1, int(-(-duration // cycle)))
    if repetitions is None:
        repetitions = pat.repeat if pat.repeat else 2
    steps = schedule(table, p, repetitions)
    if channels is None:
        channels = list(range(table.channel_count))
    names = [table.channels[c][0] for c in channels]
    span = steps[-1][0] + steps[-1][1] if steps else 0.0
    if duration is not None:
        span = min(span, duration)
    fig_h = 0.9 + 0.32 * max(1, len(channels))
    fig, ax = plt.subplots(figsize=(9, fig_h), dpi=120)
    color = "#c0392b"
    for row, c in enumerate(channels):
        y = len(channels) - 1 - row
        for start, dur, duties in steps:
            if start >= span:
                break
            d = duties[c]
            if d:
                ax.broken_barh(
                    [(start, min(dur, span - start))],
                    (y - 0.35, 0.7),
                    facecolor=color,
                    alpha=0.35 + 0.65 * d / 1000,
                    edgecolor="none",
                )
    for start, _, _ in steps:
        if 0 < start < span:
            ax.axvline(start, color="0.85", lw=0.6, zorder=0)
    handles = [Patch(facecolor=color, label="on (shade = PWM duty)")]
    if recorded is not None:
        levels = recorded_levels(recorded, table.channel_count)
        for row, c in enumerate(channels):
            y = len(channels) - 1 - row
            for a, b in levels[c]:
                if a < span:
                    ax.plot([a, min(b, span)], [y, y], color="k", lw=2.0, solid_capstyle="butt")
        handles.append(plt.Line2D([], [], color="k", lw=2, label="recorded on the board"))
    ax.set_yticks(range(len(channels)))
    ax.set_yticklabels(list(reversed(names)))
    ax.set_ylim(-0.6, len(channels) - 0.4)
    ax.set_xlim(0, span if span > 0 else 1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("coil")
    rep = "until stopped" if pat.repeat == 0 else f"{pat.repeat} x"
    ax.set_title(
        title
        or f"{pat.name}: {len(table.pattern_steps(p))} steps, {cycle:g} s per cycle, "
        f"repeat {rep} (table crc 0x{table.crc:08X})",
        fontsize=10,
        loc="left",
        pad=18,
    )
    # Above the axes, not inside: inside it would hide the bars of the top rows.
    ax.legend(
        handles=handles,
        loc="lower right",
        bbox_to_anchor=(1.0, 1.0),
        ncol=len(handles),
        fontsize=8,
        frameon=False,
    )
    ax.set_axisbelow(True)
    ax.grid(axis="x", color="0.92", lw=0.5)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
