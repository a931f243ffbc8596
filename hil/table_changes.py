"""A boot's telemetry checked across its table changes: QEMU's UPLOAD_END window, the grid
placements it allows, and every stretch checked under each placement (test_properties).

Why: the board restarts its PWM grid at every UPLOAD_END it handles (accepted or refused:
firmware.c sma_fw_table_changed) and does not report the tick. On posix (virtual time) no
board time passes while it is idle and reads an upload, so a STATUS on each side pins it.
On QEMU guest time runs during the host's round trips and during END's run check, and the
guard counts no PWM period while it checks the table (docs/firmware.md): the old grid counts
its boundaries up to END's arrival u, the new grid starts at END's completion v + 1. This is
the rule bench/soak.py places QEMU table changes by (docs/reliability.md, found 4): a STATUS
right before END pins u (held back until no old-grid boundary lies within the host's
turn-round after it), two right after END's reply pin v to within one round trip, and the
first run after the change (a boundary of the new grid) picks the grid tick; when several
grid ticks or boundary counts remain, each is tried, and the trace passes if one placement
makes every stretch check (limits and the guarded reference, edge for edge).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import check_trace as ct
import support as su
from smadrive import protocol as pr

# Least host turn-round assumed around UPLOAD_END, ticks: bench/soak.py's MIN_SLACK (a
# STATUS round trip is 2-8 ticks idle, 10 seen under load); twice the measured one if more.
MIN_SLACK = 20


@dataclass
class EndWindow:
    """The ticks around one UPLOAD_END on QEMU: END reached the board in [t_a, t_a +
    slack_a]; it completed (the new grid starts on the tick after) in [t_b - slack_b, t_b)."""

    t_a: int
    slack_a: int
    t_b: int
    slack_b: int
    waits: int = 0  # times END was held back past an old-grid boundary


@dataclass
class Change:
    """A table change (an UPLOAD_END the board handled): STATUS ticks before and after the
    upload, the table active after it, and QEMU's END window (None: posix, the twin)."""

    t0: int
    t1: int
    after: bytes
    win: EndWindow | None = None


def _status_pair(link: pr.Link) -> tuple[int, int]:
    """Two STATUS in a row: the later tick and the round trip between them, in ticks."""
    a = link.status()["tick"]
    b = link.status()["tick"]
    return b, b - a


class EndWatch:
    """Brackets every UPLOAD_END sent on `link` with STATUS (bench/soak.py _before_end and
    _after_end) and records an EndWindow for each in `windows`. END is held back past an
    old-grid boundary that lies within the turn-round after the STATUS when the grid's
    phase is known: from the last run start the link received since the last END (none:
    not held back, and each boundary count the window allows is tried)."""

    def __init__(self, link: pr.Link, period: int):
        self.link, self.period = link, period
        self.windows: list[EndWindow] = []
        orig = link.request

        def request(*a, **k):
            end = (a[0] if a else k.get("type_")) == pr.UPLOAD_END
            before = self._before(link) if end else None
            r = orig(*a, **k)
            if end:
                t_b, rtt = _status_pair(link)
                t_b -= rtt  # the first STATUS after END's reply
                self.windows.append(EndWindow(*before[:2], t_b, max(2 * rtt, MIN_SLACK),
                                              before[2]))  # fmt: skip
            return r

        link.request = request

    def _before(self, link: pr.Link) -> tuple[int, int, int]:
        t_a, rtt = _status_pair(link)
        slack = max(2 * rtt, MIN_SLACK)
        since = self.windows[-1].t_b if self.windows else -1
        runs = [e.tick for e in su.run_started(link.events) if e.tick > since]
        phase = runs[-1] % self.period if runs else None
        waits = 0
        if phase is None:
            return t_a, slack, waits
        p = self.period
        for _attempt in range(3):
            nb = t_a + 1 + (phase - t_a - 1) % p  # the old grid's next boundary
            if nb > t_a + slack:
                break
            # let it pass: END then comes almost a whole period before the next one
            waits += 1
            while t_a < nb:
                t_a, rtt = _status_pair(link)
                slack = max(slack, 2 * rtt)
        return t_a, slack, waits


def grid_ticks(win: EndWindow, run: int, period: int) -> list[int]:
    """The ticks the new grid's first boundary can be at, given the first run after the
    change started at `run` (a boundary of the new grid): the single one within a round
    trip before t_b if there is exactly one, else every one the window allows (a late
    STATUS after END: the run check may have ended early), as bench/soak.py resolve_split."""
    cands = [g for g in range(win.t_a + 1, win.t_b + 2) if (run - g) % period == 0]
    assert cands, (
        f"a run at {run} fits no grid the END window [{win.t_a}, {win.t_b}] allows"
    )
    tight = [g for g in cands if g > win.t_b - win.slack_b]
    return tight if len(tight) == 1 else cands


def placements(ch: Change, run: int | None, period: int, last: bool = True
               ) -> list[tuple[int, int, int]]:  # fmt: skip
    """(u_lo, u_hi, g) for each way the change can lie: the old grid counted its boundaries
    up to a tick u in [u_lo, u_hi], the new grid's first boundary is g. `run`: the first run
    on the new table (None: none before the boot's end or its next change, `last`: no
    further change in the boot)."""
    if run is None:
        # nothing depends on the new grid (posix: t0 == t1 places it anyway); QEMU with a
        # change after it: no boundary pins the grid, the idle periods up to that change
        # are not known
        assert last or ch.win is None, (
            f"no run pinned the grid of the table change at [{ch.t0}, {ch.t1}] before the "
            "next change: run a pattern after each upload"
        )
        return [(ch.t1, ch.t1, ch.t1 + 1)]
    if ch.win is None:
        # posix, the twin: the grid restarted in [t0, t1] (mostly t0 == t1), the old one
        # counting up to it; the run picks the tick
        cands = [g for g in range(ch.t0 + 1, ch.t1 + 2) if (run - g) % period == 0]
        assert cands, (
            f"table change in [{ch.t0}, {ch.t1}]: no grid tick fits the run at {run}"
        )
        return [(g - 1, g - 1, g) for g in cands]
    w = ch.win
    return [(w.t_a, min(w.t_a + w.slack_a, g - 1), g)
            for g in grid_ticks(w, run, period)]  # fmt: skip


