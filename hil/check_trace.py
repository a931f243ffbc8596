"""Edge traces against the table: the guarded reference schedule, and a limit checker.

Standard library only (ctest runs it with the system Python). Three parts:

- `parse(table)`: the fields of a v1 table the schedule and the limits need
  (docs/spec/pattern-table.md section 2).
- `reference(table, plan)`: the edges, holds, faults and run ends the board must produce for a
  plan of runs (pattern starts, stops) at given boundary ticks, with the run-time guard of
  section 4.4 applied (holds and faults included). Written from the spec, independently of
  the firmware and of tools/smadrive/limits.py.
- `check_limits(table, edges, grid)`: replays an observed edge trace period by period and
  reports every period in which a channel breaks its duty, on-time, cooldown, budget or
  thermal limit or more channels are on than the supply allows, and every edge off the PWM
  grid. A trace the board produced must never fail it.

usage (ctest posix_trace_exact): check_trace.py SMA_POSIX WORKDIR
   exit 0 = the posix PWM pin trace equals the schedule exactly and breaks no limit.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from dataclasses import dataclass, field

COOL = 0xFFFFFFFF
SAT = 0xFFFFFFFE
E_DUTY, E_CHANNELS_ON, E_COOLDOWN, E_ON_TIME = 19, 21, 22, 23
E_BUDGET, E_THERMAL = 24, 25
HOLDS = (E_COOLDOWN, E_BUDGET, E_THERMAL)
LIMIT_NAMES = {
    E_DUTY: "duty",
    E_CHANNELS_ON: "channels-on",
    E_COOLDOWN: "cooldown",
    E_ON_TIME: "on-time",
    E_BUDGET: "budget",
    E_THERMAL: "thermal",
}


# ---- the table ----


@dataclass
class Coil:
    max_duty: int
    cooldown_pm: int
    max_on: int
    cool_base: int
    burst: int
    sustain: int
    cool_q16: int
    gain: int
    limit: int
    resume: int


@dataclass
class Table:
    period: int
    channels: int
    max_on: int
    coils: list[Coil]
    channel_type: list[int]
    patterns: list[tuple[str, int, int, int]]  # name, first step, step count, repeat
    steps: list[tuple[int, list[int]]]  # duration ticks, duty per channel

    def coil(self, c: int) -> Coil:
        return self.coils[self.channel_type[c]]

    def pattern_index(self, name: str) -> int:
        return [p[0] for p in self.patterns].index(name)


def parse(data: bytes) -> Table:
    """The fields of a structurally valid v1 table (no validation: the board does that)."""
    (period,) = struct.unpack_from("<H", data, 14)
    n, ntypes, npat, max_on = data[16], data[17], data[18], data[19]
    (nsteps,) = struct.unpack_from("<H", data, 20)
    off = 32
    coils = []
    for _ in range(ntypes):
        f = struct.unpack_from("<HHIIIHHIII", data, off + 8)
        coils.append(Coil(*f))
        off += 40
    types = [data[off + 12 * c + 10] for c in range(n)]
    off += 12 * n
    pats = []
    for _ in range(npat):
        name = data[off : off + 16].split(b"\0")[0].decode()
        first, count, rep = struct.unpack_from("<HHH", data, off + 16)
        pats.append((name, first, count, rep))
        off += 24
    steps = []
    for _ in range(nsteps):
        dur, *duty = struct.unpack_from(f"<I{n}H", data, off)
        steps.append((dur, list(duty)))
        off += 4 + 2 * n
    return Table(period, n, max_on, coils, types, pats, steps)


# ---- the per-channel limit state (pattern-table.md 4.1, 4.2) ----


@dataclass
class Chan:
    on_run: int = 0
    off_run: int = COOL
    need_cool: int = 0
    level: int = 0
    heat: int = 0
    thermal_hold: bool = False


def rest(t: Table) -> list[Chan]:
    return [Chan(level=t.coil(c).burst * 1000) for c in range(t.channels)]


def _refilled(s: Chan, k: Coil, p: int) -> int:
    return min(k.burst * 1000, s.level + p * k.sustain)


def _heat_next(s: Chan, k: Coil, p: int, hi: int) -> int:
    return s.heat - ((s.heat * k.cool_q16) >> 16) + k.gain * hi // p


def breach(s: Chan, k: Coil, p: int, hi: int, hi_max: int | None = None) -> int:
    """First limit of checks 1-5 that driving `hi` ticks this period breaks (0 = none).

    `hi_max`: the duty check on on-ticks (a trace has no per-mille duty): hi above
    floor(P * max_duty / 1000) is above the coil's max duty."""
    if hi_max is None:
        hi_max = p * k.max_duty // 1000
    if hi > hi_max:
        return E_DUTY
    if s.on_run == 0 and s.off_run < s.need_cool:
        return E_COOLDOWN
    if s.on_run + p > k.max_on:
        return E_ON_TIME
    if hi * 1000 > _refilled(s, k, p):
        return E_BUDGET
    if s.thermal_hold or _heat_next(s, k, p, hi) > k.limit:
        return E_THERMAL
    return 0


