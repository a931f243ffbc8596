"""Every coil limit: a table that breaks it is refused at upload (code and location), the
run-time guard holds a coil that two patterns run back to back would overdrive, and faults
one that a pattern replacement keeps on too long."""

from __future__ import annotations

import time

import check_trace as ct
import pytest
import support as su
from smadrive import protocol as pr
from smadrive import table as tt
from support import CoilType, build_table

P = 100  # PWM period of every table here (ticks)


def _z(n):
    return [0] * n


def _one(n, c=0, d=1000):
    duty = [0] * n
    duty[c] = d
    return duty


def _breaking(limit: str, n: int) -> tuple[bytes, int, tuple]:
    """A table that breaks one limit; its error code and (pattern, step, channel, period)
    as stated by pattern-table.md (None where the board reports an offset instead)."""
    if limit == "duty":  # step 1 channel 3 at 600 per mille, the coil allows 500
        steps = [(P, _one(n, 2, 400)), (P, _one(n, 3, 600))]
        return build_table(n, P, steps, coil=CoilType(max_duty=500)), 19, (-1, 1, 3, -1)
    if limit == "duty-too-small":  # 5 per mille of 100 ticks is 0 ticks
        steps = [(P, _one(n, 4, 5))]
        return build_table(n, P, steps), 20, (-1, 0, 4, -1)
    if limit == "channels-on":  # three coils on, the supply allows two
        steps = [(P, _one(n, 0)), (P, [1000, 1000, 1000] + _z(n - 3))]
        return build_table(n, P, steps, max_on=2), 21, (-1, 1, -1, -1)
    if limit == "cooldown":  # on 1 period, cooldown 500 ticks, but only 2 periods off
        coil = CoilType(cool_base=500)
        steps = [(P, _one(n, 1)), (2 * P, _z(n))]
        return build_table(n, P, steps, coil=coil), 22, (0, 0, 1, 3)
    if limit == "on-time":  # on for 4 periods, at most 300 ticks in a row
        coil = CoilType(max_on=300)
        steps = [(4 * P, _one(n, 2)), (10 * P, _z(n))]
        return build_table(n, P, steps, coil=coil), 23, (0, 0, 2, 3)
    if (
        limit == "budget"
    ):  # 150 ticks of burst, 10 % sustained: the 2nd full period fails
        coil = CoilType(burst=150, sustain=100)
        steps = [(2 * P, _one(n, 5)), (50 * P, _z(n))]
        return build_table(n, P, steps, coil=coil), 24, (0, 0, 5, 1)
    if limit == "thermal":  # 1 K per full period, limit 0.5 K: the first period fails
        coil = CoilType(gain=1000, limit=500, cool_q16=6554)
        steps = [(P, _z(n)), (P, _one(n, 6))]
        return build_table(n, P, steps, coil=coil), 25, (0, 1, 6, 1)
    if limit == "not-steady":  # on in every period: its on-run never repeats (4.3)
        return build_table(n, P, [(P, _one(n, 0, 500))]), 27, (0, 0, -1, 4194304)
    if limit == "coil-limit":  # max_duty 0 is not a coil limit
        return build_table(n, P, [(P, _z(n))], coil=CoilType(max_duty=0)), 14, None
    if limit == "tick":  # a 50 us tick: valid table, but the board runs at 100 us only
        steps = [(P, _one(n, 0, 500)), (P, _z(n))]
        return build_table(n, P, steps, tick_us=50), 7, None
    raise ValueError(limit)


LIMITS = [
    "duty",
    "duty-too-small",
    "channels-on",
    "cooldown",
    "on-time",
    "budget",
    "thermal",
    "coil-limit",
    "tick",
    "not-steady",
]


