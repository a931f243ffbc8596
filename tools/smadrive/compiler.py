"""Pattern source model to table v1: SI quantities to the table's integers, then the run check."""

from __future__ import annotations

import math
from dataclasses import dataclass

from smadrive.limits import Breach, describe_breach, run_check
from smadrive.source import PatternSpec, Source, SourceError, StepSpec, keypath, split_keypath
from smadrive.table import CoilType, ErrorCode, Pattern, Table, TableError, decode, encode
from smadrive.units import format_seconds

__all__ = ["CompileResult", "compile_source", "derive_coil_type", "round_half_up"]


def round_half_up(x: float) -> int:
    """floor(x + 0.5): the rounding the compiler uses everywhere (documented, C-reproducible)."""
    return math.floor(x + 0.5)


def _count(src: Source, x: float, key: str, what: str) -> int:
    """round_half_up(x) for a value that becomes one of the table's integers. One too large to
    count exactly in a double (2^53), or not finite, is a SourceError at ``key`` (the range
    checks after it then see only counts; found by bench/fuzz_source.py: cooldown_ratio =
    1e308 overflowed to infinity and raised OverflowError)."""
    if not math.isfinite(x) or abs(x) >= 2.0**53:
        raise src.error(key, f"{what} is out of range (not a countable number)")
    return round_half_up(x)


@dataclass
class CompileResult:
    """A compiled, validated table: ``data`` are its bytes, ``table`` its decoded form."""

    table: Table
    data: bytes
    source: Source
    step_keys: list[str]  # the source key of every table step, for messages
    pattern_names: list[str]


class _Ticks:
    def __init__(self, src: Source):
        self.src = src
        self.tick = src.robot.tick

    def __call__(self, seconds: float, key: str, what: str = "duration") -> int:
        t = seconds / self.tick
        n = _count(self.src, t, key, what)
        if abs(t - n) > 1e-6 * max(1.0, abs(t)):
            raise self.src.error(
                key,
                f"{what} {format_seconds(seconds)} is not a whole number of ticks "
                f"({format_seconds(self.tick)})",
            )
        return n


def _per_mille(src: Source, frac: float, key: str, what: str) -> int:
    x = frac * 1000
    n = _count(src, x, key, what)
    if abs(x - n) > 1e-6:
        raise src.error(key, f"{what} {frac * 100:g} % is not a whole number of per mille")
    return n


def derive_coil_type(src: Source, name: str) -> CoilType:
    """The integers of spec 2.2 for coil type ``name`` (see docs/pattern-source.md)."""
    spec = src.coil_types[name]
    ticks = _Ticks(src)

    def k(field: str) -> str:
        return keypath("coil_types", name, field)

    T = src.robot.pwm_period
    max_on = ticks(spec.max_on, k("max_on"), "max_on")
    if not 1 <= max_on <= 0xFFFFFFFF:
        raise src.error(k("max_on"), "must be at least one tick and fit 32 bits of ticks")
    cool_base = ticks(spec.cooldown, k("cooldown"), "cooldown")
    if cool_base > 0xFFFFFFFF:
        raise src.error(k("cooldown"), "is too long for 32 bits of ticks")
    cool_pm = _per_mille(src, spec.cooldown_ratio, k("cooldown_ratio"), "cooldown_ratio")
    if cool_pm > 65535:
        raise src.error(k("cooldown_ratio"), "must be at most 65.535 (times the on-time)")
    burst = ticks(spec.budget_burst, k("budget_burst"), "budget_burst")
    if not 1 <= burst <= 4_000_000:
        raise src.error(
            k("budget_burst"),
            f"{format_seconds(spec.budget_burst)} is {burst} ticks, allowed 1..4000000 ticks",
        )
    q16 = round_half_up(65536 * (1 - math.exp(-T / spec.tau)))
    if not 1 <= q16 <= 65535:
        raise src.error(
            k("tau"),
            f"tau {format_seconds(spec.tau)} gives heat_cool_q16 = {q16} for a PWM period of "
            f"{format_seconds(T)}; it must be 1..65535",
        )
    rise_full_mk = spec.power * spec.r_thermal * 1000
    gain = _count(src, rise_full_mk * q16 / 65536, k("power"), "power x r_thermal")
    if gain > 1_000_000_000:
        raise src.error(k("power"), "power x r_thermal is too large")
    limit = _count(src, spec.max_rise * 1000, k("max_rise"), "max_rise")
    resume = _count(src, spec.resume_rise * 1000, k("resume_rise"), "resume_rise")
    if not 1 <= limit <= 1_000_000_000:
        raise src.error(k("max_rise"), "must be 1 mK .. 1 000 000 K")
    if resume >= limit:
        raise src.error(k("resume_rise"), "must be below max_rise")
    max_duty_pm = _per_mille(src, spec.max_duty, k("max_duty"), "max_duty")
    sustain_pm = _per_mille(src, spec.budget_sustain, k("budget_sustain"), "budget_sustain")
    # The table's range is 1..1000 per mille (spec 2.2); the parser keeps both in (0, 100 %],
    # so only a value that rounds to 0 per mille gets here.
    for field, pm in (("max_duty", max_duty_pm), ("budget_sustain", sustain_pm)):
        if pm < 1:
            raise src.error(k(field), "must be at least 0.1 % (one per mille)")
    return CoilType(
        name=name,
        max_duty_pm=max_duty_pm,
        cooldown_pm=cool_pm,
        max_on_ticks=max_on,
        cooldown_base_ticks=cool_base,
        budget_burst_ticks=burst,
        budget_sustain_pm=sustain_pm,
        heat_cool_q16=q16,
        heat_gain_mk=gain,
        heat_limit_mk=limit,
        heat_resume_mk=resume,
    )


