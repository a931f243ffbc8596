"""`smadrive show FILE`: a table or a compiled source as canonical text and a readable summary."""

from __future__ import annotations

import click

from smadrive.commands.common import Failure, load_any, parse_step
from smadrive.table import Table, canonical_text
from smadrive.units import format_seconds


@click.command("show")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--canonical", is_flag=True, help="print only the canonical text (spec section 7)")
@click.option(
    "--pattern",
    "patterns",
    multiple=True,
    metavar="NAME",
    help="sources: include only this pattern (repeatable)",
)
@click.option("--step", "step", metavar="TIME", help="sources: step of shift patterns")
def command(file: str, canonical: bool, patterns: tuple[str, ...], step: str | None) -> None:
    """Show FILE (a table .bin, or a pattern source compiled on the fly)."""
    loaded = load_any(file, list(patterns), parse_step(step))
    click.echo(canonical_text(loaded.table), nl=False)
    if not canonical:
        click.echo()
        click.echo(summary(loaded.table), nl=False)
    if loaded.run_error is not None:
        raise Failure(f"{file}: a board would refuse this table: {loaded.run_error.message()}")


def summary(t: Table) -> str:
    """A human reading of a table: times in s, duties in %, coils by name."""
    tick = t.tick_us * 1e-6
    P = t.pwm_period_ticks

    def s(ticks: int) -> str:
        return format_seconds(ticks * tick)

    out = [
        f"# table crc 0x{t.crc:08X}, {t.length} bytes; tick {format_seconds(tick)}, "
        f"PWM period {s(P)}; {t.channel_count} channels, at most {t.max_channels_on} on",
    ]
    for i, ct in enumerate(t.coil_types):
        full_k = ct.heat_gain_mk * 65536 / ct.heat_cool_q16 / 1000
        out.append(
            f"# type {i} {ct.name}: max duty {ct.max_duty_pm / 10:g} %, max on {s(ct.max_on_ticks)}"
            f", cooldown {s(ct.cooldown_base_ticks)} + {ct.cooldown_pm / 1000:g} x on-time, "
            f"budget {s(ct.budget_burst_ticks)} burst / {ct.budget_sustain_pm / 10:g} % sustained"
            f", heat {full_k:.1f} K at full duty, limit {ct.heat_limit_mk / 1000:g} K "
            f"(resume {ct.heat_resume_mk / 1000:g} K)"
        )
    out.append(
        "# channels: "
        + ", ".join(
            f"{c}={name} ({t.coil_types[ti].name})" for c, (name, ti) in enumerate(t.channels)
        )
    )
    for p, pat in enumerate(t.patterns):
        steps = t.pattern_steps(p)
        total = sum(d for d, _ in steps)
        rep = "forever" if pat.repeat == 0 else f"{pat.repeat} x"
        out.append(
            f"# pattern {p} {pat.name}: {len(steps)} steps, {s(total)} per repetition, "
            f"repeat {rep}, then all off"
        )
        for i, (duration, duties) in enumerate(steps):
            on = ", ".join(f"{t.channels[c][0]} {d / 10:g} %" for c, d in enumerate(duties) if d)
            out.append(f"#   step {i} ({pat.first_step + i}): {s(duration):>8}  {on or 'all off'}")
    return "\n".join(out) + "\n"