@pytest.mark.parametrize("limit", LIMITS)
def test_a_table_breaking_a_limit_is_refused_with_its_code_and_location(target, limit):
    n = target.channels
    if limit == "not-steady" and target.kind not in ("posix", "twin"):
        # 2^22 periods of run check: 0.5 s on the host, 52 s on the M4 under QEMU (beyond the
        # host's 10 s UPLOAD_END timeout; docs/firmware.md known limits)
        pytest.skip(
            f"{target.data.name}: the full 2^22-period run check is too slow here"
        )
    old = su.walk_table(n, salt=9)
    link = target.link()
    link.upload(old)
    table, code, where = _breaking(limit, n)
    err = su.refused(link, table)
    assert err.status == code, f"{limit}: board said {err.name}"
    assert len(err.detail) == 5
    if where is not None:
        assert err.detail[1:] == where, f"{limit}: board located it at {err.detail}"
    if code == 27:
        pass  # the tools' Python run check needs ~12 s for 2^22 periods: location as stated
    elif (
        code != 7
    ):  # the tick is the board's business; the rest is the table contract's
        with pytest.raises(tt.TableError) as py:
            tt.validate(table)
            from smadrive.limits import run_check_table

            run_check_table(tt.decode(table))
        assert int(py.value.code) == code
        assert err.detail == py.value.location, (
            "board and tools disagree on the location"
        )
    else:
        assert err.detail[0] == 12  # the tick_us field
    # Refused: the old table is still the active one and still runs.
    info = link.identify()
    assert info["crc"] == su.crc_of(old) and info["slots"][info["active_slot"]]["valid"]
    link.run("loop")
    assert link.status()["state"] == "running"
    link.stop()


# ---- the guard at run time: two patterns back to back (pattern-table.md 4.3, 4.4) ----


def back_to_back(n: int, limit: str) -> bytes:
    """Patterns A then B, each within every limit on its own (the validator accepts both,
    run on their own and back to back with themselves), which together break `limit` on
    channel 0: A ends with the coil on, B starts with it on."""
    z, on = _z(n), _one(n)
    if limit == "cooldown":  # 1000 ticks of cooldown after any on-run
        coil = CoilType(cool_base=1000)
        steps = [(10 * P, z), (2 * P, on), (15 * P, on), (15 * P, z)]
    elif limit == "budget":  # 500 ticks of burst, 50 % sustained
        coil = CoilType(burst=500, sustain=500)
        steps = [(10 * P, z), (5 * P, on), (8 * P, on), (20 * P, z)]
    else:  # thermal: 10 K per full period, a = 0.1, limit 60 K, resume 30 K
        coil = CoilType(cool_q16=6554, gain=10000, limit=60000, resume=30000)
        steps = [(20 * P, z), (6 * P, on), (6 * P, on), (20 * P, z)]
    return build_table(n, P, steps, [("A", 0, 2, 1), ("B", 2, 2, 1)], coil=coil)


HOLD = {"cooldown": 22, "budget": 24, "thermal": 25}


@pytest.mark.parametrize("limit", list(HOLD))
def test_the_guard_holds_a_coil_that_back_to_back_patterns_would_overdrive(
    target, limit
):
    n = target.channels
    table = back_to_back(n, limit)
    link = target.link()
    link.upload(table)  # accepted: each pattern is within the limits on its own
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run("A")
    su.wait_for(link, su.ends(1))
    link.run("B")  # at once: coil 0 has just been on
    evs = su.wait_for(link, su.ends(2))
    want = su.reference_of(table, evs)
    holds = [h for h in want.holds if h[2] == HOLD[limit] and h[3] == 1]
    assert holds and holds[0][1] == 0, (
        "the reference predicts no hold: the test is moot"
    )
    got_holds = [(e.tick, e.channel, e.a, e.b) for e in evs if e.kind == pr.EV_HOLD]
    assert got_holds == want.holds
    tol = target.data.timing_tolerance_ticks
    su.assert_same_edges(su.edges(evs), want.edges, tol)
    # Coil 0 stays low through the first hold period: no rise at its boundary.
    assert not [
        e for e in su.edges(evs) if e[1] == 0 and e[2] == 1 and e[0] == holds[0][0]
    ]
    start = su.run_started(evs)[0].tick
    assert ct.check_limits(table, su.edges(evs), start, want.run_ends[-1][0]) == []
    assert not su.kind(evs, pr.EV_FAULT) and su.dense(evs)


def test_without_the_guard_the_same_edges_would_break_the_limit():
    """The trace checker sees the breach the guard prevented: B's schedule unguarded."""
    table = back_to_back(9, "cooldown")
    t = ct.parse(table)
    a = ct.reference(table, [(1, "run", 0)], 1 + 13 * P).edges
    unguarded = a + [
        e for e in ct.reference(table, [(1 + 13 * P, "run", 1)], 1 + 43 * P).edges
    ]
    bad = ct.check_limits(t, unguarded, 1, 1 + 43 * P)
    assert bad and bad[0].limit == "cooldown" and bad[0].channel == 0


