"""Emergency stop (latency in board ticks, any sequence number) and the heartbeat dead-man."""

from __future__ import annotations

import time

import check_trace as ct
import pytest
import support as su
from smadrive import protocol as pr


def _running_all_on(target) -> tuple[pr.Link, bytes]:
    """A board running every channel at full duty (50 periods on, 1 off, repeated)."""
    table = su.full_on_table(target.channels)
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run(0)
    su.wait_for(link, lambda evs: len(su.edges(evs)) >= target.channels)
    return link, table


def _all_high(table: bytes, evs, tick: int) -> bool:
    """Whether the schedule had every channel high just before `tick`."""
    ref = su.reference_of(table, evs, until=tick - 1)
    level = {}
    for t, c, v in ref.edges:
        level[c] = v
    return len(level) == ct.parse(table).channels and all(level.values())


def _exchange_pair(
    link: pr.Link, first: int, second: int, second_seq: int | None = None
):
    """STATUS-like `first` and `second` in ONE write (the board reads them back to back);
    returns both replies. `second_seq` overrides the second frame's sequence number."""
    s1 = (link.seq + 1) & 0xFF
    s2 = (s1 + 1) & 0xFF if second_seq is None else second_seq
    link.send(pr.frame(first, s1) + pr.frame(second, s2))
    got: dict[int, pr.Frame] = {}
    deadline = time.monotonic() + 5
    while len(got) < 2 and time.monotonic() < deadline:
        for f in link._poll_frames():
            if f.type == first | pr.REPLY and f.seq == s1:
                got[first] = f
            elif f.type == second | pr.REPLY and f.seq == s2:
                got[second] = f
    assert len(got) == 2, f"replies missing: {sorted(got)}"
    link.seq = s2 if second_seq is None else s1
    return got[first], got[second]


def test_emergency_stop_drops_every_channel_within_the_board_latency(target):
    for _attempt in range(5):
        link, table = _running_all_on(target)
        st, es = _exchange_pair(link, pr.STATUS, pr.ESTOP)
        assert st.status == 0 and es.status == 0
        t_frame = int.from_bytes(
            st.payload[19:23], "little"
        )  # board tick, frame before
        evs = su.wait_for(link, lambda evs: su.kind(evs, pr.EV_FAULT))
        fault = su.kind(evs, pr.EV_FAULT)[0]
        if _all_high(table, evs, fault.tick):
            break
        link.clear_fault()  # it landed in the one period of 51 with the coils off: again
        link.events.clear()
    else:
        raise AssertionError("5 e-stops in a row landed in an off period")
    assert fault.a == 96
    falls = [e for e in su.edges(evs) if e[0] == fault.tick]
    assert sorted(c for _, c, v in falls if v == 0) == list(range(target.channels))
    latency = fault.tick - t_frame
    bound = target.data.estop_latency_ticks
    assert 0 <= latency <= bound, f"e-stop latency {latency} ticks, bound {bound}"
    print(f"e-stop latency: {latency} ticks (bound {bound})")
    s = link.status()
    assert s["state"] == "fault" and s["fault"] == "ESTOP" and s["levels"] == 0
    assert s["fault_tick"] == fault.tick
    want = su.reference_of(table, evs)
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)


def test_an_emergency_stop_with_a_stale_sequence_number_is_obeyed(target):
    link, _ = _running_all_on(target)
    stale = (link.seq - 40) & 0xFF  # a host that lost track of the session
    _, es = _exchange_pair(link, pr.STATUS, pr.ESTOP, second_seq=stale)
    assert es.status == 0 and es.seq == stale
    evs = su.wait_for(link, lambda evs: su.kind(evs, pr.EV_FAULT))
    assert su.kind(evs, pr.EV_FAULT)[0].a == 96
    st = link.status()  # the session's sequence is unchanged by the stale e-stop
    assert st["state"] == "fault" and st["levels"] == 0


def test_a_lost_heartbeat_stops_the_run_with_heartbeat_lost(target):
    n = target.channels
    table = su.walk_table(n)
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    timeout_ms = 50
    link.heartbeat(timeout_ms)
    link.run("loop")  # RUN counts as a heartbeat; then the host falls silent
    evs = su.wait_for(link, lambda evs: su.kind(evs, pr.EV_FAULT), timeout=10)
    fault = su.kind(evs, pr.EV_FAULT)[0]
    assert fault.a == 97  # HEARTBEAT_LOST
    start = su.run_started(evs)[0].tick
    t_ticks = timeout_ms * 1000 // target.data.tick_us
    slack = target.data.heartbeat_slack_ticks
    # RUN was read at most one period before the boundary the run started at.
    assert t_ticks + 1 - 100 <= fault.tick - start <= t_ticks + 1 + slack
    end = su.run_ended(evs)[0]
    assert end.b == 2 and end.tick == fault.tick
    assert all(e[0] <= fault.tick for e in su.edges(evs))
    s = link.status()
    assert s["state"] == "fault" and s["fault"] == "HEARTBEAT_LOST" and s["levels"] == 0
    want = su.reference_of(table, evs)
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)
    assert ct.check_limits(table, su.edges(evs), start, fault.tick) == []


def test_heartbeat_zero_disables_the_dead_man(target):
    link = target.link()
    link.upload(su.walk_table(target.channels))
    link.heartbeat(20)
    link.heartbeat(0)
    link.run("loop")
    t0 = link.status()["tick"]
    deadline = time.monotonic() + 5
    while link.status()["tick"] - t0 < 2000 and time.monotonic() < deadline:
        time.sleep(0.01)
    st = link.status()
    assert st["tick"] - t0 >= 2000, "board time did not advance"
    assert st["state"] == "running" and st["heartbeat_ms"] == 0
    link.stop()


def test_heartbeats_in_time_keep_a_run_going_in_real_time(target, tmp_path):
    if not target.data.realtime:
        pytest.skip(f"{target.data.name}: board time is not tied to the wall clock")
    if target.kind == "posix":
        target.boot(realtime=True)
    link = target.link()
    link.upload(su.walk_table(target.channels))
    link.heartbeat(1000)
    link.run("loop")
    t_end = time.monotonic() + 1.5
    while time.monotonic() < t_end:
        link.heartbeat(1000)
        time.sleep(0.05)
    assert link.status()["state"] == "running"
    time.sleep(1.6)  # silent for longer than the timeout
    st = link.status()
    assert (
        st["state"] == "fault" and st["fault"] == "HEARTBEAT_LOST" and st["levels"] == 0
    )


def test_replies_stay_prompt_while_telemetry_streams(target):
    """protocol.md 7: a reply is queued before more telemetry, telemetry never stalls
    commands. While a run streams edge and event telemetry, every STATUS is answered within
    the protocol's ordinary timeout (0.5 s), so an ESTOP is never stuck behind telemetry."""
    n = target.channels
    table = su.build_table(
        n, 100, [(20000, [1000] + [500] * (n - 1)), (100, [0] * n)],
        coil=su.CoilType(max_on=30000),
    )  # fmt: skip
    link = target.link(timeout=5.0, retries=1)
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run(0)
    worst = 0.0
    for _ in range(8):
        link.poll(0.05)
        t0 = time.monotonic()
        link.status()
        worst = max(worst, time.monotonic() - t0)
    link.stop()
    print(f"worst STATUS round trip while streaming: {worst * 1000:.0f} ms")
    assert worst < 0.5, f"a STATUS reply took {worst:.2f} s behind telemetry"
