"""Helpers of the smadrive Python tests: repo paths, small table builders, a sample source."""

from __future__ import annotations

from pathlib import Path

from smadrive.table import CoilType, Pattern, Table

ROOT = Path(__file__).resolve().parents[2]
PATTERNS = ROOT / "tools" / "patterns"
VECTORS = ROOT / "tests" / "vectors"
SHIPPED = sorted(PATTERNS.glob("*.toml"))


def coil_type(**kw) -> CoilType:
    """A permissive coil type (limits far away) with the given fields overridden."""
    base = dict(
        name="T",
        max_duty_pm=1000,
        cooldown_pm=0,
        max_on_ticks=10**9,
        cooldown_base_ticks=0,
        budget_burst_ticks=4_000_000,
        budget_sustain_pm=1000,
        heat_cool_q16=6554,
        heat_gain_mk=1000,
        heat_limit_mk=10**9,
        heat_resume_mk=0,
    )
    base.update(kw)
    return CoilType(**base)


def table_of(steps, *, types=None, chan_types=None, repeat=0, pwm=100, max_on=None) -> Table:
    """A one-pattern table: steps = [(periods, [duty per channel])]."""
    nch = len(steps[0][1])
    types = types or [coil_type()]
    chan_types = chan_types or [0] * nch
    return Table(
        tick_us=100,
        pwm_period_ticks=pwm,
        max_channels_on=max_on or nch,
        coil_types=types,
        channels=[(f"c{i}", chan_types[i]) for i in range(nch)],
        patterns=[Pattern("p", 0, len(steps), repeat, 0)],
        steps=[(n * pwm, list(d)) for n, d in steps],
    )


# A small valid source used across the tests (line numbers matter to some of them).
GOOD = """\
[robot]
name = "t"
channels = 3
tick = "100 us"
pwm_period = "10 ms"
max_channels_on = 2
ring = ["X", "Y", "Z"]

[coil_types.T1]
max_duty = "100 %"
max_on = "10 s"
cooldown = "0.5 s"
cooldown_ratio = 1.0
budget_burst = "20 s"
budget_sustain = "50 %"
power = "0.1 W"
r_thermal = "600 K/W"
tau = "1 s"
max_rise = "80 K"
resume_rise = "50 K"

[coils]
X = { channel = 0, type = "T1" }
Y = { channel = 1, type = "T1" }
Z = { channel = 2, type = "T1" }

[patterns.walk]
repeat = 2
steps = [
  { on = ["X"], duration = "1 s" },
  { on = ["Y", "Z"], duration = "500 ms", duty = { Z = "40 %" } },
  { on = [], duration = "3 s" },
]

[patterns.roll]
shift = { base = ["X"], step = "0.6 s", duty = "50 %" }
repeat = "forever"
"""
