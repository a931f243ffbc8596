#!/usr/bin/env python3
"""Soak: hours of board time of mixed patterns, uploads, faults and line noise, all checked.

    .venv/bin/python bench/soak.py --board posix --hours 24      # virtual time, ~10-20 min
    .venv/bin/python bench/soak.py --board qemu --hours 0.5      # guest time under -icount

A 9-channel and a 22-channel board (both emulated, both alive the whole run) play the
shipped patterns (tools/patterns/*.toml) and synthetic ones (staggered duties: edges in
every period; back-to-back pairs that the guard must hold), with, every simulated hour:
valid uploads, corrupt uploads (damaged body, wrong announced CRC, truncated, other channel
count) and limit-breaking tables (one per limit of docs/spec/pattern-table.md) that must be
refused, e-stops, heartbeat losses, SIGKILL mid-run and mid-upload, exact flash power cuts
and watchdog resets (posix), and uploads through hil/noisy_link.py's damaged line. Each
fault is cleared by its documented path (protocol.md 6.4: CLEAR_FAULT, a reboot, the old
table after a cut upload).

Checks throughout (a failure stops the run with the reason):
- every command answered within a bound (no stuck state), the state after each step the
  documented one;
- telemetry sequence numbers dense on the clean line within each boot (a boot restarts
  them: a documented reset), no LOST event;
- every edge trace, in chunks between idle points, checked by hil/check_trace.py (the
  independent oracle): check_limits (duty, on-time, cooldown, budget, thermal,
  channels-on, PWM grid) and the guarded reference schedule edge for edge, with the coil
  state carried across chunks, table changes and idle periods; posix: the port's own pin
  trace equals the telemetry;
- the board always holds the last verified table (IDENTIFY after every upload, refusal
  and reboot);
- no leak: posix process RSS and open fds sampled at every chunk, stable over each life.

Prints the figures and writes out/reliability/soak-<board>.json.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import random
import struct
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "hil"), str(ROOT / "tools")]

import check_trace as ct
import support as su
import targets
from noisy_link import NoisyLink
from smadrive import protocol as pr
from smadrive.errors import BoardFaultError
from test_guard import _breaking, back_to_back

TICKS_PER_HOUR = 36_000_000  # 100 us ticks
P = 100  # PWM period of every soak table (the shipped ones: 10 ms)
# a command round trip on the clean line, UPLOAD_END's validation included (the M4 under
# QEMU validates at about a third of real time: the host's own END timeout)
CLEAN_BOUND_S = {"posix": 10.0, "qemu": 20.0}
RUN_MAX_S = {
    "posix": 600,
    "qemu": 60,
}  # longest run of a shipped pattern, board seconds
CHUNK_EVENTS = 100_000  # check and forget the trace at the next idle point past this
RSS_SLACK_KB = 256  # allowed RSS growth over a process life (page-cache noise)
# QEMU: least host turn-round assumed around UPLOAD_END, ticks (a STATUS round trip is 2-8
# idle, 10 seen under load: hil/boards/qemu.toml estop_latency_ticks); twice the measured one
# if more
MIN_SLACK = 20


class _GaveUp(Exception):
    """The host gave up an upload on the noisy line (LinkTimeout), counted."""


class SoakError(AssertionError):
    """A soak check failed: what, where (board, boot, tick)."""


@dataclass
class Figures:
    board: str
    seed: int
    hours_target: float
    ticks: int = 0
    wall_s: float = 0.0
    uploads_ok: int = 0
    uploads_refused: Counter = field(default_factory=Counter)
    faults_injected: Counter = field(default_factory=Counter)
    faults_recovered: Counter = field(default_factory=Counter)
    runs: int = 0
    replacements: int = 0
    patterns_played: Counter = field(default_factory=Counter)
    telemetry_frames: int = 0
    telemetry_events: int = 0
    telemetry_gaps_clean: int = 0
    telemetry_lost_events: int = 0
    boots: int = 0
    edges_checked: int = 0
    pin_edges_compared: int = 0
    periods_checked: int = 0
    chunks_checked: int = 0
    holds_seen: int = 0
    violations: int = 0
    reference_mismatches: int = 0
    commands: int = 0
    max_command_s: float = 0.0
    max_command_noisy_s: float = 0.0
    noisy_bytes: int = 0
    noisy_damaged: int = 0
    noisy_uploads_ok: int = 0
    noisy_corrupt_accepted: int = 0
    approx_table_splits: int = 0
    noisy_gave_up: int = 0
    noisy_gave_up_but_committed: int = 0
    noisy_gave_up_what: list = field(default_factory=list)
    rtt_pinned_splits: int = 0
    grid_moves: int = 0
    # QEMU: the longest UPLOAD_END (STATUS before to STATUS after, ticks), and the ENDs held
    # back past an old-grid boundary (see Board._before_end)
    end_ticks_max: int = 0
    end_waits: int = 0
    # QEMU: table changes placed by trying each grid tick the window allows, and the most
    # distinct coil states tried at once
    tried_splits: int = 0
    placements_max: int = 0
    processes: list = field(default_factory=list)  # leak samples per process life
    action_wall_s: Counter = field(default_factory=Counter)
    action_count: Counter = field(default_factory=Counter)

    def as_json(self) -> dict:
        d = {
            k: (dict(v) if isinstance(v, Counter) else v)
            for k, v in self.__dict__.items()
        }
        d["simulated_hours"] = self.ticks / TICKS_PER_HOUR
        d["uploads_refused_total"] = sum(self.uploads_refused.values())
        d["faults_injected_total"] = sum(self.faults_injected.values())
        d["faults_recovered_total"] = sum(self.faults_recovered.values())
        return d


# ---- tables ----


def compile_shipped(
    work: Path, skip: tuple[str, ...] = ()
) -> dict[int, list[tuple[str, bytes]]]:
    """The shipped pattern sources compiled by the tools, by channel count."""
    out: dict[int, list[tuple[str, bytes]]] = {9: [], 22: []}
    exe = ROOT / ".venv" / "bin" / "smadrive"
    for src in sorted((ROOT / "tools" / "patterns").glob("*.toml")):
        if src.stem in skip:
            continue
        dst = work / f"{src.stem}.bin"
        subprocess.run([str(exe), "compile", str(src), "-o", str(dst)], check=True,
                       capture_output=True)  # fmt: skip
        data = dst.read_bytes()
        out[data[16]].append((src.stem, data))
    return out


def pool(n: int, shipped: list[tuple[str, bytes]]) -> list[tuple[str, bytes]]:
    """Valid tables of the soak for n channels: shipped, staggered, back-to-back (guard)."""
    tabs = list(shipped)
    tabs += [(f"walk{s}", su.walk_table(n, salt=s, repeat=3)) for s in (1, 2, 3)]
    tabs += [
        (f"b2b-{lim}", back_to_back(n, lim))
        for lim in ("cooldown", "budget", "thermal")
    ]
    return tabs


def limit_breakers(n: int, slow_ok: bool) -> list[tuple[str, bytes, int, tuple | None]]:
    names = ["duty", "duty-too-small", "channels-on", "cooldown", "on-time", "budget",
             "thermal", "coil-limit", "tick"] + (["not-steady"] if slow_ok else [])  # fmt: skip
    return [(name, *_breaking(name, n)) for name in names]


def damaged_body(table: bytes, rng: random.Random) -> bytes:
    """The table with one byte of its body flipped, its stored CRC left as it was."""
    b = bytearray(table)
    b[rng.randrange(32, len(b) - 4)] ^= 1 << rng.randrange(8)
    return bytes(b)


def other_crc(table: bytes) -> int:
    return su.crc_of(table) ^ 0x5A5A5A5A


def limit_names(t: ct.Table) -> str:
    return ",".join(p[0] for p in t.patterns)


# ---- one board of the soak ----


class Board:
    """An emulated board (posix or qemu, n channels) and everything the soak knows about it:
    the last verified table, the current boot's telemetry and the checker's coil state."""

    def __init__(self, soak: Soak, n: int, work: Path):
        self.soak, self.n = soak, n
        self.fig = soak.fig
        self.data = targets.board_data(soak.kind, None)
        work.mkdir(parents=True, exist_ok=True)
        self.target = targets.Target(self.data, soak.kind, work, n, posix_exe=soak.exe)
        self.target.flash.unlink(missing_ok=True)
        self.tables = pool(n, soak.shipped[n])
        self.by_crc = {su.crc_of(t): (name, t) for name, t in self.tables}
        self.active: bytes | None = None
        self.link: pr.Link | None = None
        self.noisy = False
        self.proc_life: dict | None = None
        self.ticks_prev = self.last_tick = 0
        self.events = []
        self.off = False
        self.synthetic_runs = 0

    @property
    def ticks_done(self) -> int:
        """Board time played on this board, over all its boots."""
        return self.ticks_prev + self.last_tick

    # ---- power and sessions ----
    def boot(self, extra: list[str] = (), why: str = "boot") -> None:
        self._end_life(why)
        self.off = False
        self.target.boot(extra=list(extra))
        self.fig.boots += 1
        self.boot_no = self.target.boots
        self.ticks_prev += self.last_tick
        self.last_tick = 0
        self.ref_ok = True  # the reference comparison is exact (see resolve_split)
        self.run_starts = 0
        self.events: list[pr.Event] = []
        self.next_seq: int | None = None
        self.pin_pos = 0
        self.pin_rest: list = []
        # the checker: every boot starts with the coils at rest on the grid of tick 1
        self.table_now = self.active
        self.grid, self.state = 1, None
        self.pending_split: tuple | None = None  # (t0, t1, table, END window)
        # QEMU: placements of a table change the run after it could not tell apart, as
        # (grid, pins' coil state, guard's coil state); None: the one placement is exact
        self.alts: list | None = None
        # QEMU: the boot's run check of the stored table takes guest ticks before the first
        # period, so the grid of tick 1 is the posix port's only; the coils are at rest (a
        # fixed point of idle periods), so the first run's boundary sets the grid exactly
        self.grid_free = self.soak.kind != "posix"
        self._connect()
        info = self.link.identify()
        if self.active is None:
            assert info["active_slot"] is None, "a fresh board has a table"
        else:
            self.expect_active(info, f"after {why}")
        self.state = ct.rest(ct.parse(self.active)) if self.active else None
        self.ref_state = copy.deepcopy(self.state)
        self._start_life()

    def _connect(self) -> None:
        self.link = self.target.link()
        self._time_requests(self.link)
        self.next_seq = self.link.telemetry(pr.EDGES | pr.EVENTS)

    def _time_requests(self, link: pr.Link) -> None:
        orig = link.request
        fig = self.fig

        def timed(*a, **k):
            end = (a[0] if a else k.get("type_")) == pr.UPLOAD_END
            if end and self.soak.kind == "qemu" and not self.noisy:
                self._before_end(link)
            t0 = time.monotonic()
            r = orig(*a, **k)
            dt = time.monotonic() - t0
            fig.commands += 1
            if self.noisy:
                fig.max_command_noisy_s = max(fig.max_command_noisy_s, dt)
            else:
                fig.max_command_s = max(fig.max_command_s, dt)
                bound = CLEAN_BOUND_S[self.soak.kind]
                if dt > bound:
                    raise SoakError(f"{self.where()}: a command took {dt:.2f} s (bound "
                                    f"{bound} s): stuck")  # fmt: skip
            if end and self.soak.kind == "qemu" and not self.noisy:
                self._after_end(link)
            return r

        link.request = timed
        orig_tlm = link._telemetry

        def counted(payload):
            fig.telemetry_frames += 1
            return orig_tlm(payload)

        link._telemetry = counted

    # ---- QEMU: the ticks around an UPLOAD_END ----
    # Guest time runs while the board handles UPLOAD_END, and its guard counts no PWM period
    # meanwhile (the table view is scratch during the run check: firmware.c, do_upload_end
    # clears have_table, so the tick skips the period logic until sma_fw_table_changed
    # restarts the grid at the first tick after it). So the board counts the old grid's idle
    # periods up to END's arrival u and the new grid's from END's completion v on; between
    # them, hundreds of ticks of validation count nothing. u is pinned by a STATUS just
    # before END (its tick t_a; the host's turn-round to END is one STATUS round trip, and
    # END is held back until no old-grid boundary lies that close), v by a STATUS right
    # after END's reply (its tick t_b, v within one round trip before it).
    def _rtt(self, link: pr.Link) -> tuple[int, int]:
        """Two STATUS in a row: the later tick and the round trip between them, in ticks."""
        a = link.status()["tick"]
        b = link.status()["tick"]
        return b, b - a

    def _before_end(self, link: pr.Link) -> None:
        t_a, rtt = self._rtt(link)
        slack = max(2 * rtt, MIN_SLACK)
        exact = self.pending_split is None and not hasattr(self, "_trunc_t0")
        if exact and self.table_now is not None:
            phase = self.grid % P
            for _attempt in range(3):
                nb = t_a + 1 + (phase - t_a - 1) % P  # the old grid's next boundary
                if nb > t_a + slack:
                    break
                self.fig.end_waits += 1
                # let it pass: END then comes almost a whole period before the next one
                while t_a < nb:
                    t_a, rtt = self._rtt(link)
                    slack = max(slack, 2 * rtt)
            nb = t_a + 1 + (phase - t_a - 1) % P
            exact = nb > t_a + slack
        self._end_win = {"t_a": t_a, "slack_a": slack, "exact_a": exact}

    def _after_end(self, link: pr.Link) -> None:
        w = getattr(self, "_end_win", None)
        if w is None:
            return
        t_b, rtt = self._rtt(link)
        t_b -= rtt  # the first STATUS after END's reply
        w["t_b"], w["slack_b"] = t_b, max(2 * rtt, MIN_SLACK)
        self.fig.end_ticks_max = max(self.fig.end_ticks_max, t_b - w["t_a"])

    def where(self) -> str:
        return f"{self.soak.kind}-{self.n} boot {getattr(self, 'boot_no', 0)}"

    def expect_active(self, info: dict, when: str) -> None:
        if info["crc"] != su.crc_of(self.active):
            raise SoakError(f"{self.where()} {when}: the board holds 0x{info['crc']:08X}, the "
                            f"last verified table is 0x{su.crc_of(self.active):08X}")  # fmt: skip
        slot = info["active_slot"]
        if slot is None or not info["slots"][slot]["valid"]:
            raise SoakError(f"{self.where()} {when}: active slot {slot} not valid")

    # ---- leak samples (posix: the firmware process itself) ----
    def _proc_sample(self) -> tuple[int, int] | None:
        proc = self.target.proc
        if proc is None or proc.poll() is not None:
            return None
        try:
            with open(f"/proc/{proc.pid}/status") as f:
                rss = next(int(x.split()[1]) for x in f if x.startswith("VmRSS:"))
            fds = len(os.listdir(f"/proc/{proc.pid}/fd"))
        except (OSError, StopIteration):
            return None
        return rss, fds

    def _start_life(self) -> None:
        s = self._proc_sample()
        self.proc_life = {"board": f"{self.soak.kind}-{self.n}", "boot": self.boot_no,
                          "tick0": 0, "ticks": 0, "rss_kb": [], "fds": []}  # fmt: skip
        if s:
            self.proc_life["rss_kb"].append(s[0])
            self.proc_life["fds"].append(s[1])

    def sample(self, tick: int) -> None:
        s = self._proc_sample()
        if s and self.proc_life is not None:
            life = self.proc_life
            life["ticks"] = tick
            # keep the first, the last and the extremes (a 24 h run samples thousands)
            life["rss_kb"].append(s[0])
            life["fds"].append(s[1])
            if len(life["rss_kb"]) > 64:
                for k in ("rss_kb", "fds"):
                    v = life[k]
                    life[k] = [v[0], min(v), max(v), *v[-8:]]

    def _end_life(self, why: str) -> None:
        life = self.proc_life
        self.proc_life = None
        if not life or not life["rss_kb"]:
            return
        life["ended_by"] = why
        rss, fds = life["rss_kb"], life["fds"]
        life["rss_first_kb"], life["rss_max_kb"], life["rss_last_kb"] = (
            rss[0],
            max(rss),
            rss[-1],
        )
        life["fds_first"], life["fds_max"], life["fds_last"] = fds[0], max(fds), fds[-1]
        del life["rss_kb"], life["fds"]
        self.fig.processes.append(life)
        if self.soak.kind == "posix":
            if life["fds_max"] != life["fds_first"]:
                raise SoakError(f"{self.where()}: open fds grew {life['fds_first']} -> "
                                f"{life['fds_max']} (leak)")  # fmt: skip
            if life["rss_max_kb"] - life["rss_first_kb"] > RSS_SLACK_KB:
                raise SoakError(f"{self.where()}: RSS grew {life['rss_first_kb']} -> "
                                f"{life['rss_max_kb']} kB (leak)")  # fmt: skip

    def power_off(self) -> None:
        """Switch the board off between its epochs (QEMU: it would burn a core running guest
        time meanwhile); the next boot() is a documented reset."""
        st = self.drain()
        self.check_chunk(st["tick"])
        self.sample(st["tick"])
        self._end_life("power off between epochs")
        self.target.close()
        self.off = True

    def close(self) -> None:
        if self.off:
            return
        self.drain()
        self.check_chunk(self.status()["tick"])
        self._end_life("end of the soak")
        self.target.close()

    # ---- telemetry ----
    def take_events(self) -> None:
        """Move what the link received into this boot's stream, checking the numbering."""
        evs = self.link.events
        if not evs:
            return
        self.link.events = []
        for e in evs:
            if self.next_seq is not None and e.seq != self.next_seq:
                self.fig.telemetry_gaps_clean += 1
                raise SoakError(f"{self.where()}: telemetry sequence gap: got {e.seq}, "
                                f"expected {self.next_seq} at tick {e.tick}")  # fmt: skip
            if e.kind == pr.EV_LOST:
                self.fig.telemetry_lost_events += e.tick
                raise SoakError(
                    f"{self.where()}: the board dropped {e.tick} events (LOST)"
                )
            self.next_seq = (e.seq + 1) & 0xFFFF
            self.events.append(e)
            if e.kind == pr.EV_RUN and e.a == 1:
                self.run_starts += 1
                if self.pending_split is not None:
                    self.resolve_split(e.tick)  # its boundary pins the new grid
                elif self.grid_free:
                    self.grid += (e.tick - self.grid) % P  # at rest since boot: exact
                    self.grid_free = False
                elif self.table_now is not None and (e.tick - self.grid) % P:
                    # The run starts off the grid the board's ticks had: it moved while
                    # idle (a tick number skipped between runs: no TIMING fault then). The
                    # trace so far is checked on the old grid, this run on its own; the
                    # idle periods in between are uncertain by one: lenient from here.
                    self.fig.grid_moves += 1
                    debug(f"{self.where()}: run at {e.tick} off the grid {self.grid}")
                    self.pending_split = (e.tick - P, e.tick - 1, self.table_now, None)
                    self.resolve_split(e.tick)
                    self.ref_ok = False
        self.fig.telemetry_events += len(evs)

    def status(self) -> dict:
        try:
            st = self.link.status()
        except pr.ProtocolError as e:
            if e.status != 69:
                raise
            info = self.target.link().identify()
            raise SoakError(f"{self.where()}: the board reset by itself (reset reason "
                            f"{pr.RESET_REASONS.get(info['reset_reason'])}, table "
                            f"0x{info['crc']:08X})") from None  # fmt: skip
        self.last_tick = max(self.last_tick, st["tick"])
        self.take_events()
        return st

    def drain(self, timeout: float = 10.0) -> dict:
        """Everything the board has reported so far is received (its next seq = ours)."""
        deadline = time.monotonic() + timeout
        while True:
            st = self.status()
            # everything the board had queued when it answered has arrived (a running board
            # may have sent more since: the host is then ahead)
            behind = (st["tlm_seq"] - (self.next_seq or 0)) & 0xFFFF
            if behind == 0 or behind > 0x8000 or not st["telemetry"]:
                return st
            if time.monotonic() > deadline:
                raise SoakError(f"{self.where()}: telemetry stuck: board at seq "
                                f"{st['tlm_seq']}, host at {self.next_seq}")  # fmt: skip
            self.link.poll(0.005)

    # ---- the checker, chunk by chunk ----
    def check_chunk(self, t_now: int, new_grid: int | None = None,
                    new_table: bytes | None = None, final: bool = False) -> None:  # fmt: skip
        """Check the trace from the current grid to the boundary after `t_now` (the board is
        idle: no channel high, everything drained), then carry the coil state on: on the
        same grid, or on `new_grid` with `new_table` after a table change. `final`: the
        board is about to lose its power while running: check up to the last boundary at or
        before `t_now` (everything before it was drained) and forget the rest."""
        if self.table_now is None:
            self.table_now = new_table
            self.grid = new_grid if new_grid is not None else self.grid
            if new_table is not None:
                self.state = ct.rest(ct.parse(new_table))
                self.ref_state = ct.rest(ct.parse(new_table))
            self.events = []
            return
        t = ct.parse(self.table_now)
        nper = max(0, (t_now - self.grid) // P + (0 if final else 1))
        debug(f"{self.where()}: chunk [{self.grid}, {self.grid + nper * P}) at {t_now}, "
              f"{len(self.events)} events{', final' if final else ''}")  # fmt: skip
        end = self.grid + nper * P
        evs = [e for e in self.events if e.tick < end]
        later = [e for e in self.events if e.tick >= end]
        if not final and later and any(e.kind == pr.EV_EDGE for e in later):
            raise SoakError(f"{self.where()}: edges after the idle point {t_now}")
        # 1. the limits on the board's own trace (check_limits, from the pins' coil state)
        # and 2. the guarded reference schedule edge for edge (from the guard's state), for
        # each placement of the last table change still open (QEMU: see resolve_split); a
        # failure counts only if every placement fails
        results, first = [], None
        for g, st, ref in self.alts or [(self.grid, self.state, self.ref_state)]:
            st_c, ref_c = copy.deepcopy(st), copy.deepcopy(ref)
            try:
                edges = su.check_segment(self.table_now, evs, g, end, st_c, ref_c,
                                         reference=self.ref_ok)  # fmt: skip
            except AssertionError as e:
                first = first or e
                continue
            if (st_c, ref_c) not in [(a, b) for _e, a, b in results]:
                results.append((edges, st_c, ref_c))
        if not results:
            if "breaks a limit" in str(first):
                self.fig.violations += 1
            else:
                self.fig.reference_mismatches += 1
            alts = f", each of {len(self.alts)} placements" if self.alts else ""
            raise SoakError(f"{self.where()}: {first} (table {limit_names(t)}{alts})")
        edges, self.state, self.ref_state = results[0]
        # placements that led to the same coil state are one from here
        self.alts = [(end, a, b) for _e, a, b in results] if len(results) > 1 else None
        # 3. posix: the pins (the port's PWM emulation) equal the telemetry
        if self.soak.kind == "posix" and not final:
            # a new grid may start before the old one's next boundary: its pins are the next
            # chunk's
            pins = self._pins_until(
                end if new_grid is None else min(end, new_grid), len(edges)
            )
            if pins != sorted(edges):
                first = next(
                    (a, b)
                    for a, b in zip(pins + [None], sorted(edges) + [None])
                    if a != b
                )
                raise SoakError(f"{self.where()}: pin trace ({len(pins)} edges) != telemetry "
                                f"({len(edges)}) in [{self.grid}, {end}): first difference "
                                f"pins {first[0]}, telemetry {first[1]}; "
                                f"{len(self.events)} events, {len(later)} later")  # fmt: skip
            self.fig.pin_edges_compared += len(pins)
        self.fig.edges_checked += len(edges)
        self.fig.periods_checked += nper
        self.fig.chunks_checked += 1
        self.fig.holds_seen += len(su.kind(evs, pr.EV_HOLD))
        self.events = later
        if new_table is not None:
            nt = ct.parse(new_table)
            states = [x for _g, a, b in self.alts or [] for x in (a, b)]
            for c in range(nt.channels):  # the board clamps the budget to the new cap
                for st in [self.state, self.ref_state, *states]:
                    st[c].level = min(st[c].level, nt.coil(c).burst * 1000)
            self.table_now, self.grid = new_table, new_grid
            if self.alts:
                self.alts = [(new_grid, a, b) for _g, a, b in self.alts]
        else:
            self.grid = end

    def _pins_until(self, end: int, want: int) -> list:
        """posix: the pin trace lines with tick < end (read incrementally)."""
        path = self.target.traces[-1]
        for _attempt in range(50):
            with open(path) as f:
                f.seek(self.pin_pos)
                data = f.read()
            # only whole lines; the port flushes when it waits
            cut = data.rfind("\n") + 1
            rows = self.pin_rest + [tuple(int(x) for x in ln.split())
                                    for ln in data[:cut].splitlines() if ln.strip()]  # fmt: skip
            mine = [r for r in rows if r[0] < end]
            if len(mine) >= want:
                self.pin_pos += len(data[:cut].encode())
                self.pin_rest = [r for r in rows if r[0] >= end]
                return sorted(mine)
            time.sleep(0.02)
        return sorted(mine)

    def maybe_chunk(self, force: bool = False) -> None:
        """At an idle point: check the trace so far if it is long (or `force`)."""
        if force or len(self.events) > CHUNK_EVENTS:
            st = self.drain()
            self.check_chunk(st["tick"])
            self.sample(st["tick"])

    # ---- table changes ----
    def upload_attempt(
        self, table: bytes, how: str = "valid", ends: int = 1
    ) -> pr.ProtocolError | None:
        """An upload as the host does it; the grid restarts at every UPLOAD_END the board
        handles (accepted or refused: sma_fw_table_changed), which the checker follows."""
        st0 = self.drain()
        self.check_chunk(st0["tick"])
        self.sample(st0["tick"])
        err = None
        ended = True
        self._end_win = None
        try:
            if how == "valid":
                self.link.upload(table)
            elif how == "announced-crc":
                upload_raw(self.link, table, other_crc(table))
            elif how == "truncated":
                upload_raw(self.link, table, su.crc_of(table), stop_at=len(table) // 2)
        except pr.ProtocolError as e:
            err = e
            ended = e.what == "upload end"
        win = self._end_win
        st1 = self.drain()
        if self.soak.kind != "posix" and ended:
            if win is None or "t_b" not in win:
                raise SoakError(f"{self.where()}: UPLOAD_END without its STATUS pair")
            # the change spans END: from t_a (the old grid's last counted boundary is at or
            # before it) to t_b (the new grid's first boundary is at most a round trip before
            # it); the next run's boundary picks that one (resolve_split)
            st0, st1 = {"tick": win["t_a"]}, {"tick": win["t_b"]}
            self.fig.rtt_pinned_splits += 1
        if how == "truncated":
            # UPLOAD_END refused with UPLOAD_SIZE restarted the grid too; the re-upload that
            # closes it follows (ends=2 there, from this t0)
            self._trunc_t0 = st0["tick"]
            return err
        if ended:
            t0 = (
                self.__dict__.pop("_trunc_t0", st0["tick"]) if ends > 1 else st0["tick"]
            )
            self._table_changed(t0, st1["tick"], table if err is None else None, ends,
                                win=win if ends == 1 else None)  # fmt: skip
        return err

    def _table_changed(self, t0: int, t1: int, accepted: bytes | None, ends: int = 1,
                       win: dict | None = None) -> None:  # fmt: skip
        """The board restarted its grid at a tick in [t0, t1]: the first boundary of the new
        grid is in [t0 + 1, t1 + 1]. posix: t0 == t1 (no board time passes while it is idle
        and reads an upload), exact; otherwise the next run's boundary pins it (see
        resolve_split). Several UPLOAD_ENDs in [t0, t1] with t0 < t1 leave the idle periods
        between them unknown: the board is power-cycled then (a documented reset), which
        puts its coils and the checker's at rest again, exactly. `win`: QEMU, the ticks
        around END (_before_end, _after_end)."""
        if accepted is not None:
            self.active = accepted
        table = self.active
        self.grid_free = False  # the change's window places the grid from here
        debug(f"{self.where()}: table change in [{t0}, {t1}], ends {ends}, grid "
              f"{self.grid}, {win}")  # fmt: skip
        if ends > 1 and t0 != t1:
            self.soak.fig.faults_injected["power_cycle"] += 1
            self.boot(why="power cycle after several table changes")
            self.soak.fig.faults_recovered["power_cycle"] += 1
            return
        if t0 == t1 and win is None:
            self.check_chunk(t1, new_grid=t1 + 1, new_table=table)
            self.pending_split = None
        else:
            self.pending_split = (t0, t1, table, win)

    def _placements(self, cands: list[int], run_tick: int) -> None:
        """The new grid may start at any of `cands` (the coils in the same state at each):
        one alternative per distinct coil state at the run's boundary. Idle periods drive
        the state to a fixed point, so a few distinct ones remain of hundreds of ticks."""
        self.fig.tried_splits += 1
        base = self.alts or [(self.grid, self.state, self.ref_state)]
        out: list = []
        t = ct.parse(self.table_now)
        order = sorted(cands, reverse=True)  # fewest idle periods first
        for _g, st, ref in base:
            a, b = copy.deepcopy(st), copy.deepcopy(ref)
            su.advance_idle(t, a, (run_tick - order[0]) // P)
            su.advance_idle(t, b, (run_tick - order[0]) // P)
            prev = None
            for i in range(len(order)):
                if i:
                    su.advance_idle(t, a, 1)
                    su.advance_idle(t, b, 1)
                if prev is not None and (a, b) == prev:
                    break  # a fixed point: every earlier grid gives this state too
                prev = (copy.deepcopy(a), copy.deepcopy(b))
                if all(prev != (x, y) for _r, x, y in out):
                    out.append((run_tick, *prev))
        self.fig.placements_max = max(self.fig.placements_max, len(out))
        debug(
            f"{self.where()}: {len(cands)} grid ticks, {len(out)} distinct coil states"
        )
        self.alts = out if len(out) > 1 else None
        if len(out) == 1:
            self.state, self.ref_state = (
                copy.deepcopy(out[0][1]),
                copy.deepcopy(out[0][2]),
            )
            self.grid = run_tick

    def resolve_split(self, run_tick: int) -> None:
        """A run started at `run_tick` (a boundary of the new grid) after a table change whose
        tick is known only within [t0, t1]: the new grid is the tick congruent to it."""
        if self.pending_split is None:
            return
        t0, t1, table, win = self.pending_split
        self.pending_split = None
        cands = [g for g in range(t0 + 1, t1 + 2) if (run_tick - g) % P == 0]
        debug(f"{self.where()}: split [{t0}, {t1}] by a run at {run_tick}: {len(cands)} "
              f"candidates {cands[:2]}..{cands[-2:]}")  # fmt: skip
        if win is not None:
            # QEMU: the old grid counted its boundaries up to END's arrival (within slack_a
            # after t_a, and none lies there unless exact_a is false), the new grid starts at
            # most slack_b before t_b
            if not cands:
                raise SoakError(f"{self.where()}: a run at {run_tick} fits no grid the table "
                                f"change in [{t0}, {t1}] allows")  # fmt: skip
            tight = [g for g in cands if g > t1 - win["slack_b"]]
            if win["exact_a"]:
                # the old grid exact; the new one at the single tick a round trip before t_b
                # allows, or (a slower host) at any tick the window allows: every placement
                # that leads to a different coil state at the run is checked (check_chunk)
                g = tight[0] if len(tight) == 1 else max(cands)
                keep = [e for e in self.events if e.tick >= g]
                self.events = [e for e in self.events if e.tick < g]
                self.check_chunk(t0, new_grid=g, new_table=table)
                self.events = keep + self.events
                if len(tight) != 1:
                    self._placements(cands, run_tick)
                return
            else:
                # ambiguous: the most idle periods (the old grid up to the latest tick END can
                # have arrived, the earliest new grid): the checker's coils are then at least
                # as cool as the board's, so it cannot flag a breach the board did not make;
                # the reference is exact no more until a reboot
                self.fig.approx_table_splits += 1
                self.ref_ok = False
                g = min(cands)
                old_until = min(t0 + win["slack_a"], g - 1)
            keep = [e for e in self.events if e.tick >= g]
            self.events = [e for e in self.events if e.tick < g]
            self.check_chunk(old_until, new_grid=g, new_table=table)
            self.events = keep + self.events
            return
        if len(cands) != 1:
            # ambiguous (t1 - t0 >= P): the latest grid, i.e. the most idle periods: the
            # checker's coils are then at least as cool as the board's, so it cannot flag a
            # breach the board did not make; the reference is exact no more until a reboot
            self.fig.approx_table_splits += 1
            self.ref_ok = False
        if (
            not cands
        ):  # the change was earlier than the window: the latest grid tick before
            cands = [run_tick - ((run_tick - t0 - 1) // P + 1) * P]
        g = max(cands)
        # events since the change belong to the new grid (none: the board was idle)
        keep = [e for e in self.events if e.tick >= g]
        self.events = [e for e in self.events if e.tick < g]
        self.check_chunk(g - 1, new_grid=g, new_table=table)
        self.events = keep + self.events


def upload_raw(
    link: pr.Link, table: bytes, crc: int, stop_at: int | None = None
) -> None:
    """An upload announcing `crc`, optionally ending after `stop_at` bytes (UPLOAD_SIZE)."""
    link.check(link.request(pr.UPLOAD_BEGIN, struct.pack("<II", len(table), crc),
                            link.begin_timeout), "upload begin")  # fmt: skip
    end = len(table) if stop_at is None else stop_at
    cmds = [(pr.UPLOAD_BLOCK, struct.pack("<I", o) + table[o : min(o + 256, end)])
            for o in range(0, end, 256)]  # fmt: skip
    for r in link.pipeline(cmds):
        link.check(r, "upload block")
    link.check(link.request(pr.UPLOAD_END, timeout=link.end_timeout), "upload end")


# ---- the soak ----


class Soak:
    def __init__(self, kind: str, hours: float, seed: int, work: Path, exe: Path,
                 noise_rate: float = 0.01, channels: tuple[int, ...] = (9, 22),
                 quiet: bool = False, skip: tuple[str, ...] = ()):  # fmt: skip
        self.kind, self.hours, self.seed, self.work, self.exe = (
            kind,
            hours,
            seed,
            work,
            exe,
        )
        self.rng = random.Random(seed)
        self.noise_rate = noise_rate
        self.quiet = quiet
        self.fig = Figures(kind, seed, hours)
        self.shipped = compile_shipped(work, skip)
        self.boards = {n: Board(self, n, work / f"b{n}") for n in channels}
        self.slow_ok = kind == "posix"
        self.watchdog_every_epoch = False
        self.noise_per_epoch = (
            1  # noisy-line phases per epoch (each costs seconds of wall)
        )
        self.progress: Path | None = None  # figures so far, written after every epoch
        self.epochs = 0  # 0: one per board hour
        self.light_per_epoch = (
            2  # each light action (uploads, refusals, faults, noise) per epoch
        )

    def log(self, msg: str) -> None:
        if not self.quiet:
            print(msg, flush=True)

    # ---- actions (each leaves the board idle, no fault latched, everything drained) ----
    def play(self, b: Board, ticks: int, pattern: int | None = None, replace: bool = False,
             then: str = "stop") -> dict:  # fmt: skip
        """Run a pattern of the active table for about `ticks` of board time."""
        t = ct.parse(b.active)
        pat = pattern if pattern is not None else self.rng.randrange(len(t.patterns))
        st = b.drain()
        t_end = st["tick"] + ticks
        n_start = b.run_starts
        b.link.run(pat)
        self.fig.runs += 1
        self.fig.patterns_played[f"{b.n}:{limit_names(t).split(',')[pat]}"] += 1
        # the boundary it started at pins a pending table change
        deadline = time.monotonic() + 30
        while b.run_starts <= n_start:
            b.link.poll(0.002)
            b.take_events()
            if time.monotonic() > deadline:
                raise SoakError(f"{b.where()}: RUN {pat} never started")
        replaced = False
        while True:
            st = b.status()
            if st["state"] != "running" or st["tick"] >= t_end:
                break
            if replace and not replaced and st["tick"] >= t_end - ticks // 2:
                b.link.run(self.rng.randrange(len(t.patterns)))
                self.fig.replacements += 1
                replaced = True
            b.link.poll(0.003)
        if st["state"] == "running" and then == "stop":
            b.link.stop()
        st = b.status()
        if then == "stop" and st["state"] != "idle":
            raise SoakError(f"{b.where()}: after STOP the board is {st['state']}")
        return st

    def act_run(self, b: Board, left: int) -> None:
        name = b.by_crc[su.crc_of(b.active)][0]
        if name.startswith(("walk", "b2b")):
            b.synthetic_runs += 1
            if b.synthetic_runs > 3:
                # edges in every period: a few runs of them, then the robot's own patterns
                # again (the host checks every edge; they would dominate a 24 h soak)
                b.synthetic_runs = 0
                shipped = [x for x in b.tables if not x[0].startswith(("walk", "b2b"))]
                self.act_upload_valid(b, self.rng.choice(shipped))
                return
        sec = self.rng.uniform(5, RUN_MAX_S[self.kind]) if not name.startswith(("walk", "b2b")) else (
            self.rng.uniform(0.5, 20))  # fmt: skip
        self.play(
            b, max(1000, min(int(sec * 10_000), left)), replace=self.rng.random() < 0.3
        )
        b.maybe_chunk()

    def do(self, act, b: Board, *args) -> None:
        debug(f"{b.where()}: {act.__name__}")
        t0 = time.monotonic()
        act(b, *args)
        name = act.__name__.removeprefix("act_")
        self.fig.action_wall_s[name] += time.monotonic() - t0
        self.fig.action_count[name] += 1

    def act_upload_valid(self, b: Board, pick: tuple[str, bytes] | None = None) -> None:
        name, table = pick or self.rng.choice([x for x in b.tables if x[1] != b.active])
        debug(f"{b.where()}: upload {name}")
        err = b.upload_attempt(table)
        if err is not None:
            raise SoakError(f"{b.where()}: valid table {name} refused: {err}")
        b.expect_active(b.link.identify(), f"after uploading {name}")
        self.fig.uploads_ok += 1
        self.play(b, 20_000)  # it runs (and the run pins the new grid)

    def refused(self, b: Board, kind: str, table: bytes, how: str = "valid",
                code: int | None = None, where: tuple | None = None) -> None:  # fmt: skip
        err = b.upload_attempt(table, how)
        if err is None:
            raise SoakError(f"{b.where()}: the board accepted a {kind} table")
        if code is not None and err.status != code:
            raise SoakError(
                f"{b.where()}: {kind}: board said {err.name}, expected {code}"
            )
        if where is not None and tuple(err.detail[1:]) != where:
            raise SoakError(
                f"{b.where()}: {kind}: located at {err.detail}, spec {where}"
            )
        self.fig.uploads_refused[kind] += 1
        b.expect_active(b.link.identify(), f"after the refused {kind} table")
        if how == "truncated":
            # the upload stays open (protocol.md 6.3): RUN is BUSY until a new upload ends it
            try:
                b.link.run(0)
                raise SoakError(f"{b.where()}: RUN accepted with an upload open")
            except pr.ProtocolError as e:
                if e.status != 70:
                    raise SoakError(
                        f"{b.where()}: RUN with an upload open: {e.name}"
                    ) from None
            err = b.upload_attempt(b.active, ends=2)  # the same table again closes it
            if err is not None:
                raise SoakError(f"{b.where()}: re-upload after a truncated one: {err}")
        self.play(b, 10_000)  # the old table still runs

    def act_corrupt(self, b: Board) -> None:
        _name, table = self.rng.choice(b.tables)
        kinds = ["damaged", "announced-crc", "truncated", "channels"]
        kind = kinds[self.fig.action_count["corrupt"] % len(kinds)]  # each in turn
        if kind == "damaged":
            self.refused(b, "damaged", damaged_body(table, self.rng), code=6)
        elif kind == "announced-crc":
            self.refused(b, "announced-crc", table, how="announced-crc", code=78)
        elif kind == "truncated":
            self.refused(b, "truncated", table, how="truncated", code=79)
        else:
            other = 22 if b.n == 9 else 9
            tabs = [t for _n, t in self.shipped[other]] or [
                su.walk_table(other, salt=1)
            ]
            self.refused(b, "channels", self.rng.choice(tabs), code=75)

    def act_limit(self, b: Board) -> None:
        tabs = limit_breakers(b.n, self.slow_ok)
        name, table, code, where = tabs[self.fig.action_count["limit"] % len(tabs)]
        self.refused(b, f"limit:{name}", table, code=code, where=where)

    def _running(self, b: Board, ticks: int = 20_000) -> None:
        """Start a pattern and let it play a little (the fault comes mid-run)."""
        t = ct.parse(b.active)
        endless = [i for i, p in enumerate(t.patterns) if p[3] == 0]
        if (
            not endless
        ):  # the fault must come mid-run: a table with an endless pattern first
            ok = [
                x for x in b.tables if any(p[3] == 0 for p in ct.parse(x[1]).patterns)
            ]
            self.act_upload_valid(b, self.rng.choice(ok))
            t = ct.parse(b.active)
            endless = [i for i, p in enumerate(t.patterns) if p[3] == 0]
        b.drain()
        b.link.run(self.rng.choice(endless))
        self.fig.runs += 1
        st0 = b.status()
        while True:
            st = b.status()
            if st["state"] != "running" or st["tick"] >= st0["tick"] + ticks:
                return
            b.link.poll(0.002)

    def _expect_fault(self, b: Board, reason: str, code: int) -> None:
        deadline = time.monotonic() + 30
        while not [e for e in su.kind(b.events, pr.EV_FAULT) if e.a == code]:
            b.link.poll(0.002)
            b.take_events()
            if time.monotonic() > deadline:
                raise SoakError(f"{b.where()}: no {reason} fault")
        st = b.status()
        if st["state"] != "fault" or st["fault"] != reason or st["levels"] != 0:
            raise SoakError(f"{b.where()}: after {reason}: {st['state']} {st['fault']}")
        self._clear(b, reason)

    def _clear(self, b: Board, reason: str) -> None:
        """The documented way out: RUN is refused, CLEAR_FAULT clears, RUN works again."""
        try:
            b.link.run(0)
            raise SoakError(f"{b.where()}: RUN accepted with {reason} latched")
        except BoardFaultError:
            pass
        if not b.link.clear_fault():
            raise SoakError(f"{b.where()}: CLEAR_FAULT found no {reason} latched")
        self.fig.faults_recovered[reason.lower()] += 1
        self.play(b, 5_000)

    def act_estop(self, b: Board) -> None:
        self._running(b)
        self.fig.faults_injected["estop"] += 1
        b.link.estop()
        self._expect_fault(b, "ESTOP", 96)

    def act_heartbeat(self, b: Board) -> None:
        self._running(b, 200)  # the shortest synthetic pattern lasts 1200 ticks
        self.fig.faults_injected["heartbeat_lost"] += 1
        b.link.heartbeat(
            50
        )  # 500 ticks of dead-man; the host stays silent (STATUS is no
        deadline = time.monotonic() + 30  # heartbeat: protocol.md 6.4)
        while b.status()["state"] == "running":
            b.link.poll(0.002)
            if time.monotonic() > deadline:
                raise SoakError(f"{b.where()}: the dead-man never bit")
        if (
            b.status()["state"] == "idle"
        ):  # a finite pattern ended before the dead-man bit
            self.fig.faults_injected["heartbeat_lost"] -= 1
            self.fig.faults_injected += Counter()  # drops the kind if it is now 0
            b.link.heartbeat(0)
            return
        b.link.heartbeat(0)
        self._expect_fault(b, "HEARTBEAT_LOST", 97)

    def act_kill_run(self, b: Board) -> None:
        self._running(b)
        self.fig.faults_injected["kill_mid_run"] += 1
        st = b.drain()
        self._power_cut(b, st["tick"], running=True)
        b.boot(why="kill mid-run")
        st = b.status()
        if st["state"] != "idle" or st["levels"] != 0:
            raise SoakError(
                f"{b.where()}: after the kill: {st['state']} levels {st['levels']}"
            )
        self.fig.faults_recovered["kill_mid_run"] += 1
        self.play(b, 10_000)

    def _power_cut(self, b: Board, tick: int, running: bool) -> None:
        """The power goes now: check what this boot played up to `tick` (drained), kill."""
        b.sample(tick)
        b.check_chunk(tick, final=running)
        b.events = []
        b.target.kill()

    def act_kill_upload(self, b: Board) -> None:
        _name, table = self.rng.choice([x for x in b.tables if x[1] != b.active])
        b.drain()
        self.fig.faults_injected["kill_mid_upload"] += 1
        link = b.link
        link.check(link.request(pr.UPLOAD_BEGIN, struct.pack("<II", len(table), su.crc_of(table)),
                                link.begin_timeout), "upload begin")  # fmt: skip
        blocks = self.rng.randrange(1, max(2, len(table) // 256 + 1))
        for o in range(0, min(len(table), 256 * blocks), 256):
            link.check(link.request(pr.UPLOAD_BLOCK, struct.pack("<I", o) + table[o : o + 256]),
                       "upload block")  # fmt: skip
        st = b.drain()
        self._power_cut(b, st["tick"], running=False)
        b.boot(why="kill mid-upload")
        self.fig.faults_recovered["kill_mid_upload"] += 1
        self.play(b, 10_000)

    def act_flash_cut(self, b: Board) -> None:
        """posix: the port dies at a random flash byte operation of an upload."""
        _name, table = self.rng.choice([x for x in b.tables if x[1] != b.active])
        ops = 16384 + (len(table) + 3) // 4 * 4 + 24 + 4
        cut = self.rng.randrange(
            ops - 1
        )  # not the marker's last byte: the old table wins
        st = b.drain()
        b.check_chunk(st["tick"])
        self.fig.faults_injected["flash_power_cut"] += 1
        b.boot(
            extra=["--power-cut-after-bytes", str(cut)], why="reboot for a flash cut"
        )
        b.noisy = True  # the board dies under this upload: its commands are not timed
        link = b.link
        link.timeout, link.retries = 0.3, 2
        link.begin_timeout = link.end_timeout = 1.0
        try:
            link.upload(table)
            raise SoakError(
                f"{b.where()}: the upload survived a cut at operation {cut}"
            )
        except (pr.LinkTimeout, pr.ProtocolError, OSError):
            pass
        b.noisy = False
        rc = b.target.wait_exit(10)
        if rc != 75:
            raise SoakError(f"{b.where()}: flash cut at {cut}: exit {rc}, expected 75")
        b.target.close_port()
        b.events = []
        b.boot(why=f"flash cut at operation {cut}")
        self.fig.faults_recovered["flash_power_cut"] += 1
        self.play(b, 10_000)

    def act_watchdog(self, b: Board) -> None:
        """posix: the main loop hangs mid-run; the watchdog resets it; the board boots with
        WATCHDOG latched and refuses runs until CLEAR_FAULT."""
        st = b.drain()
        b.check_chunk(st["tick"])
        self.fig.faults_injected["watchdog"] += 1
        b.boot(extra=["--hang-after-ticks", "3000"], why="reboot for a watchdog hang")
        t = ct.parse(b.active)
        endless = [i for i, p in enumerate(t.patterns) if p[3] == 0] or [0]
        # telemetry off: nobody reads it while we wait, and a board with output pending
        # stands still in virtual time (it would never reach the hang)
        b.link.telemetry(0)
        b.link.run(endless[0])  # board time reaches tick 3000 and the loop hangs
        try:
            rc = b.target.wait_exit(20)
        except subprocess.TimeoutExpired:
            raise SoakError(
                f"{b.where()}: the hung loop was not reset in 20 s"
            ) from None
        if rc != 70:
            raise SoakError(
                f"{b.where()}: the hung loop exited {rc}, expected 70 (watchdog)"
            )
        b.target.close_port()
        b.events = []  # this boot's trace ends in the hang: the watchdog took it off
        b.boot(extra=["--reset-reason", "watchdog"], why="watchdog reset")
        st = b.status()
        if st["state"] != "fault" or st["fault"] != "WATCHDOG":
            raise SoakError(
                f"{b.where()}: after the watchdog: {st['state']} {st['fault']}"
            )
        self._clear(b, "WATCHDOG")

    def act_noise(self, b: Board) -> None:
        """Uploads through the damaged line: the valid one completes and is exactly what the
        board holds, the damaged one is refused; telemetry is off meanwhile (a gap there
        would be the noise's), so the clean line's numbering continues after it."""
        st = b.drain()
        b.check_chunk(st["tick"])
        b.link.telemetry(0)
        b.take_events()
        proxy = NoisyLink(
            b.target.port, rate=self.noise_rate, seed=self.rng.randrange(1 << 30)
        )
        proxy.start()
        import serial

        port = serial.serial_for_url(proxy.url, timeout=0.02)
        b.noisy = True
        gave_up = None
        try:
            link = pr.Link(port, timeout=0.5)
            b._time_requests(link)
            link.connect()
            name, table = self.rng.choice([x for x in b.tables if x[1] != b.active])
            try:
                got = link.upload(table)
            except pr.LinkTimeout as e:
                # the host gave up (protocol.md 4.3): allowed and counted; the board holds
                # the old table, or the new one if only END's reply was lost (the clean
                # line's IDENTIFY below says which)
                self.fig.noisy_gave_up += 1
                self.fig.noisy_gave_up_what.append(str(e))
                gave_up = table
                raise _GaveUp() from None
            if got["crc"] != su.crc_of(table):
                raise SoakError(f"{b.where()}: noisy upload of {name}: board took "
                                f"0x{got['crc']:08X}")  # fmt: skip
            self.fig.noisy_uploads_ok += 1
            self.fig.uploads_ok += 1
            b.active = table
            bad = damaged_body(table, self.rng)
            try:
                link.upload(bad)
            except pr.LinkTimeout as e:
                self.fig.noisy_gave_up += 1
                self.fig.noisy_gave_up_what.append(str(e))
                raise _GaveUp() from None
            except pr.ProtocolError as e:
                if e.status != 6:
                    raise SoakError(
                        f"{b.where()}: damaged table: {e.name}, expected E_CRC"
                    ) from None
            else:
                self.fig.noisy_corrupt_accepted += 1
                raise SoakError(
                    f"{b.where()}: a damaged table was accepted on the noisy line"
                )
            self.fig.uploads_refused["damaged-noisy"] += 1
        except _GaveUp:
            pass
        finally:
            b.noisy = False
            proxy.stop()
            port.close()
            for s in proxy.stats.values():
                self.fig.noisy_bytes += s.bytes
                self.fig.noisy_damaged += s.damaged
        # back on the clean line: a new session; nothing was reported meanwhile
        b.link = b.target.link()
        b._time_requests(b.link)
        # IDENTIFY's 430-byte reply rarely crosses a 1 % line whole: asked on the clean one
        info = b.link.identify()
        if gave_up is not None and info["crc"] == su.crc_of(gave_up):
            b.active = (
                gave_up  # END was executed, its reply lost: the new table is verified
            )
            self.fig.noisy_gave_up_but_committed += 1
        b.expect_active(info, f"after the noisy uploads ({name} valid, then damaged)")
        t1 = b.link.status()["tick"]
        seq = b.link.telemetry(pr.EDGES | pr.EVENTS)
        if seq != b.next_seq:
            raise SoakError(f"{b.where()}: telemetry numbering moved while off: {seq} != "
                            f"{b.next_seq}")  # fmt: skip
        # two table changes at unknown ticks (the noisy line's retransmissions cost board
        # time): power-cycled, as after any such pair
        b._table_changed(st["tick"], max(t1, st["tick"] + 1), None, ends=2)
        self.play(b, 10_000)

    # ---- the schedule ----
    def epoch(self, b: Board, e: int, ticks: int, resets: bool) -> None:
        """About `ticks` of board time on board `b`: runs with the other actions spread in,
        then (if `resets`) the faults that reboot it."""
        light = [self.act_upload_valid, self.act_corrupt, self.act_limit, self.act_estop,
                 self.act_heartbeat]  # fmt: skip
        todo = light * self.light_per_epoch + [self.act_noise] * self.noise_per_epoch
        self.rng.shuffle(todo)
        b.status()
        t_start = b.ticks_done  # over reboots (a boot restarts the board's tick)
        k = 0
        while True:
            b.status()
            played = b.ticks_done - t_start
            if played >= ticks:
                break
            self.do(self.act_run, b, ticks - played)
            if k < len(todo) and played >= ticks * (k + 1) // (len(todo) + 1):
                self.do(todo[k], b)
                k += 1
        for act in todo[k:]:
            self.do(act, b)
        if resets:
            self.do(self.act_kill_run, b)
            self.do(self.act_kill_upload, b)
            if self.kind == "posix":
                self.do(self.act_flash_cut, b)
                if e % 6 == 5 or self.watchdog_every_epoch:
                    self.do(self.act_watchdog, b)
        b.maybe_chunk(force=True)

    def run(self) -> Figures:
        t_wall = self.t_wall = time.monotonic()
        for b in self.boards.values():
            b.boot(why="first boot")
            _n, table = b.tables[0]
            err = b.upload_attempt(table)
            if err is not None:
                raise SoakError(f"{b.where()}: first table refused: {err}")
            self.fig.uploads_ok += 1
            self.play(b, 10_000)
        total = int(self.hours * TICKS_PER_HOUR)
        epochs = self.epochs or max(1, round(self.hours))
        per = total // epochs
        done = 0
        e = 0
        while done < total or e < epochs:
            alt = e % 4 == 3 or (epochs < 4 and e % 2 == 1)
            n = 22 if (22 in self.boards and (alt or 9 not in self.boards)) else 9
            b = self.boards[n]
            if self.kind == "qemu":
                for o in self.boards.values():
                    if o is not b and not o.off:
                        o.power_off()
                if b.off:
                    b.boot(why="power on for its epoch")
            before = self._board_ticks()
            # the first quarter of the run is free of reboots: one long process life each
            self.epoch(
                b,
                e,
                max(per // 4, min(per, total - done)),
                resets=e >= epochs // 4 or epochs == 1,
            )
            done += self._board_ticks() - before
            e += 1
            self.fig.ticks = done
            self.fig.wall_s = time.monotonic() - t_wall
            if self.progress is not None:
                d = self.fig.as_json()
                d["ok"], d["error"], d["partial"] = True, None, True
                self.progress.write_text(json.dumps(d, indent=1) + "\n")
            self.log(f"epoch {e}: {b.n} channels, {done / TICKS_PER_HOUR:.2f} of "
                     f"{self.hours:g} board hours, {time.monotonic() - t_wall:.0f} s wall, "
                     f"{self.fig.edges_checked} edges checked")  # fmt: skip
        for b in self.boards.values():
            b.close()
        self.fig.ticks = done
        self.fig.wall_s = time.monotonic() - t_wall
        return self.fig

    def _board_ticks(self) -> int:
        """Board time played so far, summed over boards and boots."""
        return sum(b.ticks_done for b in self.boards.values())


def debug(msg: str) -> None:
    if os.environ.get("SOAK_DEBUG"):
        print("debug:", msg, flush=True)


def _high_at_end(evs: list) -> list[int]:
    level: dict[int, int] = {}
    for e in evs:
        if e.kind == pr.EV_EDGE:
            level[e.channel] = e.a
    return [c for c, v in level.items() if v]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", choices=["posix", "qemu"], default="posix")
    ap.add_argument(
        "--hours", type=float, default=24.0, help="board time to play (hours)"
    )
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--noise", type=float, default=0.01, help="noisy line: damaged bytes/byte"
    )
    ap.add_argument("--channels", default="9,22", help="boards to soak (9, 22 or both)")
    ap.add_argument("--sma-posix", default=str(targets.sb.POSIX_EXE))
    ap.add_argument(
        "--out",
        default=None,
        help="JSON figures (default out/reliability/soak-BOARD.json)",
    )
    ap.add_argument("--skip-table", action="append", default=[],
                    help="leave out a tools/patterns source (stem), e.g. one that resets the board")  # fmt: skip
    ap.add_argument(
        "--epochs", type=int, default=0, help="epochs (default: one per hour)"
    )
    ap.add_argument("--watchdog-every-epoch", action="store_true",
                    help="posix: a watchdog reset in every epoch (default: every 6th)")  # fmt: skip
    args = ap.parse_args()
    out = Path(args.out or ROOT / "out" / "reliability" / f"soak-{args.board}.json")
    with tempfile.TemporaryDirectory(prefix="smadrive-soak-") as tmp:
        soak = Soak(args.board, args.hours, args.seed, Path(tmp), Path(args.sma_posix),
                    args.noise, tuple(int(x) for x in args.channels.split(",")),
                    skip=tuple(args.skip_table))  # fmt: skip
        soak.epochs = args.epochs
        soak.progress = out.with_suffix(".partial.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        soak.watchdog_every_epoch = args.watchdog_every_epoch
        try:
            fig = soak.run()
            ok = True
            error = None
        except SoakError as e:
            fig, ok, error = soak.fig, False, str(e)
            fig.ticks = soak._board_ticks()
            fig.wall_s = time.monotonic() - soak.t_wall
        finally:
            for b in soak.boards.values():
                b.target.close()
    d = fig.as_json()
    d["ok"], d["error"] = ok, error
    d["skipped_tables"] = args.skip_table
    d["channels"] = args.channels
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(d, indent=1) + "\n")
    print_figures(d)
    print(f"figures written to {out}")
    return 0 if ok else 1


def print_figures(d: dict) -> None:
    print(
        f"soak {d['board']} (seed {d['seed']}): {'PASS' if d['ok'] else 'FAIL: ' + str(d['error'])}"
    )
    print(
        f"  board time        {d['simulated_hours']:.3f} h in {d['wall_s']:.0f} s wall"
    )
    print(f"  runs              {d['runs']} ({d['replacements']} replaced mid-run), "
          f"{len(d['patterns_played'])} patterns")  # fmt: skip
    print(f"  uploads           {d['uploads_ok']} ok, {d['uploads_refused_total']} refused "
          f"{dict(sorted(d['uploads_refused'].items()))}")  # fmt: skip
    print(
        f"  faults injected   {d['faults_injected_total']} {dict(sorted(d['faults_injected'].items()))}"
    )
    print(
        f"  faults recovered  {d['faults_recovered_total']} {dict(sorted(d['faults_recovered'].items()))}"
    )
    print(f"  boots             {d['boots']}")
    print(f"  telemetry         {d['telemetry_events']} events, {d['telemetry_gaps_clean']} gaps "
          f"on the clean line, {d['telemetry_lost_events']} lost")  # fmt: skip
    print(f"  edges checked     {d['edges_checked']} in {d['periods_checked']} periods "
          f"({d['chunks_checked']} chunks, {d['holds_seen']} guard holds), pins compared "
          f"{d['pin_edges_compared']}")  # fmt: skip
    print(
        f"  violations        {d['violations']}, reference mismatches {d['reference_mismatches']}"
    )
    print(f"  commands          {d['commands']}, slowest {d['max_command_s']:.3f} s clean, "
          f"{d['max_command_noisy_s']:.3f} s noisy")  # fmt: skip
    slow = sorted(d["action_wall_s"].items(), key=lambda x: -x[1])[:4]
    print(
        "  wall by action    "
        + ", ".join(f"{k} {v:.0f} s/{d['action_count'][k]}" for k, v in slow)
    )
    print(f"  noisy line        {d['noisy_bytes']} bytes, {d['noisy_damaged']} damaged, "
          f"{d['noisy_uploads_ok']} uploads ok, {d['noisy_corrupt_accepted']} corrupt accepted, "
          f"host gave up {d['noisy_gave_up']} ({d['noisy_gave_up_but_committed']} committed)")  # fmt: skip
    lives = d["processes"]
    if lives:
        longest = max(lives, key=lambda x: x["ticks"])
        print(f"  leak              {len(lives)} process lives; longest "
              f"{longest['ticks'] / TICKS_PER_HOUR:.2f} h: RSS {longest['rss_first_kb']} -> "
              f"{longest['rss_max_kb']} kB max, fds {longest['fds_first']} -> {longest['fds_max']}")  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