def advance(
    s: Chan,
    k: Coil,
    p: int,
    hi: int,
    hold_thermal: bool = False,
    on: bool | None = None,
) -> None:
    """One period's update with `hi` ticks driven (0 = off, held channels included); `on`:
    the channel counts as on though `hi` is 0 (driven at the boundary, then cut)."""
    s.level = max(0, _refilled(s, k, p) - hi * 1000)
    s.heat = min(_heat_next(s, k, p, hi), 0xFFFFFFFF)
    if hi > 0 or on:
        s.on_run = min(s.on_run + p, SAT)
        s.off_run, s.need_cool = COOL, 0
    else:
        if s.on_run > 0:
            s.need_cool = min(k.cool_base + s.on_run * k.cooldown_pm // 1000, SAT)
            s.on_run, s.off_run = 0, 0
        if s.off_run != COOL:
            s.off_run += p
            if s.off_run >= s.need_cool:
                s.off_run, s.need_cool = COOL, 0
    if hold_thermal:
        s.thermal_hold = True
    if s.thermal_hold and s.heat <= k.resume:
        s.thermal_hold = False


# ---- the reference schedule: player -> guard -> edges (pattern-table.md 1, 4.4) ----


@dataclass
class Outcome:
    edges: list = field(default_factory=list)  # (tick, channel, level)
    holds: list = field(default_factory=list)  # (tick, channel, code, 1 start / 0 end)
    faults: list = field(default_factory=list)  # (tick, code, channel)
    run_ends: list = field(
        default_factory=list
    )  # (tick, pattern, cause 0 done 2 fault)
    state: list = field(default_factory=list)  # limit state after the last period


def pattern_periods(t: Table, pattern: int) -> tuple[list[list[int]], int]:
    """Duties of one repetition of a pattern, period by period, and its repeat count."""
    _, first, count, rep = t.patterns[pattern]
    out = []
    for dur, duty in t.steps[first : first + count]:
        out += [duty] * (dur // t.period)
    return out, rep


def reference(
    table: bytes | Table,
    plan: list[tuple[int, str, int]],
    until: int,
    state: list[Chan] | None = None,
) -> Outcome:
    """What the board does from the first run's boundary tick up to tick `until`.

    plan: (tick, action, arg): ("run", pattern) at a period boundary (the board's RUN start
    event); ("stop", 0), ("fault", 0) (e-stop, heartbeat lost: latched) at any tick, all
    channels off at once; ("clear", 0) clears a latched fault. The guard starts from `state`
    (default: every coil at rest) and keeps counting idle periods between runs, as the
    board does.
    """
    t = table if isinstance(table, Table) else parse(table)
    p, n = t.period, t.channels
    st = state if state is not None else rest(t)
    out = Outcome()
    level = [0] * n
    fall_at: list[int | None] = [
        None
    ] * n  # this period's scheduled fall, not yet reached
    held, held_code = [0] * n, [0] * n
    pending = sorted(plan, key=lambda x: x[0])
    runs = [x[0] for x in pending if x[1] == "run"]
    b = runs[0] if runs else pending[0][0]  # the grid: the first run's boundary
    periods: list[list[int]] = []
    idx, reps, rep, pat = 0, 0, 0, -1
    running = ending = faulted = False

    def falls_until(x: int) -> None:  # scheduled falls at ticks <= x happen
        for c in range(n):
            if fall_at[c] is not None and fall_at[c] <= x:
                out.edges.append((fall_at[c], c, 0))
                level[c], fall_at[c] = 0, None

    def all_off(x: int) -> None:  # stop, fault: every high channel falls now
        falls_until(x)
        for c in range(n):
            if level[c]:
                out.edges.append((x, c, 0))
            level[c], fall_at[c] = 0, None

    while b <= until or (pending and pending[0][0] <= until):
        # A run starts at its boundary; a stop or fault in the boundary's own tick comes
        # after the boundary (the loop runs after the tick), so it is taken at the next one.
        while pending and (
            pending[0][0] < b
            or (pending[0][0] == b and pending[0][1] in ("run", "clear"))
        ):
            tick, action, arg = pending.pop(0)
            if action == "clear":
                faulted = False
            elif action == "run":
                if not faulted:
                    periods, reps = pattern_periods(t, arg)
                    idx, rep, running, pat = 0, 0, True, arg
            else:
                all_off(tick)
                if (
                    ending and tick >= b
                ):  # the run ended at this boundary, then the stop
                    out.run_ends.append((b, pat, 0))
                    ending = False
                if running or ending:
                    out.run_ends.append((tick, pat, 1 if action == "stop" else 2))
                running = ending = False
                faulted = faulted or action != "stop"
        if b > until:
            break  # the stops and faults after the last boundary are in
        falls_until(b)
        if ending:
            out.run_ends.append((b, pat, 0))
            ending = False
        proposed = [0] * n
        if running:
            proposed = periods[idx]
            idx += 1
            if idx == len(periods):
                idx, rep = 0, rep + 1
                if reps and rep >= reps:
                    running, ending = False, True  # this period plays; the next is off
        his = [p * d // 1000 for d in proposed]
        codes = [0] * n
        on = 0
        for c in range(n):
            if proposed[c] > 0:
                on += 1
                k = t.coil(c)
                # the duty check is on the per-mille duty (hi_max -1: always above)
                hi_max = his[c] if proposed[c] <= k.max_duty else -1
                codes[c] = breach(st[c], k, p, his[c], hi_max=hi_max)
        fch = next((c for c in range(n) if codes[c] and codes[c] not in HOLDS), -1)
        fault = codes[fch] if fch >= 0 else 0
        if not fault and on > t.max_on:
            fault, fch = E_CHANNELS_ON, -1
        driven = [0 if (fault or codes[c] in HOLDS) else his[c] for c in range(n)]
        for c in range(n):
            advance(st[c], t.coil(c), p, driven[c], hold_thermal=codes[c] == E_THERMAL)
        if fault:
            all_off(b)
            out.faults.append((b, fault, fch))
            held = [0] * n  # the board ends its holds on a fault without an event
            if running or ending:
                out.run_ends.append((b, pat, 2))
            running = ending = False
            faulted = True
            b += p
            continue
        for c in range(n):
            now = codes[c] in HOLDS
            if now and not held[c]:
                out.holds.append((b, c, codes[c], 1))
            elif held[c] and not now:
                out.holds.append((b, c, held_code[c], 0))
            if now:
                held_code[c] = codes[c]
            held[c] = 1 if now else 0
        for c in range(n):
            hi = driven[c]
            if (hi > 0) != bool(level[c]):
                level[c] = 1 if hi > 0 else 0
                out.edges.append((b, c, level[c]))
            if 0 < hi < p:
                fall_at[c] = b + hi
        b += p
    falls_until(until)
    out.edges.sort(key=lambda e: (e[0], e[1]))  # stable: a same-tick rise stays first
    out.state = st
    return out


# ---- the trace checker ----


@dataclass
class Violation:
    tick: int
    channel: int
    limit: str
    detail: str

    def __str__(self) -> str:
        ch = "-" if self.channel < 0 else str(self.channel)
        return f"tick {self.tick} channel {ch}: {self.limit}: {self.detail}"


def on_ticks(edges: list, channels: int, grid: int, period: int, end: int):
    """Per period from `grid` to `end`: the on-ticks of every channel, and grid errors.

    `edges` in the order the board reported them (within a tick: a rise at a boundary, then
    a fall if a stop or fault came in that same tick).

    A PWM period starts every channel that is on high at its boundary and lets it fall once;
    a rise anywhere else, or a second rise in a period, is off the grid."""
    errors: list[Violation] = []
    nper = max(0, (end - grid) // period)
    hi = [[0] * channels for _ in range(nper)]
    level = [0] * channels
    since = [0] * channels
    rose_in = [-1] * channels
    by_tick = sorted(
        edges, key=lambda e: e[0]
    )  # stable: the stream's order within a tick
    for tick, c, v in by_tick + [(grid + nper * period, -1, 0)]:
        if c < 0:
            tick_end = tick
            for ch in range(channels):
                if level[ch]:
                    _add_high(hi, since[ch], tick_end, ch, grid, period, nper)
            break
        if tick < grid:
            continue
        if v == level[c]:
            errors.append(Violation(tick, c, "edge", f"level {v} twice in a row"))
            continue
        k = (tick - grid) // period
        if v == 1:
            if (tick - grid) % period != 0:
                errors.append(Violation(tick, c, "grid", "rise inside a PWM period"))
            elif rose_in[c] == k:
                errors.append(Violation(tick, c, "grid", "second rise in one period"))
            rose_in[c] = k
            since[c] = tick
        else:
            _add_high(hi, since[c], tick, c, grid, period, nper)
        level[c] = v
    return hi, errors


def _add_high(hi, t0, t1, c, grid, period, nper) -> None:
    t = t0
    while t < t1:
        k = (t - grid) // period
        if k >= nper:
            return
        stop = min(t1, grid + (k + 1) * period)
        hi[k][c] += stop - t
        t = stop


def check_limits(
    table: bytes | Table,
    edges: list,
    grid: int,
    end: int,
    state: list[Chan] | None = None,
    cuts: set[int] | frozenset = frozenset(),
) -> list[Violation]:
    """Every limit breach in an edge trace [(tick, channel, level)] from boundary `grid`
    (a tick at which a PWM period starts) to `end`, with the coils in `state` at `grid`
    (default: at rest). Replays the state of pattern-table.md 4.2 on what was driven.

    `cuts`: ticks at which a stop or fault dropped every output. A cut in a boundary's own
    tick leaves the period driven for zero ticks; the board's guard counts that period as
    on (it was driven at the boundary), so with `cuts` the checker does too. Without them
    (a bare pin trace) the period is off, and a restart right after it needs its cooldown
    (docs/hil.md, known gaps). A bare tick counts every channel that falls then; a fall at
    a boundary may also be that channel's scheduled end (off this period), which the trace
    cannot tell from a cut: give (tick, channel) pairs for the cut channels only
    (support.cut_channels derives them from the reference schedule)."""
    t = table if isinstance(table, Table) else parse(table)
    p = t.period
    st = state if state is not None else rest(t)
    hi, bad = on_ticks(edges, t.channels, grid, p, end)
    cut_on: dict[int, set[int]] = {}
    for x, c, v in edges:
        # a bare tick: every channel falling then was cut; (tick, channel): only that one
        cut = x in cuts or (x, c) in cuts
        if v == 0 and cut and x >= grid and (x - grid) % p == 0:
            cut_on.setdefault((x - grid) // p, set()).add(c)
    for k, row in enumerate(hi):
        b = grid + k * p
        zero = cut_on.get(k, set())
        on = [c for c in range(t.channels) if row[c] > 0 or c in zero]
        if len(on) > t.max_on:
            bad.append(
                Violation(
                    b, -1, "channels-on", f"{len(on)} on, supply allows {t.max_on}"
                )
            )
        for c in range(t.channels):
            k_ = t.coil(c)
            if row[c] > 0 or c in zero:
                s = st[c]
                code = breach(s, k_, p, row[c])
                if code:
                    bad.append(
                        Violation(b, c, LIMIT_NAMES[code], _why(code, s, k_, p, row[c]))
                    )
            advance(st[c], k_, p, row[c], on=c in zero)
    return bad


def _why(code: int, s: Chan, k: Coil, p: int, hi: int) -> str:
    if code == E_DUTY:
        return f"on {hi} of {p} ticks, max duty {k.max_duty} per mille"
    if code == E_COOLDOWN:
        return f"on after {s.off_run} ticks off, cooldown needs {s.need_cool}"
    if code == E_ON_TIME:
        return f"on for {s.on_run + p} ticks in a row, max {k.max_on}"
    if code == E_BUDGET:
        return f"{hi} ticks with {_refilled(s, k, p) / 1000:g} left in the budget"
    return f"heat {_heat_next(s, k, p, hi)} mK above the limit {k.limit}"


def read_pin_trace(path: str) -> list[tuple[int, int, int]]:
    """The posix port's --trace file: one `tick channel level` line per edge."""
    out = []
    with open(path) as f:
        for line in f:
            if line.strip():
                tick, c, v = (int(x) for x in line.split())
                out.append((tick, c, v))
    return out


# ---- ctest: the posix pin trace in virtual time equals the schedule exactly ----


def main() -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, os.path.join(here, "..", "tools"))
    from smadrive.protocol import build_table  # standard library only

    exe, work = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    for channels in (9, 22):
        # Staggered duties (every hi distinct) over steps of different lengths, repeat 2.
        steps = []
        for k in range(3):
            duty = [
                ((c * 37 + k * 211) % 900) + 50 if (c + k) % 3 else 0
                for c in range(channels)
            ]
            steps.append((100 * (k + 2), duty))
        table = build_table(channels, 100, steps, [("S", 0, 3, 2)])
        tpath = os.path.join(work, f"t{channels}.bin")
        with open(tpath, "wb") as f:
            f.write(table)
        flash = os.path.join(work, f"flash{channels}.bin")
        if os.path.exists(flash):
            os.remove(flash)
        trace = os.path.join(work, f"trace{channels}.txt")
        ticks = 2500
        subprocess.run(
            [exe, "--flash", flash, "--channels", str(channels), "--virtual-time",
             "--install", tpath, "--run", "0", "--trace", trace,
             "--exit-after-ticks", str(ticks)],
            check=True,
            capture_output=True,
        )  # fmt: skip
        got = sorted(read_pin_trace(trace))
        # The run starts at tick 1 (first boundary); 2 repetitions of 900 ticks = 18 periods.
        want = reference(table, [(1, "run", 0)], ticks).edges
        if got != want:
            print(f"{channels} channels: trace differs from schedule")
            for a, b in zip(got, want, strict=False):
                if a != b:
                    print("  first difference: got", a, "want", b)
                    break
            print(f"  got {len(got)} edges, want {len(want)}")
            return 1
        bad = check_limits(table, got, 1, ticks)
        if bad:
            print(f"{channels} channels: the trace breaks a limit: {bad[0]}")
            return 1
        print(f"{channels} channels: {len(got)} edges, all at their scheduled tick")
    print("edge timing error: 0 ticks")
    return 0


if __name__ == "__main__":
    sys.exit(main())
