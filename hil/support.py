"""Helpers shared by the hil tests: small tables, telemetry sorting, expected refusals."""

from __future__ import annotations

import copy
import struct

import check_trace as ct
from smadrive import protocol as pr
from smadrive.protocol import CoilType, build_table

__all__ = ["CoilType", "build_table", "crc_of", "walk_table"]


def crc_of(table: bytes) -> int:
    return struct.unpack("<I", table[-4:])[0]


def walk_table(channels: int, salt: int = 0, repeat: int = 2) -> bytes:
    """Staggered duties (distinct on-times, some channels off) over steps of 1, 2, 3 periods:
    pattern "walk" (finite) and "loop" (until stopped). Free coil limits."""
    steps = []
    for k in range(3):
        duty = [
            ((c * 53 + k * 131 + salt * 17) % 800) + 100 if (c + k + salt) % 2 else 0
            for c in range(channels)
        ]
        steps.append((100 * (k + 1), duty))
    return build_table(
        channels, 100, steps, [("walk", 0, 3, repeat), ("loop", 0, 3, 0)]
    )


def full_on_table(channels: int) -> bytes:
    """Every channel at duty 1000 (no edges inside a period) for 50 periods, then one
    period off: pattern 0, until stopped (a coil on in every period is never steady)."""
    return build_table(
        channels, 100, [(5000, [1000] * channels), (100, [0] * channels)]
    )


def edges(events) -> list[tuple[int, int, int]]:
    return [(e.tick, e.channel, e.a) for e in events if e.kind == pr.EV_EDGE]


def kind(events, k: int) -> list:
    return [e for e in events if e.kind == k]


def run_started(events) -> list:
    return [e for e in events if e.kind == pr.EV_RUN and e.a == 1]


def run_ended(events) -> list:
    return [e for e in events if e.kind == pr.EV_RUN and e.a == 0]


def dense(events) -> bool:
    """Telemetry sequence numbers without a gap (nothing lost on the wire)."""
    seqs = [e.seq for e in events]
    return seqs == [(seqs[0] + i) & 0xFFFF for i in range(len(seqs))] if seqs else True


def wait_for(link: pr.Link, pred, timeout: float = 10.0) -> list:
    return link.collect(lambda evs: pred(evs), timeout=timeout)


def ends(n: int = 1):
    """Predicate: n run-end events seen."""
    return lambda evs: len(run_ended(evs)) >= n


def refused(link: pr.Link, table: bytes) -> pr.ProtocolError:
    """Upload a table that must be refused; returns the board's error."""
    try:
        link.upload(table)
    except pr.ProtocolError as e:
        return e
    raise AssertionError(f"the board accepted table crc 0x{crc_of(table):08X}")


def reference_of(table: bytes, events, until: int | None = None, state=None):
    """The reference schedule for the runs, stops and e-stops seen in `events`."""
    plan = []
    for e in events:
        if e.kind == pr.EV_RUN and e.a == 1:
            plan.append((e.tick, "run", e.channel))
        elif e.kind == pr.EV_RUN and e.a == 0 and e.b == 1:
            plan.append((e.tick, "stop", 0))
        elif e.kind == pr.EV_FAULT and e.a >= 96:  # e-stop, heartbeat, timing, stall
            plan.append((e.tick, "fault", 0))
        elif e.kind == pr.EV_FAULT_CLEAR:
            plan.append((e.tick, "clear", 0))
    last = max(e.tick for e in events if e.kind != pr.EV_LOST)
    return ct.reference(table, plan, until if until is not None else last, state)


def assert_same_edges(got: list, want: list, tolerance: int = 0) -> None:
    """Edge lists equal, each tick within `tolerance` (0: exactly); names the first difference."""
    got, want = sorted(got), sorted(want)
    for i, (a, b) in enumerate(zip(got, want, strict=False)):
        if a[1:] != b[1:] or abs(a[0] - b[0]) > tolerance:
            raise AssertionError(f"edge {i} differs: board {a}, schedule {b}")
    assert len(got) == len(want), (
        f"board gave {len(got)} edges, schedule has {len(want)}"
    )


def cut_ticks(events) -> set[int]:
    """Ticks at which a stop or a fault dropped the outputs (for check_limits' `cuts`)."""
    return {
        e.tick
        for e in events
        if (e.kind == pr.EV_RUN and e.a == 0 and e.b in (1, 2)) or e.kind == pr.EV_FAULT
    }


