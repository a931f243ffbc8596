#!/usr/bin/env python3
"""Generates the golden vectors of tests/vectors/ (deterministic: re-running reproduces them)."""

# Usage: .venv/bin/python tests/vectors/generate.py [--check]
#   writes tests/vectors/valid/<name>/{source.toml,table.bin,expected.txt,about.txt}
#   and    tests/vectors/invalid/<name>/{table.bin|source.toml,error.txt,about.txt}
#   --check: compare with the files on disk instead of writing (exit 1 on any difference).
# Every expected error is stated here by hand (code, and for structural errors the offset and
# location), and the Python validator must agree before anything is written.

from __future__ import annotations

import shutil
import struct
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from smadrive.compiler import compile_source
from smadrive.source import SourceError, parse_source
from smadrive.table import (
    CoilType,
    ErrorCode,
    Pattern,
    Table,
    TableError,
    canonical_text,
    crc32,
    decode,
    encode,
    validate,
)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
PATTERNS = ROOT / "tools" / "patterns"

E = ErrorCode


# --- sources --------------------------------------------------------------------------------

TYPE_SMALL = """
[coil_types.T1]
max_duty = "100 %"
max_on = "10 s"
cooldown = "0.5 s"
cooldown_ratio = 1.0
budget_burst = "20 s"
budget_sustain = "50 %"
power = "0.1 W"
r_thermal = "600 K/W"
tau = "1 s"
max_rise = "80 K"
resume_rise = "50 K"
"""


def tiny(
    patterns: str,
    types: str = TYPE_SMALL,
    channels: int = 3,
    max_on: int = 2,
    pwm: str = "10 ms",
    tick: str = "100 us",
    coils: str | None = None,
) -> str:
    """A small robot (3 coils X, Y, Z on one type T1 by default) with the given patterns."""
    if coils is None:
        names = ["X", "Y", "Z"] + [f"C{i}" for i in range(3, channels)]
        coils = "\n".join(f'{names[i]} = {{ channel = {i}, type = "T1" }}' for i in range(channels))
    return f"""# Golden-vector source: a small {channels}-channel robot.
[robot]
name = "tiny"
channels = {channels}
tick = "{tick}"
pwm_period = "{pwm}"
max_channels_on = {max_on}
ring = {list_of(coils)}
{types}
[coils]
{coils}
{patterns}"""


def list_of(coils: str) -> str:
    names = [ln.split("=")[0].strip() for ln in coils.strip().splitlines()]
    return "[" + ", ".join(f'"{n}"' if not n.startswith('"') else n for n in names) + "]"


def thermal_type(
    name: str,
    tau: str,
    power: str,
    r: str,
    max_rise: str,
    resume: str,
    burst: str = "100 s",
    sustain: str = "100 %",
    max_on: str = "100 s",
    cooldown: str = "0 s",
    ratio: float = 0.0,
) -> str:
    return f"""
[coil_types.{name}]
max_duty = "100 %"
max_on = "{max_on}"
cooldown = "{cooldown}"
cooldown_ratio = {ratio}
budget_burst = "{burst}"
budget_sustain = "{sustain}"
power = "{power}"
r_thermal = "{r}"
tau = "{tau}"
max_rise = "{max_rise}"
resume_rise = "{resume}"
"""


def shipped(name: str) -> str:
    return (PATTERNS / name).read_text()


VALID: dict[str, tuple[str, Callable[[], str]]] = {}
INVALID_SOURCE: dict[str, tuple[str, Callable[[], str], str]] = {}


def valid(name: str, about: str):
    def deco(f):
        VALID[name] = (about, f)
        return f

    return deco


@valid(
    "minimal",
    "smallest useful table: one channel, one type, one pattern (on, then rest)",
)
def _minimal():
    # A single on-step would be refused: back-to-back reruns would keep X on without a break.
    coils = 'X = { channel = 0, type = "T1" }'
    return tiny(
        '\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "1 s" },'
        ' { on = [], duration = "2 s" } ]\n',
        channels=1,
        max_on=1,
        coils=coils,
    )


@valid("circular", "the shipped circular rubber robot (tools/patterns/circular.toml)")
def _circular():
    return shipped("circular.toml")


@valid(
    "circular_steel",
    "the shipped spring-steel ring (tools/patterns/circular-steel.toml)",
)
def _circular_steel():
    return shipped("circular-steel.toml")


@valid("sphere", "the shipped 22-channel sphere (tools/patterns/sphere.toml)")
def _sphere():
    return shipped("sphere.toml")


@valid("bf_fast", "BF crawl at 0.2 s steps (the simulation's best), repeat forever")
def _bf_fast():
    text = shipped("circular.toml")
    return text.replace(
        'shift = { base = ["B", "F"], step = "0.6 s"',
        'shift = { base = ["B", "F"], step = "0.2 s"',
    )