def compile_source(
    src: Source,
    patterns: list[str] | None = None,
    step_override: float | None = None,
    run_check_patterns: bool = True,
) -> CompileResult:
    """Compile ``src`` to a validated table; raises SourceError naming the source key.

    ``patterns`` selects patterns by name (default: all, in file order); ``step_override``
    (seconds) replaces the step interval of generated (shift) patterns.
    """
    robot = src.robot
    tick_us_f = robot.tick * 1e6
    tick_us = _count(src, tick_us_f, "robot.tick", "tick")
    if abs(tick_us_f - tick_us) > 1e-6 or not 1 <= tick_us <= 10000:
        raise src.error("robot.tick", "must be a whole number of microseconds, 1 us .. 10 ms")
    ticks = _Ticks(src)
    pwm = ticks(robot.pwm_period, "robot.pwm_period", "pwm_period")
    if not 1 <= pwm <= 65535:
        raise src.error("robot.pwm_period", f"is {pwm} ticks, allowed 1..65535 ticks")

    type_names = list(src.coil_types)
    coil_types = [derive_coil_type(src, n) for n in type_names]
    channels = []
    for ch in range(robot.channels):
        coil = src.coil_on_channel(ch)
        channels.append((coil.name, type_names.index(coil.type)))

    if patterns:
        for n in patterns:
            if n not in src.patterns:
                raise SourceError(
                    src.path, "patterns", f'no pattern "{n}" (defined: {", ".join(src.patterns)})'
                )
        chosen = [src.patterns[n] for n in src.patterns if n in patterns]
    else:
        chosen = list(src.patterns.values())
    if len(chosen) > 16:
        raise src.error("patterns", f"{len(chosen)} patterns, a table holds at most 16")

    steps: list[tuple[int, list[int]]] = []
    step_keys: list[str] = []
    recs: list[Pattern] = []
    for pat in chosen:
        expanded = pat.expand(robot, step_override)
        first = len(steps)
        for i, st in enumerate(expanded):
            key = st.key if pat.shift is None else f"{pat.shift.key} (generated step {i})"
            steps.append(_step(src, st, key, pwm, coil_types, channels, pat, i))
            step_keys.append(key)
        recs.append(Pattern(pat.name, first, len(expanded), pat.repeat, 0))
        if len(steps) > 256:
            raise src.error(pat.key, f"the table would have {len(steps)} steps, at most 256")

    table = Table(
        tick_us=tick_us,
        pwm_period_ticks=pwm,
        max_channels_on=robot.max_channels_on,
        coil_types=coil_types,
        channels=channels,
        patterns=recs,
        steps=steps,
    )
    data = encode(table)
    try:
        table = decode(data)
    except TableError as e:  # the checks above should make this unreachable
        raise SourceError(src.path, "", f"internal: compiled table is invalid: {e}") from None
    if run_check_patterns:
        for p, pat in enumerate(chosen):
            try:
                breach = run_check(table, p)
            except TableError as e:
                assert e.code == ErrorCode.E_NOT_STEADY
                raise src.error(
                    pat.key,
                    "the run check found no steady state within 2^22 PWM periods; shorten "
                    "the pattern or its repeat count",
                ) from None
            if breach is not None:
                raise _breach_error(
                    src, table, pat, breach, step_keys[recs[p].first_step + breach.step]
                )
    return CompileResult(table, data, src, step_keys, [p.name for p in chosen])


def _step(src, st: StepSpec, key, pwm, coil_types, channels, pat: PatternSpec, index: int):
    ticks = _Ticks(src)
    dkey = (
        keypath(*_split(key), "duration")
        if pat.shift is None
        else keypath(*_split(pat.shift.key), "step")
    )
    duration = ticks(st.duration, dkey)
    if duration == 0 or duration % pwm:
        raise src.error(
            dkey,
            f"step duration {format_seconds(st.duration)} is not a whole, non-zero number of "
            f"PWM periods ({format_seconds(src.robot.pwm_period)})",
        )
    if duration > 0xFFFFFFFF:
        raise src.error(dkey, "step is too long for 32 bits of ticks")
    duties = [0] * len(channels)
    for coil, frac in st.on.items():
        ch = src.coils[coil].channel
        ct = coil_types[channels[ch][1]]
        if pat.shift is not None:
            dk = keypath(*_split(pat.shift.key), "duty")
        elif coil in st.duty_keys:
            dk = keypath(*_split(key), "duty", coil)
        else:
            dk = keypath(*_split(key), "duty")
        d = _per_mille(src, frac, dk, "duty")
        if d > ct.max_duty_pm:
            raise src.error(
                dk,
                f"duty {d / 10:g} % for coil {coil} is above its type {ct.name}'s max_duty "
                f"{ct.max_duty_pm / 10:g} %",
            )
        if pwm * d // 1000 < 1:
            raise src.error(dk, f"duty {d / 10:g} % is less than one tick of the PWM period")
        duties[ch] = d
    on = sum(1 for d in duties if d)
    if on > src.robot.max_channels_on:
        k = key if pat.shift is None else pat.shift.key
        raise src.error(
            k,
            f"{on} coils on ({', '.join(st.on)}), robot.max_channels_on is "
            f"{src.robot.max_channels_on}",
        )
    return duration, duties


def _split(key: str) -> list[str | int]:
    return split_keypath(key.split(" (generated")[0])


def _breach_error(src: Source, table: Table, pat: PatternSpec, b: Breach, key: str):
    return src.error(key, describe_breach(table, b))
