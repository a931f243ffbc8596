"""The trace checker itself (no board): traces that break each limit must fail, the same
traces within the limit must pass, and the reference schedule never fails it."""

from __future__ import annotations

import check_trace as ct
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import CoilType, build_table

P = 100
N = 4


def table(coil: CoilType | None = None, max_on: int | None = None) -> ct.Table:
    """Only the limits matter to the checker; the steps are a placeholder."""
    return ct.parse(build_table(N, P, [(P, [0] * N)], coil=coil, max_on=max_on))


def pulses(spec: list[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
    """Edges of (period, channel, on-ticks) pulses starting at their period's boundary."""
    out = []
    for k, c, hi in spec:
        b = 1 + k * P
        out += [(b, c, 1), (b + hi, c, 0)]
    return sorted(out)


def limits(t, edges, end=1 + 60 * P) -> list[str]:
    return [v.limit for v in ct.check_limits(t, edges, 1, end)]


CASES = {
    # limit: (table, breaking pulses, the same within the limit)
    "duty": (
        table(CoilType(max_duty=500)),
        [(0, 1, 60)],
        [(0, 1, 50)],
    ),
    "on-time": (
        table(CoilType(max_on=300)),
        [(k, 2, 10) for k in range(4)],
        [(k, 2, 10) for k in range(3)] + [(4, 2, 10)],
    ),
    "cooldown": (
        table(CoilType(cool_base=500)),
        [(0, 0, 50), (3, 0, 50)],
        [(0, 0, 50), (6, 0, 50)],
    ),
    "budget": (
        table(CoilType(burst=150, sustain=100)),
        [(0, 3, 100), (1, 3, 100)],
        [(0, 3, 100), (1, 3, 60)],
    ),
    "thermal": (
        table(CoilType(gain=1000, limit=500, cool_q16=6554)),
        [(0, 1, 60)],
        [(0, 1, 50)],
    ),
    "channels-on": (
        table(max_on=2),
        [(0, 0, 10), (0, 1, 20), (0, 2, 30)],
        [(0, 0, 10), (0, 1, 20), (1, 2, 30)],
    ),
}


@pytest.mark.parametrize("limit", list(CASES))
def test_a_trace_breaking_a_limit_fails_and_the_same_within_it_passes(limit):
    t, bad, good = CASES[limit]
    found = ct.check_limits(t, pulses(bad), 1, 1 + 60 * P)
    assert [v.limit for v in found] == [limit], [str(v) for v in found]
    assert limits(t, pulses(good)) == []


def test_an_on_time_breach_is_located_at_its_period_and_channel():
    t, bad, _ = CASES["on-time"]
    (v,) = ct.check_limits(t, pulses(bad), 1, 1 + 60 * P)
    assert (v.tick, v.channel) == (1 + 3 * P, 2) and "400 ticks" in v.detail


def test_a_rise_inside_a_period_is_off_the_pwm_grid():
    t = table()
    assert limits(t, [(51, 0, 1), (80, 0, 0)]) == ["grid"]
    assert limits(t, [(1, 0, 1), (20, 0, 0), (40, 0, 1), (60, 0, 0)]) == ["grid"]
    assert limits(t, [(1, 0, 1), (1, 0, 1)]) == ["edge"]


def test_a_coil_held_high_across_periods_counts_every_tick():
    """No edge at the boundary between two full periods: still on in both."""
    t = table(CoilType(max_on=150))
    assert limits(t, [(1, 0, 1), (201, 0, 0)]) == ["on-time"]
    assert limits(t, [(1, 0, 1), (101, 0, 0)]) == []


def test_a_zero_width_pulse_at_a_boundary_is_no_on_time():
    """A fault in the tick of a boundary: the rise and the fall in the same tick."""
    t = table(CoilType(cool_base=10_000))
    edges = [(1, 0, 1), (50, 0, 0), (201, 0, 1), (201, 0, 0)]
    assert limits(t, edges) == []


def test_the_guarded_reference_of_back_to_back_patterns_passes_and_unguarded_fails():
    coil = CoilType(cool_base=1000)
    z, on = [0] * N, [1000] + [0] * (N - 1)
    data = build_table(N, P, [(10 * P, z), (2 * P, on), (15 * P, on), (15 * P, z)],
                       [("A", 0, 2, 1), ("B", 2, 2, 1)], coil=coil)  # fmt: skip
    guarded = ct.reference(data, [(1, "run", 0), (1 + 13 * P, "run", 1)], 1 + 45 * P)
    assert any(h[2] == ct.E_COOLDOWN for h in guarded.holds)
    assert ct.check_limits(data, guarded.edges, 1, 1 + 45 * P) == []
    a = ct.reference(data, [(1, "run", 0)], 1 + 13 * P).edges
    b = ct.reference(data, [(1 + 13 * P, "run", 1)], 1 + 45 * P).edges  # B from rest
    bad = ct.check_limits(data, a + b, 1, 1 + 45 * P)
    assert bad and bad[0].limit == "cooldown" and bad[0].channel == 0


duty = st.sampled_from([0, 0, 0, 5, 100, 333, 500, 999, 1000])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    steps=st.lists(
        st.tuples(st.integers(1, 4), st.lists(duty, min_size=N, max_size=N)),
        min_size=1,
        max_size=5,
    ),
    cool_base=st.sampled_from([0, 150, 400]),
    burst=st.sampled_from([100, 250, 4_000_000]),
    sustain=st.sampled_from([200, 600, 1000]),
    gain=st.sampled_from([0, 300, 800]),
    max_on=st.integers(1, N),
    second=st.integers(0, 6),
)
def test_the_reference_schedule_never_breaks_a_limit(
    steps, cool_base, burst, sustain, gain, max_on, second
):
    """Whatever two runs of a table propose, the guarded reference stays within every
    limit the checker knows (the holds and faults are the guard's doing)."""
    steps = [(k * P, d) for k, d in steps] + [(P, [0] * N)]
    coil = CoilType(
        cool_base=cool_base, burst=burst, sustain=sustain, gain=gain,
        limit=1000, resume=500, cool_q16=6554, max_on=600,
    )  # fmt: skip
    data = build_table(N, P, steps, coil=coil, max_on=max_on)
    plan = [(1, "run", 0), (1 + second * P, "run", 0)] if second else [(1, "run", 0)]
    out = ct.reference(data, plan, 1 + 40 * P)
    assert ct.check_limits(data, out.edges, 1, 1 + 40 * P) == []