@valid(
    "partial_duty",
    "PWM duties below 100 %, down to one tick per period (0.1 % of 1000)",
)
def _partial_duty():
    return tiny(
        """
[patterns.pwm]
repeat = "forever"
steps = [
  { on = ["X", "Y"], duration = "2 s", duty = { X = "33.3 %", Y = "0.1 %" } },
  { on = ["Z"], duration = "1 s", duty = "62.5 %" },
  { on = [], duration = "2 s" },
]
""",
        pwm="100 ms",
    )


@valid("multi_type", "three coil types, channels mapped to them out of order")
def _multi_type():
    types = (
        TYPE_SMALL
        + thermal_type(
            "hot",
            "2 s",
            "0.5 W",
            "100 K/W",
            "90 K",
            "60 K",
            max_on="20 s",
            cooldown="1 s",
            ratio=0.5,
            sustain="60 %",
        )
        + thermal_type("cool", "0.5 s", "50 mW", "400 K/W", "40 K", "10 K", max_on="5 s")
    )
    coils = "\n".join(
        [
            'X = { channel = 0, type = "cool" }',
            'Y = { channel = 1, type = "T1" }',
            'Z = { channel = 2, type = "hot" }',
        ]
    )
    return tiny(
        """
[patterns.mix]
repeat = 4
steps = [
  { on = ["X", "Z"], duration = "3 s" },
  { on = ["Y"], duration = "2 s", duty = "80 %" },
  { on = [], duration = "6 s" },
]
""",
        types=types,
        coils=coils,
    )


@valid("repeat_n", "finite repeat (3): snapshots at every back-to-back start, end=off")
def _repeat_n():
    return tiny("""
[patterns.three]
repeat = 3
end = "off"
steps = [
  { on = ["X"], duration = "1 s" },
  { on = ["Y"], duration = "1 s" },
  { on = [], duration = "1.5 s" },
]
""")


@valid("names", "longest names (7, 9, 15 characters) and every allowed character - . + _")
def _names():
    coils = "\n".join(
        [
            '"a.b+c-d_9" = { channel = 0, type = "Ty-._+9" }',
            'Z = { channel = 1, type = "Ty-._+9" }',
        ]
    )
    types = TYPE_SMALL.replace("[coil_types.T1]", '[coil_types."Ty-._+9"]')
    return tiny(
        """
[patterns."Pattern.name-15"]
repeat = 1
steps = [ { on = ["a.b+c-d_9"], duration = "1 s" }, { on = ["Z"], duration = "1 s" },
          { on = [], duration = "2 s" } ]

[patterns."p+"]
repeat = "forever"
steps = [ { on = ["Z"], duration = "0.5 s" }, { on = [], duration = "1 s" } ]
""",
        types=types,
        coils=coils,
        channels=2,
    )


@valid(
    "other_tick",
    "tick 1 ms, PWM period 20 ms: the validator accepts any tick 1..10000 us",
)
def _other_tick():
    return tiny(
        """
[patterns.slow]
repeat = "forever"
steps = [ { on = ["X", "Z"], duration = "0.6 s" }, { on = ["Y"], duration = "0.6 s" },
          { on = [], duration = "0.6 s" } ]
""",
        tick="1 ms",
        pwm="20 ms",
    )


@valid(
    "slow_heat",
    "heat converges over many repetitions (tau 20 s) and stays below the limit",
)
def _slow_heat():
    types = thermal_type("T1", "20 s", "1 W", "100 K/W", "60 K", "30 K")
    return tiny(
        """
[patterns.warm]
repeat = "forever"
steps = [ { on = ["X"], duration = "1 s" }, { on = [], duration = "1 s" } ]
""",
        types=types,
    )


@valid(
    "exact_limits",
    "cooldown, on-time and budget each met exactly (boundary values pass)",
)
def _exact_limits():
    # X: on 2 s, needs 0.5 + 2 = 2.5 s of cooldown, gets exactly 2.5 s.
    # Y: on for exactly max_on = 10 s.
    # Z: burst 5.005 s, sustain 50 %, on 10 s: the 1000th period spends the last of its budget
    #    (refilled = 50 050 000 - 999 * 50 000 = 100 000 milli-ticks = hi * 1000).
    bz = TYPE_SMALL.replace("[coil_types.T1]", "[coil_types.T2]").replace(
        'budget_burst = "20 s"', 'budget_burst = "5.005 s"'
    )
    coils = "\n".join(
        [
            'X = { channel = 0, type = "T1" }',
            'Y = { channel = 1, type = "T1" }',
            'Z = { channel = 2, type = "T2" }',
        ]
    )
    return tiny(
        """
[patterns.edge]
repeat = "forever"
steps = [
  { on = ["X", "Y"], duration = "2 s" },
  { on = ["Y"], duration = "2.5 s" },
  { on = ["X", "Y"], duration = "2 s" },
  { on = ["Y"], duration = "3.5 s" },
  { on = ["Z"], duration = "10 s" },
  { on = [], duration = "10.5 s" },
]
""",
        types=TYPE_SMALL + bz,
        coils=coils,
    )


@valid("max_channels", "22 channels (the maximum), 6 on at once")
def _max_channels():
    return tiny(
        """
[patterns.wave]
repeat = "forever"
shift = { base = ["X", "C11"], step = "0.5 s" }
""",
        channels=22,
        max_on=6,
    )