def test_a_coil_kept_on_across_a_pattern_replacement_faults_on_time(target):
    """RUN B while A holds coil 0 on: B replaces A at a boundary with no off period between,
    so coil 0's on-run continues past max_on: the guard faults E_ON_TIME (pattern-table.md
    4.4), every channel off. Each pattern alone is accepted (its on-run ends in time)."""
    n, p, length = (
        target.channels,
        10,
        500,
    )  # 10-tick periods: 500 periods = 0.5 s board
    on, z = _one(n), _z(n)
    coil = CoilType(max_on=(length + 100) * p)
    table = build_table(
        n, p, [(length * p, on), (p, z)], [("A", 0, 2, 0), ("B", 0, 2, 0)], coil=coil
    )
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    for _attempt in range(5):
        link.events.clear()
        link.run("A")
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:  # until A's coil has been on > 150 periods
            st = link.status()
            if st["step"] == 0 and st["period"] % (length + 1) > 150:
                break
        link.run("B")

        # Until the fault, or until B has run to its end: the reference needs the whole
        # stretch (on a loaded host a fault may come after a status poll that looked done).
        # B repeats forever: when RUN B landed after A's on-run ended (a slow host) no fault
        # comes and B never goes idle, so its coil's first fall after B's start also ends the
        # wait (no fault can follow it: the retry below then tries again). A fall that is the
        # fault's own shutdown can arrive a telemetry frame before EV_FAULT (the edge is
        # pushed first): the board's state, read after the fall was seen, tells the two apart.
        def b_fell(evs):
            starts = su.run_started(evs)
            return (
                len(starts) > 1
                and any(
                    t > starts[-1].tick and c == 0 and v == 0
                    for t, c, v in su.edges(evs)
                )
                and link.status()["state"] != "fault"
            )

        evs = su.wait_for(
            link,
            lambda evs: (
                su.kind(evs, pr.EV_FAULT)
                or b_fell(evs)
                or len(su.run_started(evs)) > 1
                and link.status()["state"] == "idle"
            ),
        )
        want = su.reference_of(table, evs)
        if want.faults:
            break
        link.stop()
    else:
        raise AssertionError("5 replacements in a row missed A's on-time window")
    assert want.faults[0][1:] == (ct.E_ON_TIME, 0)
    fault = su.kind(evs, pr.EV_FAULT)
    assert fault and (fault[0].tick, fault[0].a, fault[0].channel) == (
        want.faults[0][0], ct.E_ON_TIME, 0)  # fmt: skip
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)
    st = link.status()
    assert st["state"] == "fault" and st["fault"] == "E_ON_TIME" and st["levels"] == 0


def test_a_stop_in_a_boundary_tick_counts_that_period_as_on(target):
    """Pins a spec gap (docs/hil.md): a STOP in the very tick of a period boundary cuts a
    period the guard has already charged as on, so a RUN right after continues the on-run
    without the cooldown the pins alone would need. With 1-tick periods every stop is in a
    boundary tick, so this is deterministic where the RUN is read before the next tick."""
    n = target.channels
    coil = CoilType(cool_base=50, max_on=2_000_000)
    table = build_table(n, 1, [(100_000, _one(n)), (60, _z(n))], coil=coil)
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run(0)
    su.wait_for(link, lambda evs: su.edges(evs))
    link.stop()
    link.run(0)  # at once: coil 0 had no 50 ticks off
    su.wait_for(link, lambda evs: len(su.run_started(evs)) == 2)
    link.stop()
    evs = su.wait_for(link, su.ends(2))
    stop = su.run_ended(evs)[0].tick
    restart = su.run_started(evs)[1].tick
    assert restart - stop < 50, (
        "the restart came after a full cooldown: the test is moot"
    )
    want = su.reference_of(table, evs)
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)
    end = max(e.tick for e in evs) + 1
    first = su.run_started(evs)[0].tick
    cuts = su.cut_ticks(evs)
    assert ct.check_limits(table, su.edges(evs), first, end, cuts=cuts) == []
    bare = ct.check_limits(table, su.edges(evs), first, end)  # the pins alone
    if [h for h in want.holds if h[2] == ct.E_COOLDOWN]:
        # the RUN was read after the next boundary: the guard saw the coil off and made
        # it cool down (QEMU's UART latency); nothing to see on the pins either
        assert bare == []
    else:
        # the RUN was read before the next boundary (posix, twin): the on-run continues
        assert restart == stop + 1 and [v.limit for v in bare] == ["cooldown"]
