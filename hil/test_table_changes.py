"""table_changes without a board: a QEMU table change placed from its END window passes the
board's trace (no period counted during UPLOAD_END) and fails one counted through END."""

from __future__ import annotations

import copy
from collections import Counter

import check_trace as ct
import pytest
import support as su
import table_changes as tc
from smadrive import protocol as pr
from test_soak import _events

Z, ON8 = [0] * 9, [0] * 8 + [1000]
# channel 8 on until stopped, then a cooldown of 100 periods
TABLE = pr.build_table(9, 100, [(2000 * 100, ON8), (1100 * 100, Z)], [("x", 0, 2, 0)],
                       coil=pr.CoilType(cool_base=10_000))  # fmt: skip
T_A, V, RUN = 3150, 4300, 4401  # STATUS before END, END's run check done, the next run


def _boot(idle: int, t_a: int = T_A, t_b: int = 4310, run: int = RUN):
    """A boot's telemetry: channel 8 from a run at 1 to a stop at 3050, an upload of the same
    table (END window [t_a, t_b]), and a run at `run` after `idle` idle periods of the guard
    between the old grid's boundary 3001 and the run's."""
    first = ct.reference(TABLE, [(1, "run", 0), (3050, "stop", 0)], 3100)
    st = copy.deepcopy(first.state)
    su.advance_idle(TABLE, st, idle)
    second = ct.reference(TABLE, [(run, "run", 0), (run + 15_000, "stop", 0)],
                          run + 15_100, state=st)  # fmt: skip
    assert any(x[1] == 8 and x[2] == 1 for x in second.edges), (
        "moot: no rise after the cooldown"
    )
    evs = _events(first, [(1, 0)], [3050])
    evs += [pr.Event(e.seq + len(evs), e.tick, e.kind, e.channel, e.a, e.b)
            for e in _events(second, [(run, 0)], [run + 15_000])]  # fmt: skip
    win = tc.EndWindow(t_a, 20, t_b, 20)
    # the STATUS before the upload a little before END's, the one after it after END's pair
    return evs, [tc.Change(t_a - 30, t_b + 4, TABLE, win)]


# the board: old-grid boundary 3101 (<= t_a), then the new grid's 4301 (= V + 1)
BOARD = 1 + 1
# a guard that had counted idle periods through END: 3101 .. 4301
THROUGH_END = (V + 1 - 3101) // 100 + 1


def test_the_boards_trace_passes_with_the_change_placed_from_its_end_window():
    evs, changes = _boot(BOARD)
    stats = Counter()
    assert tc.check_boot(TABLE, evs, changes, stats) > 0
    assert stats["placements max"] == 1  # a prompt STATUS after END: one grid tick


def test_a_trace_whose_guard_counted_periods_through_upload_end_fails():
    evs, changes = _boot(THROUGH_END)
    # channel 8 rises 12 periods before the cooldown the board still counted
    with pytest.raises(AssertionError, match="cooldown"):
        tc.check_boot(TABLE, evs, changes)


def test_a_wrong_end_window_fails_the_boards_own_trace():
    # the window a period later than the board's END: the run fits no grid tick
    evs, changes = _boot(BOARD)
    changes[0].win.t_b = changes[0].win.t_a = 4420
    with pytest.raises(AssertionError, match="fits no grid"):
        tc.check_boot(TABLE, evs, changes)
    # the STATUS before END a period earlier than it was: one old-grid idle period too few,
    # which the reference edge for edge sees (the board's rise comes a period later)
    evs, changes = _boot(BOARD)
    changes[0].win.t_a = T_A - 100
    with pytest.raises(AssertionError, match="differs"):
        tc.check_boot(TABLE, evs, changes)


def test_a_late_status_after_end_tries_every_grid_tick_and_passes_if_one_fits():
    # the STATUS after END 150 ticks late: no grid tick within a round trip before it fits
    # the run at 4501, so END may have ended early: every grid tick from t_a on is tried
    # (3201 .. 4401, 1 to 13 idle periods on the new grid), and the board's trace passes
    late = {"t_b": 4460, "run": 4501}
    evs, changes = _boot(BOARD + 1, **late)
    stats = Counter()
    assert tc.check_boot(TABLE, evs, changes, stats) > 0
    assert stats["placements max"] == 13
    # counting through END is one of the placements such a window allows (test_soak's
    # `late` case); two idle periods more than any of them is not
    assert tc.check_boot(TABLE, *_boot(THROUGH_END + 1, **late)) > 0
    evs, changes = _boot(THROUGH_END + 3, **late)
    with pytest.raises(AssertionError, match="each of 13 placements"):
        tc.check_boot(TABLE, evs, changes)