@dataclass
class _Alt:
    """One placement of the changes so far: where the next stretch's events start, its grid
    (None: at rest, no run yet), the pins' and the guard's coil state, edges checked."""

    lo: int
    grid: int | None
    lim: list
    ref: list
    checked: int = 0
    after_change: int = 0  # of them, in stretches after a table change


def check_boot(table: bytes, events, changes: list[Change], stats=None) -> int:
    """Every stretch of a boot between table changes: no limit broken, the guarded reference
    edge for edge, the coil state carried over (budget clamped to the new table), under each
    placement of the changes (`placements`); passes if one placement makes every stretch
    check, else raises the first failure. Returns the number of edges checked. `stats`: a
    Counter for the most placements alive at once and the edges checked after a change."""
    assert not su.kind(events, pr.EV_LOST) and su.dense(events), (
        "telemetry lost: no exact check"
    )
    starts = [e.tick for e in su.run_started(events)]
    last = max((e.tick for e in events), default=0)
    alts = [_Alt(-1, None, ct.rest(ct.parse(table)), ct.rest(ct.parse(table)))]
    tab = table
    for i, ch in enumerate([*changes, None]):
        p = ct.parse(tab).period  # the old grid's
        if ch is None:  # the boot's last stretch, to its last event
            hi = max(last, max((c.t1 for c in changes), default=0))
            opts, run = [(hi, hi, None)], None
        else:
            more = i + 1 < len(changes)
            run = next((t for t in starts if t > ch.t1), None)
            # a run after the next change is on that change's grid, not this one's
            if run is not None and more and run > changes[i + 1].t0:
                run = None
            p_new = ct.parse(ch.after).period
            opts = placements(ch, run, p_new, last=not more)
        out: list[_Alt] = []
        first = None
        for a in alts:
            for u_lo, u_hi, g in opts:
                for alt in _stretch(tab, events, a, u_lo, u_hi, g, p, after=i > 0):
                    if isinstance(alt, AssertionError):
                        first = first or alt
                        continue
                    if ch is not None:
                        su.clamp_budget(ch.after, alt.lim, alt.ref)
                        if run is not None:
                            # idle on the new table up to the run: placements that lead to
                            # the same coil state there are one from here (idle periods
                            # drive it to a fixed point)
                            su.advance_idle(ch.after, alt.lim, (run - g) // p_new)
                            su.advance_idle(ch.after, alt.ref, (run - g) // p_new)
                            alt.grid = run
                    if all(
                        (alt.grid, alt.lim, alt.ref) != (b.grid, b.lim, b.ref)
                        for b in out
                    ):
                        out.append(alt)
        if not out:
            n = len(alts) * len(opts)
            raise AssertionError(
                f"{first}" + (f" (each of {n} placements)" if n > 1 else "")
            )
        if stats is not None:
            stats["placements max"] = max(stats["placements max"], len(out))
        alts = out
        if ch is not None:
            tab = ch.after
    if stats is not None:
        stats["edges after a table change"] += alts[0].after_change
    return alts[0].checked


def _stretch(table, events, a: _Alt, u_lo: int, u_hi: int, g: int | None, p: int,
             after: bool):  # fmt: skip
    """The stretch from `a` to a change at which the old grid counted its boundaries up to a
    tick u in [u_lo, u_hi] and the new grid starts at g (None: the boot's end): one _Alt (or
    the AssertionError) per distinct count of the old grid's periods. `after`: the stretch
    follows a table change."""
    hi = u_hi if g is None else g - 1
    seg = [e for e in events if a.lo < e.tick <= hi]
    grid = a.grid
    if grid is None:  # at rest until the first run; the run sets the grid exactly
        first = su.run_started(seg)
        grid = first[0].tick if first else None
    if grid is None:
        if su.edges(seg):
            return [AssertionError(f"edges before any run: {su.edges(seg)[:3]}")]
        return [_Alt(hi, g, copy.deepcopy(a.lim), copy.deepcopy(a.ref), a.checked,
                     a.after_change)]  # fmt: skip
    ends = sorted(
        {grid + max(0, (u - grid) // p + 1) * p for u in range(u_lo, u_hi + 1)}
    )
    if not ends:
        return [AssertionError(f"no tick for UPLOAD_END's arrival in [{u_lo}, {u_hi}]")]
    out = []
    for end in ends:
        lim, ref = copy.deepcopy(a.lim), copy.deepcopy(a.ref)
        try:
            late = [x for x in su.edges(seg) if x[0] >= end]
            assert not late, (
                f"an edge after the old grid's last counted boundary {end}: {late[0]}"
            )
            n = len(su.check_segment(table, seg, grid, end, lim, ref))
        except AssertionError as e:
            out.append(e)
            continue
        out.append(
            _Alt(hi, g, lim, ref, a.checked + n, a.after_change + (n if after else 0))
        )
    return out