def cut_pairs(table, events, grid: int) -> set[tuple[int, int]]:
    """(tick, channel) of every channel a stop or an external fault (e-stop, heartbeat, ...)
    cut in the very tick of a period boundary after the board had driven it there, for
    check_limits' `cuts`: proposed on at that boundary by the pattern running (from its RUN
    start event and the table) and not held (HOLD events). In the trace a channel whose
    scheduled on-time ended at that boundary falls in the same tick; only the schedule tells
    the two apart. `grid`: a boundary tick of the PWM grid the events are on."""
    t = table if isinstance(table, ct.Table) else ct.parse(table)
    out: set[tuple[int, int]] = set()
    cur = None
    ended = (None, None)  # (tick, run) of the last run end: a fault reports it first
    held: set[int] = set()
    for e in events:
        if e.kind == pr.EV_RUN and e.a == 1:
            periods, reps = ct.pattern_periods(t, e.channel)
            cur = (e.tick, periods, reps)
        elif e.kind == pr.EV_HOLD:
            (held.add if e.b == 1 else held.discard)(e.channel)
        elif (e.kind == pr.EV_RUN and e.a == 0 and e.b == 1) or (
            e.kind == pr.EV_FAULT and e.a >= 96
        ):
            x = e.tick
            on_grid = x >= grid and (x - grid) % t.period == 0
            # the fault path ends the run (its RUN event) before it reports the FAULT
            run = cur if cur is not None or e.kind == pr.EV_RUN else (
                ended[1] if ended[0] == x else None)  # fmt: skip
            if run is not None and on_grid and x >= run[0]:
                start, periods, reps = run
                i = (x - start) // t.period
                if reps == 0 or i < len(periods) * reps:
                    duty = periods[i % len(periods)]
                    out |= {
                        (x, c)
                        for c in range(t.channels)
                        if duty[c] > 0 and c not in held
                    }
        if e.kind == pr.EV_RUN and e.a == 0:
            ended = (e.tick, cur)
            cur = None
        if e.kind == pr.EV_FAULT:
            held.clear()  # the board ends its holds on a fault without an event
    return out


def advance_idle(table, state: list, periods: int) -> None:
    """The coil state after `periods` idle PWM periods (the board keeps its grid running)."""
    t = table if isinstance(table, ct.Table) else ct.parse(table)
    for _ in range(periods):
        for c in range(t.channels):
            ct.advance(state[c], t.coil(c), t.period, 0)


def check_segment(table: bytes, events, grid: int, end: int, lim_state, ref_state,
                  reference: bool = True) -> list:  # fmt: skip
    """One stretch of a boot's telemetry on one table and one PWM grid, from boundary `grid`
    to boundary `end`: the trace breaks no limit (check_limits, from the coil state
    `lim_state`) and, with `reference`, equals the guarded reference schedule edge for edge
    with the same guard faults (from the guard's state `ref_state`, which differs from the
    pins' after a stop inside a period: the guard charged the whole on-time). Both states
    are carried on in place to `end`. Returns the edges; raises AssertionError otherwise."""
    evs = [e for e in events if e.tick < end]
    edges = [(e.tick, e.channel, e.a) for e in evs if e.kind == pr.EV_EDGE]
    assert all(x[0] >= grid for x in edges), (
        f"an edge before the grid {grid}: {edges[0]}"
    )
    cuts = cut_pairs(table, evs, grid)
    before = copy.deepcopy(ref_state)
    bad = ct.check_limits(table, edges, grid, end, state=lim_state, cuts=cuts)
    if bad and reference and run_started(evs):
        # which side is wrong: the board (it differs from the reference) or the model
        p = ct.parse(table).period
        advance_idle(table, before, (run_started(evs)[0].tick - grid) // p)
        want = reference_of(table, evs, until=end - 1, state=before)
        same = sorted(edges) == sorted(want.edges)
        raise AssertionError(f"the board's trace breaks a limit: {bad[0]}; the trace "
                             f"{'equals' if same else 'differs from'} the guarded reference")  # fmt: skip
    assert bad == [], f"the board's trace breaks a limit: {bad[0]}"
    if not reference:
        return edges
    p = ct.parse(table).period
    starts = run_started(evs)
    if not starts:
        assert not edges, f"edges without a run: {edges[:3]}"
        advance_idle(table, ref_state, (end - grid) // p)
        return edges
    advance_idle(table, ref_state, (starts[0].tick - grid) // p)
    want = reference_of(table, evs, until=end - 1, state=ref_state)
    assert_same_edges(edges, want.edges)
    got = [(e.tick, e.a) for e in kind(evs, pr.EV_FAULT) if e.a < 96]
    assert got == [(x, c) for x, c, _ in want.faults], (
        f"guard faults {got} != {want.faults}"
    )
    return edges


def clamp_budget(table: bytes, *states) -> None:
    """A new table keeps the coils' state; the budget level is clamped to its burst
    (firmware.c sma_fw_table_changed)."""
    t = ct.parse(table)
    for st in states:
        for c in range(t.channels):
            st[c].level = min(st[c].level, t.coil(c).burst * 1000)