@valid("max_steps", "256 steps (the maximum) in 16 patterns (the maximum), sharing none")
def _max_steps():
    out = []
    for p in range(16):
        steps = ", ".join(
            f'{{ on = ["{"XYZ"[(p + i) % 3]}"], duration = "{(i % 4 + 1) * 10} ms" }}'
            for i in range(16)
        )
        out.append(f"[patterns.p{p:02d}]\nrepeat = {p + 1}\nsteps = [ {steps} ]\n")
    quick = TYPE_SMALL.replace('cooldown = "0.5 s"', 'cooldown = "0 s"').replace(
        "cooldown_ratio = 1.0", "cooldown_ratio = 0.5"
    )
    return tiny("\n" + "\n".join(out), types=quick)


@valid(
    "extremes",
    "tick 10 ms (the largest), PWM period 65535 ticks (655.35 s), 8 coil types (the most), "
    "0.1 % duty (one tick per period)",
)
def _extremes():
    types = "".join(
        thermal_type(
            f"K{i}",
            f"{600 + 100 * i} s",
            f"{i + 1} mW",
            "100 K/W",
            "1 K",
            "0.5 K",
            burst="40000 s",
            max_on="1310.7 s",
            cooldown="655.35 s",
            ratio=i / 4,
        )
        for i in range(8)
    )
    coils = "\n".join(f'C{i} = {{ channel = {i}, type = "K{i}" }}' for i in range(8))
    return tiny(
        """
[patterns.slowest]
repeat = 2
steps = [ { on = ["C0", "C7"], duration = "655.35 s", duty = { C0 = "0.1 %" } },
          { on = [], duration = "1966.05 s" } ]
""",
        types=types,
        coils=coils,
        channels=8,
        tick="10 ms",
        pwm="655.35 s",
    )


def cap_source(off_ticks: int) -> str:
    """X on 1000 one-tick periods, then off: one repetition of 1000 + off_ticks periods."""
    t = thermal_type("T1", "1 ms", "0.1 W", "100 K/W", "20 K", "5 K", burst="400 s")
    return tiny(
        f"""
[patterns.edge]
repeat = "forever"
steps = [ {{ on = ["X"], duration = "0.1 s" }}, {{ on = [], duration = "{off_ticks / 10000} s" }} ]
""",
        types=t,
        pwm="100 us",
    )


@valid(
    "steady_at_cap",
    "repetition of 2^21 periods: the snapshots repeat at period 2^22 exactly, still accepted",
)
def _steady_at_cap():
    return cap_source((1 << 21) - 1000)


# --- invalid binaries -------------------------------------------------------------------------


@dataclass
class Bad:
    about: str
    data: bytes
    expect: str  # the error.txt line


def base_table_bytes() -> bytes:
    """The structural base for binary mutations: the repeat_n vector (3 channels, 1 type)."""
    return compile_source(parse_source(_repeat_n(), "repeat_n.toml")).data


def fix_crc(b: bytearray) -> bytes:
    b[-4:] = struct.pack("<I", crc32(bytes(b[:-4])))
    return bytes(b)


def patch(data: bytes, off: int, fmt: str, value: int, crc: bool = True) -> bytes:
    b = bytearray(data)
    struct.pack_into(fmt, b, off, value)
    return fix_crc(b) if crc else bytes(b)


def patch_bytes(data: bytes, off: int, raw: bytes) -> bytes:
    b = bytearray(data)
    b[off : off + len(raw)] = raw
    return fix_crc(b)


def line(code: ErrorCode, offset=-1, pattern=-1, step=-1, channel=-1, period=-1) -> str:
    return TableError(code, offset, pattern, step, channel, period).line()


def run_check_table_bytes(text: str) -> bytes:
    """Compile a source without the run check: structurally valid, correct CRC."""
    return compile_source(parse_source(text, "case.toml"), run_check_patterns=False).data


