"""Run and edge timing against the table: the board's edges are the reference schedule."""

from __future__ import annotations

import time

import check_trace as ct
import pytest
import support as su
from smadrive import protocol as pr


def test_a_run_plays_every_edge_at_its_scheduled_tick(target):
    table = su.walk_table(target.channels)
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run("walk")
    evs = su.wait_for(link, su.ends())
    start, end = su.run_started(evs)[0], su.run_ended(evs)[0]
    assert end.b == 0  # ended by itself
    # walk: steps of 1, 2 and 3 periods, twice: the run ends 12 periods after it started.
    assert end.tick - start.tick == 12 * 100
    want = su.reference_of(table, evs)
    assert len(want.edges) > 50
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)
    assert su.dense(evs) and not su.kind(evs, pr.EV_LOST)
    assert ct.check_limits(table, su.edges(evs), start.tick, end.tick) == []
    assert link.status()["levels"] == 0


def test_a_run_replaced_while_running_switches_at_a_period_boundary(target):
    n = target.channels
    table = su.build_table(
        n,
        100,
        [(300, [700] * n), (200, [0] * n), (400, [300 + 10 * c for c in range(n)])]
        + [(100, [0] * n)],
        [("first", 0, 2, 0), ("second", 2, 2, 3)],
    )
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run("first")
    su.wait_for(link, lambda evs: len(su.edges(evs)) >= 3 * n)
    link.run("second")  # replaces "first" at the next boundary
    evs = su.wait_for(link, su.ends())
    starts = su.run_started(evs)
    assert [s.channel for s in starts] == [0, 1]
    assert (starts[1].tick - starts[0].tick) % 100 == 0  # on the period grid
    want = su.reference_of(table, evs)
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)
    assert su.run_ended(evs)[0].channel == 1 and su.run_ended(evs)[0].b == 0


def test_stop_drives_every_channel_off_at_once_and_is_not_a_fault(target):
    n = target.channels
    table = su.full_on_table(n)  # every coil on in 50 of 51 periods
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    for _attempt in range(5):
        link.events.clear()
        link.run(0)
        su.wait_for(link, lambda evs: len(su.edges(evs)) >= n)
        link.stop()
        evs = su.wait_for(link, su.ends())
        end = su.run_ended(evs)[0]
        assert end.b == 1  # stopped
        falls = [e for e in su.edges(evs) if e[0] == end.tick]
        if falls:
            break
    else:
        raise AssertionError("5 stops in a row found every coil off")
    assert sorted(c for _, c, v in falls if v == 0) == list(range(n))
    want = su.reference_of(table, evs)
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)
    st = link.status()
    assert st["state"] == "idle" and st["levels"] == 0 and st["fault"] == "NONE"


def test_telemetry_edges_are_the_pins_edges(target):
    """posix: the port's own PWM emulation (the pins) against what telemetry reported."""
    if target.kind != "posix":
        pytest.skip("the pin trace is a posix port feature")
    table = su.walk_table(target.channels, salt=3)
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run("walk")
    evs = su.wait_for(link, su.ends())
    deadline = time.monotonic() + 2  # the port flushes its trace when it goes idle
    while (
        len(pins := target.pin_trace()) < len(su.edges(evs))
        and time.monotonic() < deadline
    ):
        time.sleep(0.01)
    assert sorted(pins) == sorted(su.edges(evs))
    start, end = su.run_started(evs)[0].tick, su.run_ended(evs)[0].tick
    assert ct.check_limits(table, pins, start, end) == []


@pytest.mark.hardware
def test_the_board_clock_runs_at_its_tick(target):
    """Real boards: 2 s of board ticks against the host clock, within 1 %."""
    link = target.link()
    t0, w0 = link.status()["tick"], time.monotonic()
    time.sleep(2.0)
    t1, w1 = link.status()["tick"], time.monotonic()
    rate = (t1 - t0) * target.data.tick_us / 1e6 / (w1 - w0)
    assert abs(rate - 1.0) < 0.01, f"board time runs at {rate:.4f} x real time"
