"""Shared fixtures of the smadrive Python tests: paths and small table builders."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import settings

from smadrive.table import CoilType, Pattern, Table

# No example database: runs stay reproducible from the seed and leave no .hypothesis/ behind.
settings.register_profile("smadrive", database=None)
settings.load_profile("smadrive")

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


@pytest.fixture
def tmp_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path