def test_an_old_grid_boundary_within_the_turn_round_is_tried_both_ways():
    # STATUS before END 10 ticks before the old boundary 3101: END may have come before or
    # after it, so the guard counted it or not (then 4301's): both traces pass, a third
    # idle period does not
    for idle in (1, 2):
        evs, changes = _boot(idle, t_a=3091)
        assert tc.check_boot(TABLE, evs, changes) > 0
    evs, changes = _boot(3, t_a=3091)
    with pytest.raises(AssertionError):
        tc.check_boot(TABLE, evs, changes)


def test_a_second_change_before_any_run_pinned_the_first_is_refused_as_unknown():
    # QEMU: without a run between them the idle periods between two changes are unknown;
    # the checker says so rather than guess
    evs, changes = _boot(BOARD, t_b=4310, run=5901)
    second = tc.Change(4600, 4800, TABLE, tc.EndWindow(4650, 20, 4790, 20))
    with pytest.raises(AssertionError, match="no run pinned"):
        tc.check_boot(TABLE, evs, [*changes, second])


def _cooling_table(n: int) -> bytes:
    """Channel 0 on for 200 periods ("on", until stopped) or 60 at half duty ("half"), then
    40 off; a cooldown of 30 periods after any on-time: "half" right after "on" is held."""
    on, half = [1000] + [0] * (n - 1), [500] + [0] * (n - 1)
    return pr.build_table(n, 100, [(20_000, on), (4000, [0] * n), (6000, half), (4000, [0] * n)],
                          [("on", 0, 2, 0), ("half", 2, 2, 1)],
                          coil=pr.CoilType(cool_base=3000))  # fmt: skip


def test_a_coil_cooling_across_an_upload_is_held_to_the_period_the_placement_says(
    target, monkeypatch
):
    """QEMU: channel 0 is on, stopped, and while it cools the table is uploaded again and a
    pattern wanting it at once is run: the guard holds it until its cooldown ends, counting
    the idle periods before and after the change but none during UPLOAD_END. The change
    placed from its END window makes the trace check, edge for edge; a placement one idle
    period off either way does not."""
    if target.kind != "qemu":
        # posix and the twin stand still while idle: the run after the upload continues the
        # on-time (no cooldown to hold), and t0 == t1 places the change exactly anyway
        pytest.skip("QEMU's END window: guest time runs while the board is idle")
    n = target.channels
    table = _cooling_table(n)
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    watch = tc.EndWatch(link, 100)

    def ch0_edges(k):
        return lambda evs: len([e for e in su.edges(evs) if e[1] == 0]) >= k

    link.run(0)
    su.wait_for(link, ch0_edges(1))
    link.stop()  # channel 0 falls: its cooldown starts
    t0 = link.status()["tick"]
    link.upload(table)  # the same table again: a table change all the same
    t1 = link.status()["tick"]
    link.run(1)
    su.wait_for(link, ch0_edges(6))  # held, then a few periods of PWM
    link.stop()
    link.poll(0.03)
    evs = list(link.events)
    assert len(watch.windows) == 1
    changes = [tc.Change(t0, t1, table, watch.windows[0])]
    held = [e for e in su.kind(evs, pr.EV_HOLD) if e.channel == 0 and e.tick > t1]
    assert held, "moot: the guard did not hold channel 0 after the upload"
    stats = Counter()
    assert tc.check_boot(table, evs, changes, stats) > 0
    assert stats["edges after a table change"] >= 1
    exact = tc.placements
    for off in (
        -100,
        100,
    ):  # the new grid a period earlier (one idle period more), later
        monkeypatch.setattr(tc, "placements", lambda *a, d=off, **k: [
            (lo, hi, g + d) for lo, hi, g in exact(*a, **k)])  # fmt: skip
        with pytest.raises(AssertionError, match="differs|cooldown"):
            tc.check_boot(table, evs, changes)
