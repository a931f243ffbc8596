"""Per-channel limit state machine and worst-case run check of spec section 4 (integer math)."""

from __future__ import annotations

import bisect
import functools
from dataclasses import dataclass

from smadrive.table import CoilType, ErrorCode, Table, TableError

__all__ = [
    "COOL",
    "SAT",
    "CHECK_MAX_PERIODS",
    "ChannelState",
    "rest_state",
    "duty_hi",
    "check_channel",
    "advance_channel",
    "check_period",
    "advance_period",
    "Breach",
    "run_check",
    "run_check_reference",
    "run_check_table",
    "describe_breach",
    "heat_iterate",
]

COOL = 0xFFFFFFFF
SAT = 0xFFFFFFFE  # on_run and need_cool saturate here, one below COOL
CHECK_MAX_PERIODS = 1 << 22
_INF = 1 << 62


@dataclass
class ChannelState:
    """One channel's guard state (spec 4.1): the five fields of the snapshot."""

    on_run: int = 0
    off_run: int = COOL
    need_cool: int = 0
    level: int = 0
    heat: int = 0

    def key(self) -> tuple[int, int, int, int, int]:
        return (self.on_run, self.off_run, self.need_cool, self.level, self.heat)

    def copy(self) -> ChannelState:
        return ChannelState(*self.key())


def rest_state(ct: CoilType) -> ChannelState:
    """The rest value of every field: nothing pending, full budget, ambient temperature."""
    return ChannelState(0, COOL, 0, ct.budget_burst_ticks * 1000, 0)


def duty_hi(pwm_period_ticks: int, duty_pm: int) -> int:
    """hi = floor(P * d / 1000): ticks driven high per period at duty ``duty_pm`` (spec 1)."""
    return pwm_period_ticks * duty_pm // 1000


def _refilled(st: ChannelState, ct: CoilType, p: int) -> int:
    return min(ct.budget_burst_ticks * 1000, st.level + p * ct.budget_sustain_pm)


def _next_heat(heat: int, ct: CoilType, p: int, hi: int) -> int:
    return heat - ((heat * ct.heat_cool_q16) >> 16) + ct.heat_gain_mk * hi // p


def check_channel(st: ChannelState, ct: CoilType, p: int, d: int) -> ErrorCode | None:
    """First breach (checks 1-5 of spec 4.2, in order) if a channel in ``st`` is driven at d>0."""
    hi = duty_hi(p, d)
    if d > ct.max_duty_pm:
        return ErrorCode.E_DUTY
    if st.on_run == 0 and st.off_run < st.need_cool:
        return ErrorCode.E_COOLDOWN
    if st.on_run + p > ct.max_on_ticks:
        return ErrorCode.E_ON_TIME
    if hi * 1000 > _refilled(st, ct, p):
        return ErrorCode.E_BUDGET
    if _next_heat(st.heat, ct, p, hi) > ct.heat_limit_mk:
        return ErrorCode.E_THERMAL
    return None