def invalid_binaries() -> dict[str, Bad]:
    base = base_table_bytes()
    t = decode(base)
    n = len(base)
    CT = 32  # first coil type
    CH = 32 + 40 * len(t.coil_types)  # first channel
    PT = CH + 12 * t.channel_count  # first pattern
    ST = PT + 24 * len(t.patterns)  # first step
    SS = 4 + 2 * t.channel_count  # step size
    out: dict[str, Bad] = {}

    def add(name, about, data, expect):
        out[name] = Bad(about, data, expect)

    add(
        "truncated_header",
        "20 bytes: shorter than the 36-byte minimum",
        base[:20],
        line(E.E_TRUNCATED, offset=20),
    )
    add(
        "truncated_body",
        "the last 10 bytes are missing",
        base[:-10],
        line(E.E_TRUNCATED, offset=n - 10),
    )
    add(
        "trailing_byte",
        "one byte more than total_length",
        base + b"\0",
        line(E.E_LENGTH, offset=8),
    )
    b = bytearray(base)
    b[ST + 4] ^= 0x01
    add(
        "bad_crc",
        "one duty bit flipped, CRC not updated",
        bytes(b),
        line(E.E_CRC, offset=n - 4),
    )
    add(
        "bad_magic",
        'magic "SMAX"',
        patch_bytes(base, 0, b"SMAX"),
        line(E.E_MAGIC, offset=0),
    )
    add("bad_version", "version 2", patch(base, 4, "<H", 2), line(E.E_VERSION, offset=4))
    add(
        "bad_header_size",
        "header_size 36",
        patch(base, 6, "<H", 36),
        line(E.E_HEADER_SIZE, offset=6),
    )
    add("tick_zero", "tick_us 0", patch(base, 12, "<H", 0), line(E.E_TICK, offset=12))
    add(
        "tick_too_big",
        "tick_us 10001",
        patch(base, 12, "<H", 10001),
        line(E.E_TICK, offset=12),
    )
    add(
        "pwm_zero",
        "pwm_period_ticks 0",
        patch(base, 14, "<H", 0),
        line(E.E_PWM_PERIOD, offset=14),
    )
    add(
        "channels_23",
        "channel_count 23 (max 22)",
        patch(base, 16, "<B", 23),
        line(E.E_CHANNEL_COUNT, offset=16),
    )
    add(
        "coil_types_zero",
        "coil_type_count 0",
        patch(base, 17, "<B", 0),
        line(E.E_COIL_TYPE_COUNT, offset=17),
    )
    add(
        "patterns_17",
        "pattern_count 17 (max 16)",
        patch(base, 18, "<B", 17),
        line(E.E_PATTERN_COUNT, offset=18),
    )
    add(
        "max_on_above_channels",
        "max_channels_on 4 with 3 channels",
        patch(base, 19, "<B", 4),
        line(E.E_MAX_CHANNELS_ON, offset=19),
    )
    add(
        "step_count_zero",
        "step_count 0",
        patch(base, 20, "<H", 0),
        line(E.E_STEP_COUNT, offset=20),
    )
    add(
        "flags_nonzero",
        "header flags 1 (reserved)",
        patch(base, 22, "<H", 1),
        line(E.E_RESERVED, offset=22),
    )
    add(
        "reserved1_nonzero",
        "header reserved1 nonzero",
        patch(base, 28, "<I", 0x80000000),
        line(E.E_RESERVED, offset=28),
    )
    # total_length matches the bytes given but not the counts: two extra bytes before the CRC
    b = bytearray(base[:-4] + b"\0\0" + base[-4:])
    struct.pack_into("<I", b, 8, n + 2)
    add(
        "length_vs_counts",
        "total_length = bytes given, but 2 more than the counts need",
        fix_crc(b),
        line(E.E_LENGTH, offset=8),
    )
    add(
        "type_name_space",
        'coil type name "T 1"',
        patch_bytes(base, CT, b"T 1\0"),
        line(E.E_NAME, offset=CT),
    )
    add(
        "type_max_duty_zero",
        "coil type max_duty_pm 0",
        patch(base, CT + 8, "<H", 0),
        line(E.E_COIL_LIMIT, offset=CT + 8),
    )
    add(
        "type_burst_too_big",
        "coil type budget_burst_ticks 4000001",
        patch(base, CT + 20, "<I", 4_000_001),
        line(E.E_COIL_LIMIT, offset=CT + 20),
    )
    add(
        "type_cool_q16_zero",
        "coil type heat_cool_q16 0",
        patch(base, CT + 26, "<H", 0),
        line(E.E_COIL_LIMIT, offset=CT + 26),
    )
    add(
        "type_resume_not_below",
        "coil type heat_resume_mk = heat_limit_mk",
        patch(base, CT + 36, "<I", t.coil_types[0].heat_limit_mk),
        line(E.E_COIL_LIMIT, offset=CT + 36),
    )
    add(
        "channel_name_unterminated",
        "channel 1 name fills all 10 bytes",
        patch_bytes(base, CH + 12, b"ABCDEFGHIJ"),
        line(E.E_NAME, offset=CH + 12, channel=1),
    )
    add(
        "channel_name_after_nul",
        "channel 2 name has a byte after its NUL",
        patch_bytes(base, CH + 24, b"Z\0Q"),
        line(E.E_NAME, offset=CH + 24, channel=2),
    )
    add(
        "channel_name_duplicate",
        "channel 2 named like channel 0",
        patch_bytes(base, CH + 24, b"X\0"),
        line(E.E_NAME, offset=CH + 24, channel=2),
    )
    add(
        "coil_type_ref",
        "channel 1 refers to coil type 1 of 1",
        patch(base, CH + 12 + 10, "<B", 1),
        line(E.E_COIL_TYPE_REF, offset=CH + 22, channel=1),
    )
    add(
        "channel_reserved",
        "channel 0 reserved byte nonzero",
        patch(base, CH + 11, "<B", 7),
        line(E.E_RESERVED, offset=CH + 11, channel=0),
    )
    add(
        "pattern_name_empty",
        "pattern 0 name empty",
        patch_bytes(base, PT, b"\0" * 16),
        line(E.E_NAME, offset=PT, pattern=0),
    )
    add(
        "pattern_range",
        "pattern 0 first_step 1 + step_count 3 > 3 steps",
        patch(base, PT + 16, "<H", 1),
        line(E.E_PATTERN_RANGE, offset=PT + 16, pattern=0),
    )
    add(
        "pattern_no_steps",
        "pattern 0 step_count 0",
        patch(base, PT + 18, "<H", 0),
        line(E.E_PATTERN_RANGE, offset=PT + 16, pattern=0),
    )
    add(
        "end_action",
        "pattern 0 end_action 1",
        patch(base, PT + 22, "<B", 1),
        line(E.E_END_ACTION, offset=PT + 22, pattern=0),
    )
    add(
        "pattern_reserved",
        "pattern 0 reserved byte nonzero",
        patch(base, PT + 23, "<B", 1),
        line(E.E_RESERVED, offset=PT + 23, pattern=0),
    )
    add(
        "step_zero_length",
        "step 1 duration 0",
        patch(base, ST + SS, "<I", 0),
        line(E.E_STEP_DURATION, offset=ST + SS, step=1),
    )
    add(
        "step_not_pwm_multiple",
        "step 2 duration 15050 ticks, PWM period 100",
        patch(base, ST + 2 * SS, "<I", 15050),
        line(E.E_STEP_DURATION, offset=ST + 2 * SS, step=2),
    )
    add(
        "duty_above_max",
        "step 0 channel 2 duty 1001 (max_duty 1000)",
        patch(base, ST + 4 + 4, "<H", 1001),
        line(E.E_DUTY, offset=ST + 8, step=0, channel=2),
    )
    add(
        "duty_above_type_max",
        "coil type max_duty_pm 800: step 0 drives channel 0 at 1000",
        patch(base, CT + 8, "<H", 800),
        line(E.E_DUTY, offset=ST + 4, step=0, channel=0),
    )
    add(
        "duty_too_small",
        "step 1 channel 0 duty 9: floor(100 * 9 / 1000) = 0 ticks",
        patch(base, ST + SS + 4, "<H", 9),
        line(E.E_DUTY_TOO_SMALL, offset=ST + SS + 4, step=1, channel=0),
    )
    add(
        "channels_on",
        "step 2 drives all 3 channels, max_channels_on 2",
        patch_bytes(base, ST + 2 * SS + 4, struct.pack("<3H", 500, 500, 500)),
        line(E.E_CHANNELS_ON, offset=ST + 2 * SS, step=2),
    )

    # --- run-check failures (structurally valid, correct CRC) -----------------------------
    # T1: max_on 10 s, cooldown 0.5 s + 1.0 x on-time, burst 20 s, sustain 50 %, 60 K of 80 K.
    # PWM period 10 ms = 100 ticks; periods count from 0 at the start of the run.
    add(
        "on_time_first_run",
        "X on for 10.5 s in one step (max_on 10 s)",
        run_check_table_bytes(
            tiny("""
[patterns.long]
repeat = 1
steps = [ { on = ["Y"], duration = "1 s" }, { on = ["X"], duration = "10.5 s" },
          { on = [], duration = "20 s" } ]
""")
        ),
        line(E.E_ON_TIME, pattern=0, step=1, channel=0, period=100 + 1000),
    )
    add(
        "on_time_wrap",
        "X on 6 s in the last and 6 s in the first step: 12 s only across the wrap",
        run_check_table_bytes(
            tiny("""
[patterns.wrap]
repeat = "forever"
steps = [ { on = ["X"], duration = "6 s" }, { on = [], duration = "30 s" },
          { on = ["X"], duration = "6 s" } ]
""")
        ),
        line(E.E_ON_TIME, pattern=0, step=0, channel=0, period=4200 + 400),
    )
    add(
        "cooldown_rerun",
        "X on 5 s then 2 s off: the back-to-back rerun starts X too early",
        run_check_table_bytes(
            tiny("""
[patterns.again]
repeat = 1
steps = [ { on = ["X"], duration = "5 s" }, { on = ["Y"], duration = "2 s" } ]
""")
        ),
        line(E.E_COOLDOWN, pattern=0, step=0, channel=0, period=700),
    )
    add(
        "cooldown_in_run",
        "Y on 1 s, off 1 s, on again: needs 1.5 s",
        run_check_table_bytes(
            tiny("""
[patterns.tooSoon]
repeat = 1
steps = [ { on = ["Y"], duration = "1 s" }, { on = [], duration = "1 s" },
          { on = ["Y"], duration = "1 s" }, { on = [], duration = "30 s" } ]
""")
        ),
        line(E.E_COOLDOWN, pattern=0, step=2, channel=1, period=200),
    )
    # budget: burst 3 s, sustain 10 %: on 4 s continuously empties it within the first run
    budget_type = TYPE_SMALL.replace('budget_burst = "20 s"', 'budget_burst = "3 s"').replace(
        'budget_sustain = "50 %"', 'budget_sustain = "10 %"'
    )
    add(
        "budget_first_run",
        "Z on 4 s, burst 3 s at 10 % sustain",
        run_check_table_bytes(
            tiny(
                """
[patterns.drain]
repeat = 1
steps = [ { on = ["Z"], duration = "4 s" }, { on = [], duration = "60 s" } ]
""",
                types=budget_type,
            )
        ),
        line(E.E_BUDGET, pattern=0, step=0, channel=2, period=333),
    )
    # budget over many runs: on 2 s of every 3.5 s (57 %) against a 50 % sustain and 20 s burst
    add(
        "budget_many_runs",
        "X on 57 % of the time against 50 % sustain: empties after many runs",
        run_check_table_bytes(
            tiny(
                """
[patterns.greedy]
repeat = "forever"
steps = [ { on = ["X"], duration = "2 s" }, { on = [], duration = "1.5 s" } ]
""",
                types=TYPE_SMALL.replace("cooldown_ratio = 1.0", "cooldown_ratio = 0.5").replace(
                    'cooldown = "0.5 s"', 'cooldown = "0.2 s"'
                ),
            )
        ),
        "E_BUDGET",
    )
    # thermal at once: 0.2 W x 600 K/W = 120 K steady at full duty, limit 80 K
    hot = TYPE_SMALL.replace('power = "0.1 W"', 'power = "0.2 W"')
    add(
        "thermal_first_run",
        "steady rise 120 K at full duty, max_rise 80 K: 1 s on heats past it",
        run_check_table_bytes(
            tiny(
                """
[patterns.hot]
repeat = 1
steps = [ { on = ["X"], duration = "3 s" }, { on = [], duration = "20 s" } ]
""",
                types=hot,
            )
        ),
        "E_THERMAL",
    )
    # thermal after many cycles: tau 20 s, 100 K steady at full duty, 50 % duty -> ~50 K mean
    slow = thermal_type("T1", "20 s", "1 W", "100 K/W", "45 K", "30 K")
    add(
        "thermal_many_cycles",
        "tau 20 s: each cycle stays cool, the 45 K limit is reached later",
        run_check_table_bytes(
            tiny(
                """
[patterns.creep]
repeat = "forever"
steps = [ { on = ["X"], duration = "1 s" }, { on = [], duration = "1 s" } ]
""",
                types=slow,
            )
        ),
        "E_THERMAL",
    )
    # not steady: one step of 2 100 000 periods (P = 1 tick): the second snapshot would be at
    # period 4 200 000 > 2^22, so the check stops at period 4 194 304 (still in step 0).
    long_type = thermal_type(
        "T1", "1 ms", "0.1 W", "100 K/W", "20 K", "5 K", burst="400 s", max_on="1000 s"
    )
    add(
        "not_steady",
        "one 210 s step at a 1-tick PWM period: no second snapshot within 2^22",
        run_check_table_bytes(
            tiny(
                """
[patterns.endless]
repeat = "forever"
steps = [ { on = ["X"], duration = "210 s" } ]
""",
                types=long_type,
                pwm="100 us",
            )
        ),
        line(E.E_NOT_STEADY, pattern=0, step=0, period=1 << 22),
    )
    # the second pattern fails, the first is fine: the pattern index is reported
    add(
        "second_pattern",
        "pattern 0 is fine, pattern 1 breaks on-time",
        run_check_table_bytes(
            tiny("""
[patterns.ok]
repeat = "forever"
steps = [ { on = ["Y"], duration = "1 s" }, { on = [], duration = "2 s" } ]

[patterns.bad]
repeat = "forever"
steps = [ { on = ["Z"], duration = "11 s" }, { on = [], duration = "30 s" } ]
""")
        ),
        line(E.E_ON_TIME, pattern=1, step=0, channel=2, period=1000),
    )
    # one period longer than steady_at_cap: the second snapshot would be at 2^22 + 2
    add(
        "not_steady_by_one",
        "steady_at_cap with one more period: no snapshot repeats within 2^22 periods",
        run_check_table_bytes(cap_source((1 << 21) - 999)),
        line(E.E_NOT_STEADY, pattern=0, step=1, period=1 << 22),
    )
    add(
        "same_period_two_channels",
        "Y and Z break on-time in the same period: the lower channel (Y) is reported",
        run_check_table_bytes(
            tiny("""
[patterns.both]
repeat = 1
steps = [ { on = ["X"], duration = "1 s" }, { on = ["Y", "Z"], duration = "12 s" },
          { on = [], duration = "30 s" } ]
""")
        ),
        line(E.E_ON_TIME, pattern=0, step=1, channel=1, period=100 + 1000),
    )
    add(
        "cooldown_next_repetition",
        "repeat 3: X needs 1.5 s of cooldown but repetition 2 of the first run starts it after 1 s",
        run_check_table_bytes(
            tiny("""
[patterns.reps]
repeat = 3
steps = [ { on = ["X"], duration = "1 s" }, { on = [], duration = "1 s" } ]
""")
        ),
        line(E.E_COOLDOWN, pattern=0, step=0, channel=0, period=200),
    )
    # 60 % PWM duty against a 50 % sustain and a 0.5 s burst: 0.1 s lost per second on
    add(
        "budget_partial_duty",
        "60 % PWM duty drains a 0.5 s burst at 50 % sustain in about 5 s (duty counts, not on)",
        run_check_table_bytes(
            tiny(
                """
[patterns.pwm]
repeat = 1
steps = [ { on = ["X"], duration = "8 s", duty = "60 %" }, { on = [], duration = "30 s" } ]
""",
                types=TYPE_SMALL.replace('budget_burst = "20 s"', 'budget_burst = "0.5 s"'),
            )
        ),
        "E_BUDGET",
    )
    add(
        "thermal_partial_duty",
        "200 K steady rise at full duty: 50 % PWM duty still settles above the 80 K limit",
        run_check_table_bytes(
            tiny(
                """
[patterns.half]
repeat = 1
steps = [ { on = ["Z"], duration = "6 s", duty = "50 %" }, { on = [], duration = "30 s" } ]
""",
                types=TYPE_SMALL.replace('r_thermal = "600 K/W"', 'r_thermal = "2000 K/W"'),
            )
        ),
        "E_THERMAL",
    )

    # 32-bit saturation (spec 4.2): P = 65535 ticks, need_cool and on_run near 2^32
    def sat_table(base: int, max_on: int, steps: list[int]) -> bytes:
        ct = CoilType("SAT", 1000, 1000, max_on, base, 4_000_000, 1000, 65535, 0, 1, 0)
        P = 65535
        t = Table(
            tick_us=100,
            pwm_period_ticks=P,
            max_channels_on=1,
            coil_types=[ct],
            channels=[("X", 0)],
            patterns=[Pattern("sat", 0, len(steps) + 1, 0, 0)],
            steps=[(n * P, [1000]) for n in steps] + [(3 * P, [0])],
        )
        return encode(t)

    add(
        "saturated_need_cool",
        "on 65536 periods of 65535 ticks, cooldown base 0xFFFFFF00: need_cool saturates",
        sat_table(0xFFFFFF00, 0xFFFFFFFF, [32_768, 32_768]),
        line(E.E_COOLDOWN, pattern=0, step=0, channel=0, period=65_539),
    )
    add(
        "saturated_on_run",
        "on_run saturates at 0xFFFFFFFE after 65537 periods; then SAT + P > max_on 0xFFFFFFFF",
        sat_table(0, 0xFFFFFFFF, [30_000, 30_000, 30_000]),
        line(E.E_ON_TIME, pattern=0, step=2, channel=0, period=65_537),
    )
    return out


