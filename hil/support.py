"""Helpers shared by the hil tests: small tables, telemetry sorting, expected refusals."""

from __future__ import annotations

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


def cut_channels(table: bytes, events) -> set[tuple[int, int]]:
    """(tick, channel) of every channel a stop or an external fault (e-stop, heartbeat, ...)
    cut in the very tick of a period boundary after the board had driven it there, for
    check_limits' `cuts`. In the trace a channel whose scheduled on-time ended at that
    boundary falls in the same tick, and only the schedule tells the two apart: the
    reference played up to the boundary (the cut excluded) says which channels were high."""
    evs = list(events)
    starts = run_started(evs)
    if not starts:
        return set()
    p = ct.parse(table).period
    grid = starts[0].tick
    out: set[tuple[int, int]] = set()
    for x in sorted(cut_ticks(evs)):
        if x < grid or (x - grid) % p:
            continue  # inside a period: the on-ticks are in the trace
        before = [
            e
            for e in evs
            if e.tick < x or (e.tick == x and e.kind == pr.EV_RUN and e.a == 1)
        ]
        if not run_started(before):
            continue
        ref = reference_of(table, before, until=x)
        level: dict[int, int] = {}
        for t, c, v in ref.edges:
            level[c] = v
        out |= {(x, c) for c, v in level.items() if v}
    return out
