"""The trace checker itself (no board): traces that break each limit must fail, the same
traces within the limit must pass, the reference schedule never fails it, a guarded trace
made to break a limit always fails, and a stop in a boundary tick cuts only the channels
the board drove there."""

from __future__ import annotations

import check_trace as ct
import pytest
import support as su
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from smadrive import protocol as pr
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


def test_a_scheduled_fall_in_a_stops_boundary_tick_is_not_a_cut():
    """A STOP read in the tick of a boundary at which coil 0's on-time ended by the schedule:
    its fall in that tick is not a cut, so the period is off. Counting it as on (a bare cut
    tick) makes the on-run one period longer and the cooldown after it too, and the next
    pattern drives the coil exactly when the guard's cooldown is over: flagged wrongly.
    support.cut_pairs, from the schedule, says which falls were cuts."""
    coil = CoilType(cool_base=300, cooldown_pm=500)  # after 300 ticks on: 450 ticks off
    on, z = [1000] + [0] * (N - 1), [0] * N
    data = build_table(N, P, [(3 * P, on), (8 * P, z), (4 * P, z), (P, on), (4 * P, z)],
                       [("A", 0, 2, 0), ("B", 2, 3, 1)], coil=coil)  # fmt: skip
    stop = 1 + 3 * P
    plan = [(1, "run", 0), (stop, "stop", 0), (1 + 4 * P, "run", 1)]
    out = ct.reference(data, plan, 1 + 20 * P)
    assert (
        (stop, 0, 0) in out.edges and (1 + 8 * P, 0, 1) in out.edges and not out.holds
    )
    evs = [
        pr.Event(0, 1, pr.EV_RUN, 0, 1, 0),
        pr.Event(1, stop, pr.EV_RUN, 0, 0, 1),
        pr.Event(2, 1 + 4 * P, pr.EV_RUN, 1, 1, 0),
    ]
    pairs = su.cut_pairs(data, evs, 1)
    assert pairs == set()
    assert ct.check_limits(data, out.edges, 1, 1 + 20 * P, cuts=pairs) == []
    bare = ct.check_limits(data, out.edges, 1, 1 + 20 * P, cuts={stop})
    assert [(v.tick, v.limit) for v in bare] == [(1 + 8 * P, "cooldown")]


def test_a_stop_in_a_boundary_tick_cuts_the_channels_driven_there():
    """The same stop one period earlier: coil 0 was driven at that boundary (its step goes
    on), so the pair names it, and the guard's view (the period counted as on) passes."""
    coil = CoilType(cool_base=300, cooldown_pm=500)
    on = [1000] + [0] * (N - 1)
    data = build_table(N, P, [(3 * P, on), (8 * P, [0] * N)], coil=coil)
    stop = 1 + 2 * P
    evs = [pr.Event(0, 1, pr.EV_RUN, 0, 1, 0), pr.Event(1, stop, pr.EV_RUN, 0, 0, 1)]
    assert su.cut_pairs(data, evs, 1) == {(stop, 0)}
    held = [*evs[:1], pr.Event(2, stop, pr.EV_HOLD, 0, 22, 1), evs[1]]
    assert su.cut_pairs(data, held, 1) == set()  # a held coil was not driven
    # an e-stop there: the fault path reports the run's end before the FAULT event
    estop = [
        evs[0],
        pr.Event(1, stop, pr.EV_RUN, 0, 0, 2),
        pr.Event(2, stop, pr.EV_FAULT, 255, 96, 0),
    ]
    assert su.cut_pairs(data, estop, 1) == {(stop, 0)}
    guard = [
        evs[0],
        pr.Event(1, stop, pr.EV_RUN, 0, 0, 2),
        pr.Event(2, stop, pr.EV_FAULT, 0, 23, 0),
    ]
    assert su.cut_pairs(data, guard, 1) == set()  # a guard fault drives nothing there


low = st.sampled_from([0, 0, 100, 250, 400, 500])  # within the coil's max duty below


@settings(
    max_examples=80,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    steps=st.lists(
        st.tuples(st.integers(1, 4), st.lists(low, min_size=N, max_size=N)),
        min_size=1,
        max_size=5,
    ),
    max_on=st.integers(1, N - 1),
    how=st.sampled_from(["duty", "channels-on", "grid"]),
    pick=st.integers(0, 10_000),
)
def test_a_guarded_trace_made_to_break_a_limit_always_fails(steps, max_on, how, pick):
    """Take the guarded reference trace of a random table (which passes) and break one limit
    in it: a pulse longer than the coil's max duty, one channel more on than the supply
    allows, a rise moved off the PWM grid. The checker must report exactly that limit."""
    steps = [(k * P, d) for k, d in steps] + [(P, [0] * N)]
    data = build_table(N, P, steps, coil=CoilType(max_duty=500), max_on=max_on)
    end = 1 + 30 * P
    edges = ct.reference(data, [(1, "run", 0)], end).edges
    assert ct.check_limits(data, edges, 1, end) == []
    hi, _ = ct.on_ticks(edges, N, 1, P, end)
    if (
        how == "duty"
    ):  # lengthen a pulse that ends inside its period past 50 of 100 ticks
        pulses = [(e, f) for e in edges for f in edges
                  if e[2] == 1 and f[2] == 0 and f[1] == e[1] and e[0] < f[0] < e[0] + P]  # fmt: skip
        assume(pulses)
        rise, fall = pulses[pick % len(pulses)]
        bad = [x for x in edges if x != fall] + [(rise[0] + 60, fall[1], 0)]
    elif (
        how == "channels-on"
    ):  # 10-tick pulses on quiet channels: one more than allowed
        k = pick % 25
        b = 1 + k * P
        quiet = [c for c in range(N) if hi[k][c] == 0
                 and not any(x[1] == c and b - P <= x[0] <= b + P for x in edges)]  # fmt: skip
        need = max_on + 1 - sum(1 for v in hi[k] if v)
        assume(0 < need <= len(quiet))
        bad = list(edges)
        for c in quiet[:need]:
            bad += [(b, c, 1), (b + 10, c, 0)]
    else:  # a rise one tick after its boundary
        rises = [x for x in edges if x[2] == 1]
        assume(rises)
        r = rises[pick % len(rises)]
        fall = next(
            (x for x in edges if x[1] == r[1] and x[2] == 0 and x[0] > r[0]), None
        )
        assume(fall is not None and fall[0] > r[0] + 1)
        bad = [x for x in edges if x != r] + [(r[0] + 1, r[1], 1)]
    found = {v.limit for v in ct.check_limits(data, sorted(bad), 1, end)}
    assert how in found, f"{how} not found: {found}"