# --- invalid sources --------------------------------------------------------------------------


def invalid_sources() -> dict[str, tuple[str, str, str]]:
    """name -> (about, source text, substring the error message must contain)."""
    ok_pat = '\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "1 s" } ]\n'
    cases = {
        "unknown_coil": (
            "a step names a coil the robot does not have",
            tiny(
                '\n[patterns.walk]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "1 s" },'
                ' { on = ["Q"], duration = "1 s" } ]\n'
            ),
            'patterns.walk.steps[1].on[0]: coil "Q" is not on this robot',
        ),
        "zero_length_step": (
            "a step of 0 s",
            tiny('\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "0 s" } ]\n'),
            "patterns.p.steps[0].duration: a step must last longer than 0 s",
        ),
        "missing_unit": (
            "a duration without its unit",
            tiny('\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X"], duration = 4 } ]\n'),
            "patterns.p.steps[0].duration: 4 has no unit",
        ),
        "missing_unit_limit": (
            "a coil limit without its unit",
            tiny(ok_pat, types=TYPE_SMALL.replace('max_on = "10 s"', "max_on = 10")),
            "coil_types.T1.max_on: 10 has no unit",
        ),
        "unknown_key": (
            "a misspelt key in a step",
            tiny('\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X"], durration = "1 s" } ]\n'),
            "patterns.p.steps[0].durration: unknown key 'durration'",
        ),
        "unknown_key_type": (
            "a misspelt coil-type key",
            tiny(ok_pat, types=TYPE_SMALL.replace("max_rise", "max_raise")),
            "coil_types.T1.max_raise: unknown key 'max_raise'",
        ),
        "channel_out_of_range": (
            "a coil on channel 3 of a 3-channel robot",
            tiny(
                ok_pat,
                coils='X = { channel = 0, type = "T1" }\n'
                'Y = { channel = 1, type = "T1" }\n'
                'Z = { channel = 3, type = "T1" }',
            ),
            "coils.Z.channel: 3 is out of range 0..2",
        ),
        "duplicate_channel": (
            "two coils on one channel",
            tiny(
                ok_pat,
                coils='X = { channel = 0, type = "T1" }\n'
                'Y = { channel = 1, type = "T1" }\n'
                'Z = { channel = 1, type = "T1" }',
            ),
            'coils.Z.channel: channel 1 is already used by coil "Y"',
        ),
        "step_not_pwm_multiple": (
            "a 15 ms step with a 10 ms PWM period",
            tiny('\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "15 ms" } ]\n'),
            "patterns.p.steps[0].duration: step duration 15 ms is not a whole, non-zero number "
            "of PWM periods",
        ),
        "duty_above_max": (
            "a duty above the coil type's max_duty",
            tiny(
                '\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "1 s" } ]\n',
                types=TYPE_SMALL.replace('max_duty = "100 %"', 'max_duty = "80 %"'),
            ),
            "patterns.p.steps[0].duty: duty 100 % for coil X is above its type T1's max_duty 80 %",
        ),
        "too_many_on": (
            "three coils on, max_channels_on 2",
            tiny(
                '\n[patterns.p]\nrepeat = 1\nsteps = [ { on = ["X", "Y", "Z"], duration = "1 s"'
                " } ]\n"
            ),
            "patterns.p.steps[0]: 3 coils on (X, Y, Z), robot.max_channels_on is 2",
        ),
        "unknown_coil_type": (
            "a coil of an undefined type",
            tiny(
                ok_pat,
                coils='X = { channel = 0, type = "T1" }\n'
                'Y = { channel = 1, type = "T2" }\n'
                'Z = { channel = 2, type = "T1" }',
            ),
            'coils.Y.type: unknown coil type "T2"',
        ),
        "run_check_cooldown": (
            "a jump without its rest step: the back-to-back rerun breaks the cooldown",
            tiny(
                '\n[patterns.jump]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "4 s" },'
                ' { on = ["Y"], duration = "1 s" } ]\n'
            ),
            "patterns.jump.steps[0]: coil X is switched on again only 1 s after its last on-run",
        ),
        "bad_name": (
            "a pattern name with a space",
            tiny(
                '\n[patterns."my walk"]\nrepeat = 1\nsteps = [ { on = ["X"], duration = "1 s" } ]\n'
            ),
            "pattern name 'my walk' must be 1 to 15 characters",
        ),
    }
    return cases