def advance_channel(st: ChannelState, ct: CoilType, p: int, d: int) -> None:
    """Advance one channel by one period driven at duty d (0 = off), in place (spec 4.2)."""
    hi = duty_hi(p, d)
    st.level = max(0, _refilled(st, ct, p) - hi * 1000)
    st.heat = min(_next_heat(st.heat, ct, p, hi), 0xFFFFFFFF)
    if d > 0:
        st.on_run = min(st.on_run + p, SAT)
        st.off_run = COOL
        st.need_cool = 0
    else:
        if st.on_run > 0:
            st.need_cool = min(ct.cooldown_base_ticks + st.on_run * ct.cooldown_pm // 1000, SAT)
            st.on_run = 0
            st.off_run = 0
        if st.off_run != COOL:
            st.off_run += p  # 64-bit sum: compared at once, stored only when < need_cool
            if st.off_run >= st.need_cool:
                st.off_run = COOL
                st.need_cool = 0


def check_period(
    states: list[ChannelState], table: Table, duties: list[int]
) -> tuple[ErrorCode, int] | None:
    """First breach of a whole proposed period: per channel in order, then channels on."""
    p = table.pwm_period_ticks
    on = 0
    for c, d in enumerate(duties):
        if d > 0:
            on += 1
            code = check_channel(states[c], table.channel_type(c), p, d)
            if code is not None:
                return code, c
    if on > table.max_channels_on:
        return ErrorCode.E_CHANNELS_ON, -1
    return None


def advance_period(states: list[ChannelState], table: Table, duties: list[int]) -> None:
    p = table.pwm_period_ticks
    for c, d in enumerate(duties):
        advance_channel(states[c], table.channel_type(c), p, d)


@dataclass
class Breach:
    """A run-check breach with what a human needs to understand it (see compiler messages)."""

    code: ErrorCode
    pattern: int
    step: int  # index within the pattern
    channel: int
    period: int  # from the start of the run
    run: int  # 0 = first run; n = n-th back-to-back rerun (repeat = N) / repetition (repeat 0)
    repetition: int  # repetition within the run (repeat = N); 0 for repeat = 0
    wrap: bool  # the breaching step is the first step, reached from the last one
    state: ChannelState  # the channel's state before the breaching period
    duty: int

    def error(self, table: Table | None = None) -> TableError:
        """The spec's error for this breach; with ``table``, a human description as detail."""
        return TableError(
            self.code,
            pattern=self.pattern,
            step=self.step,
            channel=self.channel,
            period=self.period,
            detail=describe_breach(table, self) if table is not None else "",
        )


def run_check_reference(table: Table, p: int, max_periods: int = CHECK_MAX_PERIODS) -> None:
    """The run check of spec 4.3 period by period, exactly as the C validator plays it.

    Slow (one Python loop per period and channel); kept as the executable definition against
    which ``run_check`` is tested. Raises ``TableError`` on the first breach or E_NOT_STEADY.
    """
    pat = table.patterns[p]
    steps = table.pattern_steps(p)
    P = table.pwm_period_ticks
    states = [rest_state(table.channel_type(c)) for c in range(table.channel_count)]
    snap = None
    k = 0
    while True:
        for rep in range(max(pat.repeat, 1)):
            for s, (duration, duties) in enumerate(steps):
                for i in range(duration // P):
                    if s == 0 and i == 0 and (pat.repeat == 0 or rep == 0):
                        cur = [st.key() for st in states]
                        if snap is not None and cur == snap:
                            return
                        snap = cur
                    if k >= max_periods:
                        raise TableError(ErrorCode.E_NOT_STEADY, pattern=p, step=s, period=k)
                    breach = check_period(states, table, duties)
                    if breach is not None:
                        code, c = breach
                        raise TableError(code, pattern=p, step=s, channel=c, period=k)
                    advance_period(states, table, duties)
                    k += 1


# Cached: a table's channels share coil types and duties, so one compile asks the same
# questions many times (the sphere source: 162 distinct calls of 634; compile 60 -> 12 ms
# cold). The function is pure over ints, so a hit returns exactly what the loop would.
@functools.lru_cache(maxsize=1 << 14)
def heat_iterate(h: int, q: int, g: int, limit: int, n: int) -> tuple[int, int]:
    """Apply ``h <- h - ((h*q) >> 16) + g`` up to n times (spec 4.2's heat update, duty fixed).

    Returns ``(h_n, -1)``, or ``(-1, j)`` when iteration j (0-based) is the first whose result
    exceeds ``limit`` (requires h <= limit, which holds in every checked run). Exact, and fast
    for any q: while ``(h*q) >> 16`` stays the same value k the map adds the constant g - k,
    so each such run of periods is one jump; a fixed point ends the iteration.
    """
    j = 0
    while j < n:
        k = (h * q) >> 16
        delta = g - k
        if delta == 0:
            return h, -1  # fixed point: every later period is the same
        if delta > 0:
            h_max = (((k + 1) << 16) - 1) // q  # largest h with (h*q) >> 16 == k
            m = min((h_max - h) // delta + 1, n - j)
            if h + m * delta > limit:
                return -1, j + (limit - h) // delta
        else:
            h_min = ((k << 16) + q - 1) // q  # smallest h with (h*q) >> 16 == k
            m = min((h - h_min) // -delta + 1, n - j)
        h += m * delta
        j += m
    return h, -1


class _Channel:
    """Per-channel fast simulation over merged runs of equal duty (segments)."""

    def __init__(self, ct: CoilType, P: int):
        self.ct = ct
        self.P = P
        self.B = ct.budget_burst_ticks * 1000
        self.a = P * ct.budget_sustain_pm

    def play_off(self, st: ChannelState, n: int) -> None:
        ct = self.ct
        if st.on_run > 0:
            st.need_cool = min(ct.cooldown_base_ticks + st.on_run * ct.cooldown_pm // 1000, SAT)
            st.on_run = 0
            st.off_run = 0
        if st.off_run != COOL:
            o = st.off_run + n * self.P
            if o >= st.need_cool:
                st.off_run = COOL
                st.need_cool = 0
            else:
                st.off_run = o
        st.level = min(self.B, st.level + n * self.a)
        st.heat, _ = heat_iterate(st.heat, ct.heat_cool_q16, 0, ct.heat_limit_mk, n)

    def play_on(self, st: ChannelState, d: int, n: int) -> tuple[int, ErrorCode] | None:
        """Play n periods at duty d>0; return (offset, code) of the first breach, or None."""
        ct, P = self.ct, self.P
        hi = P * d // 1000
        first = _INF
        code = None
        if st.on_run == 0 and st.off_run < st.need_cool:
            return 0, ErrorCode.E_COOLDOWN
        # on-time: on_run_j = min(on0 + j*P, SAT); breach when on_run_j + P > max_on
        on0 = st.on_run
        if on0 + P > ct.max_on_ticks:
            return 0, ErrorCode.E_ON_TIME
        j1 = (ct.max_on_ticks - P - on0) // P + 1
        if on0 + j1 * P > SAT and not SAT + P > ct.max_on_ticks:
            j1 = _INF
        if j1 < n:
            first, code = j1, ErrorCode.E_ON_TIME
        # budget: refilled_j, see spec 4.2 check 4
        hb = hi * 1000
        r0 = min(self.B, st.level + self.a)
        if hb > r0:
            return 0, ErrorCode.E_BUDGET
        if self.a < hb:
            delta = hb - self.a
            jb = (r0 - hb) // delta + 1
            if jb < first and jb < n:
                first, code = jb, ErrorCode.E_BUDGET
        # thermal: iterate the (monotone) heat map until a fixed point, the limit or the end
        limit = first if first < n else n
        gh = ct.heat_gain_mk * hi // P
        h, jt = heat_iterate(st.heat, ct.heat_cool_q16, gh, ct.heat_limit_mk, limit)
        if jt >= 0:
            return jt, ErrorCode.E_THERMAL
        if code is not None:
            return first, code
        # no breach: state after n periods
        st.on_run = min(on0 + n * P, SAT)
        st.off_run = COOL
        st.need_cool = 0
        if self.a >= hb:
            st.level = min(self.B, r0 + (n - 1) * (self.a - hb)) - hb
        else:
            st.level = r0 - (n - 1) * (hb - self.a) - hb
        st.heat = h
        return None


def run_check(table: Table, p: int, max_periods: int = CHECK_MAX_PERIODS) -> Breach | None:
    """The run check of spec 4.3 for pattern ``p``; returns the first breach or None.

    Same result as ``run_check_reference`` (and the C validator) but channel by channel over
    runs of equal duty, with closed forms for the counters and the budget, and the heat map
    iterated only until it reaches its fixed point. Raises ``TableError(E_NOT_STEADY)`` when
    the snapshots have not repeated within ``max_periods`` periods.
    """
    pat = table.patterns[p]
    steps = table.pattern_steps(p)
    P = table.pwm_period_ticks
    reps = max(pat.repeat, 1)
    step_periods = [duration // P for duration, _ in steps]
    starts = [0]
    for n in step_periods:
        starts.append(starts[-1] + n)
    rep_len = starts[-1]
    block_len = rep_len * reps

    def step_at(period: int) -> int:
        return bisect.bisect_right(starts, period % rep_len) - 1

    best: tuple[int, int, ErrorCode] | None = None  # (period, channel, code)
    max_blocks = 1
    for c in range(table.channel_count):
        ct = table.channel_type(c)
        duties = [dts[c] for _, dts in steps]
        if not any(duties):
            continue  # never on: the rest state is its own snapshot
        # merged segments of one repetition: (duty, periods, start offset)
        segs: list[tuple[int, int, int]] = []
        for s, d in enumerate(duties):
            if segs and segs[-1][0] == d:
                segs[-1] = (d, segs[-1][1] + step_periods[s], segs[-1][2])
            else:
                segs.append((d, step_periods[s], starts[s]))
        sim = _Channel(ct, P)
        horizon = max_periods if best is None else min(max_periods, best[0] + 1)
        st = rest_state(ct)
        snap = st.key()
        k = 0
        found = None
        converged = False
        while not converged and found is None:
            block_start = k * block_len
            if block_start >= horizon:
                break
            prev_rep = None
            for rep in range(reps):
                key = st.key()
                if prev_rep is not None and key == prev_rep:
                    break  # every later repetition of this run is the same as this one
                prev_rep = key
                g0 = block_start + rep * rep_len
                if g0 >= horizon:
                    break
                for d, n, off in segs:
                    g = g0 + off
                    if g >= horizon:
                        break
                    if d == 0:
                        sim.play_off(st, n)
                        continue
                    before = st.copy()
                    r = sim.play_on(st, d, n)
                    if r is not None:
                        j, code = r
                        if g + j < horizon:
                            found = (g + j, code, before, g, d)
                        break
                if found is not None or g0 + rep_len > horizon:
                    break
            if found is not None:
                break
            if (k + 1) * block_len > horizon:
                break
            k += 1
            key = st.key()
            if key == snap:
                converged = True
            snap = key
        if found is not None:
            period, code, before, seg_start, d = found
            if best is None or period < best[0] or (period == best[0] and c < best[1]):
                best = (period, c, code)
                best_info = (before, seg_start, d)
            continue
        if converged:
            max_blocks = max(max_blocks, k)
        else:
            max_blocks = _INF
    if best is not None:
        period, c, code = best
        before, seg_start, d = best_info
        st = before
        ct = table.channel_type(c)
        for _ in range(period - seg_start):
            advance_channel(st, ct, P, d)
        s = step_at(period)
        within = period % block_len
        return Breach(
            code=code,
            pattern=p,
            step=s,
            channel=c,
            period=period,
            run=period // block_len,
            repetition=within // rep_len if pat.repeat else 0,
            wrap=(s == 0 and period >= rep_len),
            state=st,
            duty=d,
        )
    if max_blocks * block_len > max_periods:
        raise TableError(
            ErrorCode.E_NOT_STEADY, pattern=p, step=step_at(max_periods), period=max_periods
        )
    return None


def run_check_table(table: Table) -> None:
    """Run-check every pattern in order (spec 3 step 6); raise the first ``TableError``."""
    for p in range(len(table.patterns)):
        breach = run_check(table, p)
        if breach is not None:
            raise breach.error(table)


def describe_breach(table: Table, b: Breach) -> str:
    """A sentence a human understands: which coil, which limit, the numbers, when and where."""
    from smadrive.units import format_seconds

    tick = table.tick_us * 1e-6
    P = table.pwm_period_ticks
    coil = table.channels[b.channel][0]
    ct = table.channel_type(b.channel)
    st = b.state
    pat = table.patterns[b.pattern]

    def s(ticks: int) -> str:
        return format_seconds(ticks * tick)

    if b.code == ErrorCode.E_COOLDOWN:
        what = (
            f"coil {coil} is switched on again only {s(st.off_run)} after its last on-run, "
            f"which needs {s(st.need_cool)} of cooldown (cooldown + cooldown_ratio x on-time)"
        )
    elif b.code == ErrorCode.E_ON_TIME:
        what = (
            f"coil {coil} would exceed its maximum on-time ({s(ct.max_on_ticks)}): it would be "
            f"on for {s(min(st.on_run + P, SAT))} without a break"
        )
    elif b.code == ErrorCode.E_BUDGET:
        what = (
            f"coil {coil} would exceed its duty budget (budget_burst {s(ct.budget_burst_ticks)},"
            f" budget_sustain {ct.budget_sustain_pm / 10:g} %): it is on too much of the time"
        )
    elif b.code == ErrorCode.E_THERMAL:
        hi = duty_hi(P, b.duty)
        nxt = _next_heat(st.heat, ct, P, hi)
        what = (
            f"coil {coil} would exceed its thermal limit: estimated rise {nxt / 1000:.3f} K "
            f"above max_rise {ct.heat_limit_mk / 1000:g} K"
        )
    else:
        what = f"{b.code.name} on coil {coil}"
    t = b.period * P * tick
    rep_len = sum(d for d, _ in table.pattern_steps(b.pattern)) // P
    if pat.repeat == 0:
        when = "in the first repetition" if b.run == 0 else f"in repetition {b.run + 1}"
    elif b.run == 0:
        when = "in the first run" + (f", repetition {b.repetition + 1}" if pat.repeat > 1 else "")
    else:
        when = (
            f"in back-to-back run {b.run + 1} (the pattern may be started again as soon as it ends)"
        )
    if b.wrap and b.period % rep_len == 0:
        when += ", in the wrap from the last step to the first"
    elif b.wrap:
        when += ", in the first step after the wrap from the last step"
    return f"{what} at t={t:g} s {when} [{b.code.name}]"
