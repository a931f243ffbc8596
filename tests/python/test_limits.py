"""Tests of smadrive.limits: the spec 4.2 state machine, each limit, and the fast run check."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smadrive.limits import (
    COOL,
    SAT,
    ChannelState,
    advance_channel,
    check_channel,
    check_period,
    rest_state,
    run_check,
    run_check_reference,
)
from smadrive.table import ErrorCode, TableError, decode, encode

from smadrive_testing import coil_type, table_of

E = ErrorCode


def check_both(table, cap=1 << 22):
    """Run the fast and the reference check; they must agree; return (code, location)."""

    def one(fn):
        try:
            r = fn(table, 0, cap)
        except TableError as e:
            return e.code, e.location
        if r is None:
            return None
        if isinstance(r, TableError):
            return r.code, r.location
        err = r.error()
        return err.code, err.location

    fast = one(run_check)
    ref = one(run_check_reference)
    assert fast == ref
    return fast


def test_rest_state_has_full_budget_and_nothing_pending():
    ct = coil_type(budget_burst_ticks=1234)
    st_ = rest_state(ct)
    assert st_.key() == (0, COOL, 0, 1234 * 1000, 0)


def test_off_period_after_on_run_sets_cooldown_from_base_and_ratio():
    ct = coil_type(cooldown_base_ticks=50, cooldown_pm=1500)
    s = rest_state(ct)
    for _ in range(3):
        advance_channel(s, ct, 100, 1000)
    assert s.on_run == 300
    advance_channel(s, ct, 100, 0)
    assert s.on_run == 0
    assert s.need_cool == 50 + 450
    assert s.off_run == 100
    for _ in range(4):
        advance_channel(s, ct, 100, 0)
    assert s.off_run == COOL and s.need_cool == 0  # 500 >= 500: cooled


def test_on_run_and_need_cool_saturate_below_cool():
    ct = coil_type(cooldown_base_ticks=0xFFFFFFFF, cooldown_pm=65535)
    s = ChannelState(on_run=SAT - 10, level=ct.budget_burst_ticks * 1000)
    advance_channel(s, ct, 100, 1000)
    assert s.on_run == SAT
    advance_channel(s, ct, 100, 0)
    assert s.need_cool == SAT
    assert s.off_run == 100


def test_checks_come_in_spec_order():
    ct = coil_type(max_duty_pm=500, max_on_ticks=50, budget_burst_ticks=1, heat_limit_mk=1)
    s = ChannelState(on_run=0, off_run=0, need_cool=10, level=0)
    assert check_channel(s, ct, 100, 600) == E.E_DUTY
    assert check_channel(s, ct, 100, 400) == E.E_COOLDOWN
    s.need_cool = 0
    assert check_channel(s, ct, 100, 400) == E.E_ON_TIME
    ct.max_on_ticks = 1000
    assert check_channel(s, ct, 100, 400) == E.E_BUDGET
    ct.budget_burst_ticks = 1000
    s.level = 10**6
    assert check_channel(s, ct, 100, 400) == E.E_THERMAL
    ct.heat_limit_mk = 10**9
    assert check_channel(s, ct, 100, 400) is None


def test_channels_on_is_checked_after_every_channel():
    t = table_of([(1, [1000, 1000, 1000])], max_on=2)
    states = [rest_state(t.channel_type(c)) for c in range(3)]
    assert check_period(states, t, [1000, 1000, 1000]) == (E.E_CHANNELS_ON, -1)
    states[2].need_cool, states[2].off_run = 5, 0
    assert check_period(states, t, [1000, 1000, 1000]) == (E.E_COOLDOWN, 2)


# --- each limit, broken on purpose --------------------------------------------------------


def test_cooldown_is_enforced_and_met_exactly_passes():
    ct = coil_type(cooldown_base_ticks=100, cooldown_pm=1000)  # 1 period + on-time
    # on 2 periods -> needs 300 ticks = 3 periods off
    ok = table_of([(2, [1000]), (3, [0])], types=[ct])
    assert check_both(ok) is None
    bad = table_of([(2, [1000]), (2, [0])], types=[ct])
    assert check_both(bad) == (E.E_COOLDOWN, (-1, 0, 0, 0, 4))


def test_on_time_is_enforced_across_the_wrap():
    ct = coil_type(max_on_ticks=500)
    ok = table_of([(3, [1000]), (5, [0]), (2, [1000])], types=[ct])
    assert check_both(ok) is None
    bad = table_of([(3, [1000]), (5, [0]), (3, [1000])], types=[ct])
    # on at periods 8,9,10 and again 11,12,...: the 6th on-period (period 13) breaks 500 ticks
    assert check_both(bad) == (E.E_ON_TIME, (-1, 0, 0, 0, 13))


def test_budget_limits_the_long_run_duty():
    ct = coil_type(budget_burst_ticks=300, budget_sustain_pm=500)
    # 50 % duty exactly sustains; 2 on / 1 off (67 %) eventually empties the bucket
    assert check_both(table_of([(1, [1000]), (1, [0])], types=[ct])) is None
    code, loc = check_both(table_of([(2, [1000]), (1, [0])], types=[ct]))
    assert code == E.E_BUDGET and loc[4] > 3


def test_budget_counts_pwm_duty_not_on_time():
    ct = coil_type(budget_burst_ticks=100, budget_sustain_pm=500)
    # 50 % PWM duty forever is exactly sustained; 60 % is not
    assert check_both(table_of([(1, [500])], types=[ct]), cap=10_000) == (
        E.E_NOT_STEADY,
        (-1, 0, 0, -1, 10_000),
    )  # on_run grows forever at any duty > 0: no steady state (but no budget breach)
    code, _ = check_both(table_of([(1, [600])], types=[ct]), cap=10_000)
    assert code == E.E_BUDGET


def test_thermal_limit_reached_only_after_many_cycles():
    # 10 K per on-period, cooling 1/16 per period: 160 K steady at full duty; 2 on / 2 off
    # peaks at 19 K in the first cycle and at about 85 K once periodic
    ct = coil_type(heat_gain_mk=10_000, heat_cool_q16=4096, heat_limit_mk=60_000)
    first = table_of([(2, [1000]), (2, [0])], types=[ct])
    code, loc = check_both(first)
    assert code == E.E_THERMAL and loc[4] > 4  # not in the first cycle
    ct.heat_limit_mk = 90_000
    assert check_both(first) is None


def test_a_coil_held_on_forever_is_refused():
    ct = coil_type(max_on_ticks=10**6)
    code, _ = check_both(table_of([(100, [1000])], types=[ct]))
    assert code == E.E_ON_TIME


def test_not_steady_respects_the_cap_exactly():
    # repetition of 5 periods; the snapshots repeat at 2 repetitions = period 10
    ct = coil_type(heat_cool_q16=65535)
    t = table_of([(3, [1000]), (2, [0])], types=[ct])
    assert check_both(t, cap=10) is None
    assert check_both(t, cap=9) == (E.E_NOT_STEADY, (-1, 0, 1, -1, 9))


def test_repeat_n_snapshots_only_at_back_to_back_starts():
    ct = coil_type(cooldown_base_ticks=300)
    # within a run of 3 repetitions the coil rests 3 periods each time: fine
    t = table_of([(1, [1000]), (3, [0])], types=[ct], repeat=3)
    assert check_both(t) is None


def test_second_pattern_breach_reports_its_index():
    t = table_of([(1, [1000]), (1, [0])], types=[coil_type(max_on_ticks=100)])
    from smadrive.limits import run_check_table
    from smadrive.table import Pattern

    t.steps.append((300, [1000]))
    t.patterns.append(Pattern("q", 2, 1, 0, 0))
    with pytest.raises(TableError) as ei:
        run_check_table(t)
    assert (ei.value.code, ei.value.pattern, ei.value.step) == (E.E_ON_TIME, 1, 0)


# --- the fast check equals the reference on random tables ----------------------------------


@st.composite
def random_tables(draw):
    nch = draw(st.integers(1, 3))
    pwm = draw(st.sampled_from([1, 3, 10, 100]))
    types = []
    for _ in range(draw(st.integers(1, 2))):
        limit = draw(st.integers(1, 200_000))
        types.append(
            coil_type(
                max_duty_pm=1000,
                cooldown_pm=draw(st.integers(0, 3000)),
                max_on_ticks=draw(st.integers(1, 40)) * pwm + draw(st.integers(0, pwm)),
                cooldown_base_ticks=draw(st.integers(0, 10 * pwm)),
                budget_burst_ticks=draw(st.integers(pwm, 30 * pwm)),
                budget_sustain_pm=draw(st.integers(1, 1000)),
                heat_cool_q16=draw(st.one_of(st.integers(1, 300), st.integers(2000, 65535))),
                heat_gain_mk=draw(st.integers(0, 50_000)),
                heat_limit_mk=limit,
                heat_resume_mk=limit - 1,
            )
        )
    chan_types = [draw(st.integers(0, len(types) - 1)) for _ in range(nch)]
    duty = st.sampled_from([0, 0, 1000, 500, 999]) if pwm >= 10 else st.sampled_from([0, 1000])
    steps = [
        (draw(st.integers(1, 6)), [draw(duty) for _ in range(nch)])
        for _ in range(draw(st.integers(1, 4)))
    ]
    t = table_of(steps, types=types, chan_types=chan_types, repeat=draw(st.integers(0, 3)), pwm=pwm)
    return decode(encode(t))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_tables(), st.sampled_from([50, 200, 3000]))
def test_fast_run_check_equals_reference(table, cap):
    check_both(table, cap)


def test_saturation_near_32_bits_matches_the_reference():
    # P = 65535 ticks: 65 536 on-periods are 2^32 - 2^16 ticks, so need_cool (base near 2^32)
    # saturates at 0xFFFFFFFE; one period more and on_run saturates, and SAT + P > max_on.
    P = 65535
    kw = dict(max_on_ticks=0xFFFFFFFF, cooldown_pm=1000, heat_gain_mk=0, heat_cool_q16=65535)
    ct = coil_type(cooldown_base_ticks=0xFFFFFF00, **kw)
    t = decode(encode(table_of([(32_768, [1000]), (32_768, [1000]), (3, [0])], types=[ct], pwm=P)))
    assert check_both(t, cap=140_000) == (E.E_COOLDOWN, (-1, 0, 0, 0, 65_539))
    t = decode(encode(table_of([(30_000, [1000])] * 3 + [(3, [0])], types=[ct], pwm=P)))
    assert check_both(t, cap=140_000) == (E.E_ON_TIME, (-1, 0, 2, 0, 65_537))
    ct = coil_type(**{**kw, "max_on_ticks": 0xFFFFFFFF - 10})
    t = decode(encode(table_of([(30_000, [1000])] * 3 + [(3, [0])], types=[ct], pwm=P)))
    assert check_both(t, cap=140_000) == (E.E_ON_TIME, (-1, 0, 2, 0, 65_536))


@settings(max_examples=400, deadline=None)
@given(
    st.integers(0, 200_000),
    st.integers(1, 65535),
    st.integers(0, 20_000),
    st.integers(0, 400),
    st.integers(0, 10**9),
)
def test_heat_iterate_equals_period_by_period(h0, q, g, n, limit):
    from smadrive.limits import heat_iterate

    limit = max(limit, h0)
    h, breach = h0, -1
    for j in range(n):
        h = h - ((h * q) >> 16) + g
        if h > limit:
            breach = j
            break
    assert heat_iterate(h0, q, g, limit, n) == ((-1, breach) if breach >= 0 else (h, -1))