# --- writing ------------------------------------------------------------------------------------


def build() -> dict[Path, bytes]:
    """Every file of the vector tree, path relative to tests/vectors -> content."""
    files: dict[Path, bytes] = {}
    for name, (about, make) in VALID.items():
        text = make()
        src = parse_source(text, f"{name}/source.toml")
        res = compile_source(src)
        table = validate(res.data)
        d = Path("valid") / name
        files[d / "source.toml"] = text.encode()
        files[d / "table.bin"] = res.data
        files[d / "expected.txt"] = canonical_text(table).encode()
        files[d / "about.txt"] = (about + "\n").encode()
    binaries = invalid_binaries()
    for name, bad in binaries.items():
        try:
            validate(bad.data)
        except TableError as e:
            got = e.line()
        else:
            raise SystemExit(f"invalid/{name}: the table is valid")
        if bad.expect.startswith("E_") and " " not in bad.expect:
            if not got.startswith(bad.expect + " "):
                raise SystemExit(f"invalid/{name}: expected {bad.expect}, validator says {got}")
        elif got != bad.expect:
            raise SystemExit(f"invalid/{name}: expected {bad.expect}, validator says {got}")
        d = Path("invalid") / name
        files[d / "table.bin"] = bad.data
        files[d / "error.txt"] = (got + "\n").encode()
        files[d / "about.txt"] = (bad.about + "\n").encode()
    for name, (about, text, expect) in invalid_sources().items():
        name = "source_" + name
        if name in binaries:
            raise SystemExit(f"invalid/{name}: both a binary and a source case")
        try:
            compile_source(parse_source(text, "source.toml"))
        except SourceError as e:
            if expect not in str(e):
                raise SystemExit(f"invalid/{name}: message {str(e)!r} lacks {expect!r}") from None
        else:
            raise SystemExit(f"invalid/{name}: the source compiles")
        d = Path("invalid") / name
        files[d / "source.toml"] = text.encode()
        files[d / "error.txt"] = f"SOURCE {expect}\n".encode()
        files[d / "about.txt"] = (about + "\n").encode()
    return files


def main(argv: list[str]) -> int:
    check = "--check" in argv
    files = build()
    on_disk = {
        p.relative_to(HERE): p.read_bytes()
        for top in ("valid", "invalid")
        if (HERE / top).exists()
        for p in (HERE / top).rglob("*")
        if p.is_file()
    }
    if check:
        diff = sorted(set(files) ^ set(on_disk)) + sorted(
            p for p in files if p in on_disk and files[p] != on_disk[p]
        )
        for p in diff:
            print(f"differs: {p}")
        return 1 if diff else 0
    for top in ("valid", "invalid"):
        if (HERE / top).exists():
            shutil.rmtree(HERE / top)
    for rel, content in sorted(files.items()):
        path = HERE / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)
    nv = len(VALID)
    print(
        f"wrote {nv} valid and {len({p.parts[1] for p in files if p.parts[0] == 'invalid'})} "
        f"invalid vectors"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
