"""Pattern table v1 (docs/spec/pattern-table.md): encode, decode with validation, canonical text."""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass
from enum import IntEnum

__all__ = [
    "ErrorCode",
    "TableError",
    "CoilType",
    "Pattern",
    "Table",
    "encode",
    "decode",
    "validate",
    "canonical_text",
    "crc32",
    "NAME_CHARS",
    "MAX_CHANNELS",
    "MAX_COIL_TYPES",
    "MAX_PATTERNS",
    "MAX_STEPS",
]

MAGIC = b"SMAT"
VERSION = 1
HEADER_SIZE = 32
COIL_TYPE_SIZE = 40
CHANNEL_SIZE = 12
PATTERN_SIZE = 24
MIN_BYTES = 36
MAX_CHANNELS = 22
MAX_COIL_TYPES = 8
MAX_PATTERNS = 16
MAX_STEPS = 256
COIL_TYPE_NAME_LEN = 8
CHANNEL_NAME_LEN = 10
PATTERN_NAME_LEN = 16
NAME_CHARS = frozenset(b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-.+")


class ErrorCode(IntEnum):
    """Error codes of spec section 5; the values are part of the contract."""

    OK = 0
    E_TRUNCATED = 1
    E_MAGIC = 2
    E_VERSION = 3
    E_HEADER_SIZE = 4
    E_LENGTH = 5
    E_CRC = 6
    E_TICK = 7
    E_PWM_PERIOD = 8
    E_CHANNEL_COUNT = 9
    E_COIL_TYPE_COUNT = 10
    E_PATTERN_COUNT = 11
    E_MAX_CHANNELS_ON = 12
    E_NAME = 13
    E_COIL_LIMIT = 14
    E_COIL_TYPE_REF = 15
    E_PATTERN_RANGE = 16
    E_END_ACTION = 17
    E_STEP_DURATION = 18
    E_DUTY = 19
    E_DUTY_TOO_SMALL = 20
    E_CHANNELS_ON = 21
    E_COOLDOWN = 22
    E_ON_TIME = 23
    E_BUDGET = 24
    E_THERMAL = 25
    E_STEP_COUNT = 26
    E_NOT_STEADY = 27
    E_RESERVED = 28


_DESCRIPTIONS = {
    ErrorCode.E_TRUNCATED: "table is truncated",
    ErrorCode.E_MAGIC: 'bad magic (not "SMAT")',
    ErrorCode.E_VERSION: "unsupported table version",
    ErrorCode.E_HEADER_SIZE: "bad header size",
    ErrorCode.E_LENGTH: "total_length does not match",
    ErrorCode.E_CRC: "CRC mismatch (table corrupt)",
    ErrorCode.E_TICK: "tick_us out of range",
    ErrorCode.E_PWM_PERIOD: "pwm_period_ticks is 0",
    ErrorCode.E_CHANNEL_COUNT: "channel_count out of range 1..22",
    ErrorCode.E_COIL_TYPE_COUNT: "coil_type_count out of range 1..8",
    ErrorCode.E_PATTERN_COUNT: "pattern_count out of range 1..16",
    ErrorCode.E_MAX_CHANNELS_ON: "max_channels_on out of range",
    ErrorCode.E_NAME: "bad or duplicate name",
    ErrorCode.E_COIL_LIMIT: "coil type limit out of range",
    ErrorCode.E_COIL_TYPE_REF: "channel refers to a missing coil type",
    ErrorCode.E_PATTERN_RANGE: "pattern step range out of bounds",
    ErrorCode.E_END_ACTION: "unknown end action",
    ErrorCode.E_STEP_DURATION: "step duration not a non-zero multiple of the PWM period",
    ErrorCode.E_DUTY: "duty above the coil type's max_duty",
    ErrorCode.E_DUTY_TOO_SMALL: "duty too small for one tick of the PWM period",
    ErrorCode.E_CHANNELS_ON: "too many channels on",
    ErrorCode.E_COOLDOWN: "coil switched on again before its cooldown",
    ErrorCode.E_ON_TIME: "coil would exceed its maximum on-time",
    ErrorCode.E_BUDGET: "coil would exceed its duty budget",
    ErrorCode.E_THERMAL: "coil would exceed its thermal limit",
    ErrorCode.E_STEP_COUNT: "step_count out of range 1..256",
    ErrorCode.E_NOT_STEADY: "run check did not reach a steady state within 2^22 periods",
    ErrorCode.E_RESERVED: "reserved field not zero",
}


class TableError(Exception):
    """A table failed validation: the spec's code plus its location (-1 = does not apply)."""

    def __init__(
        self,
        code: ErrorCode,
        offset: int = -1,
        pattern: int = -1,
        step: int = -1,
        channel: int = -1,
        period: int = -1,
        detail: str = "",
    ):
        self.code = ErrorCode(code)
        self.offset = offset
        self.pattern = pattern
        self.step = step
        self.channel = channel
        self.period = period
        self.detail = detail
        super().__init__(self.message())

    @property
    def location(self) -> tuple[int, int, int, int, int]:
        return (self.offset, self.pattern, self.step, self.channel, self.period)

    def line(self) -> str:
        """The one-line form used by the golden vectors' error.txt (spec section 3 fields)."""

        def f(v: int) -> str:
            return "-" if v < 0 else str(v)

        return (
            f"{self.code.name} offset={f(self.offset)} pattern={f(self.pattern)} "
            f"step={f(self.step)} channel={f(self.channel)} period={f(self.period)}"
        )

    def message(self) -> str:
        text = f"{self.line()}: "
        return text + (self.detail or _DESCRIPTIONS.get(self.code, self.code.name))


@dataclass
class CoilType:
    """Limits of one coil type, in the table's integer units (spec 2.2)."""

    name: str
    max_duty_pm: int
    cooldown_pm: int
    max_on_ticks: int
    cooldown_base_ticks: int
    budget_burst_ticks: int
    budget_sustain_pm: int
    heat_cool_q16: int
    heat_gain_mk: int
    heat_limit_mk: int
    heat_resume_mk: int


@dataclass
class Pattern:
    """One pattern record (spec 2.4); its steps are table.steps[first_step:first_step+count]."""

    name: str
    first_step: int
    step_count: int
    repeat: int = 0
    end_action: int = 0


@dataclass
class Table:
    """A whole table. ``steps`` holds (duration_ticks, [duty_pm per channel]) per step.

    ``channels`` holds (coil name, coil type index) per channel, channel 0 first. ``crc`` and
    ``length`` are filled in by ``decode`` (and ``encode`` does not need them).
    """

    tick_us: int
    pwm_period_ticks: int
    max_channels_on: int
    coil_types: list[CoilType]
    channels: list[tuple[str, int]]
    patterns: list[Pattern]
    steps: list[tuple[int, list[int]]]
    crc: int = 0
    length: int = 0

    @property
    def channel_count(self) -> int:
        return len(self.channels)

    def pattern_steps(self, p: int) -> list[tuple[int, list[int]]]:
        pat = self.patterns[p]
        return self.steps[pat.first_step : pat.first_step + pat.step_count]

    def channel_type(self, c: int) -> CoilType:
        return self.coil_types[self.channels[c][1]]

    def pattern_index(self, name: str) -> int:
        for i, p in enumerate(self.patterns):
            if p.name == name:
                return i
        raise KeyError(name)


def crc32(data: bytes) -> int:
    """CRC-32/ISO-HDLC (spec 2.7); crc32(b"123456789") == 0xCBF43926."""
    return binascii.crc32(data) & 0xFFFFFFFF


def computed_length(channels: int, coil_types: int, patterns: int, steps: int) -> int:
    """Size in bytes of a table with these counts (spec 2)."""
    return (
        HEADER_SIZE
        + COIL_TYPE_SIZE * coil_types
        + CHANNEL_SIZE * channels
        + PATTERN_SIZE * patterns
        + (4 + 2 * channels) * steps
        + 4
    )


def _name_bytes(name: str, n: int) -> bytes:
    b = name.encode("ascii")
    return b + b"\0" * (n - len(b))


def encode(table: Table, *, check_names: bool = True) -> bytes:
    """Serialise ``table`` to v1 bytes with a correct CRC and total_length.

    The encoder writes what it is given (so tests can build invalid tables); it only refuses
    what cannot be written at all (a value that does not fit its field). Use ``validate`` on
    the result to know whether a board would accept it.
    """
    nch, nct, npat, nst = (
        len(table.channels),
        len(table.coil_types),
        len(table.patterns),
        len(table.steps),
    )
    total = computed_length(nch, nct, npat, nst)
    out = bytearray()
    out += MAGIC
    out += struct.pack(
        "<HHIHHBBBBHHII",
        VERSION,
        HEADER_SIZE,
        total,
        table.tick_us,
        table.pwm_period_ticks,
        nch,
        nct,
        npat,
        table.max_channels_on,
        nst,
        0,
        0,
        0,
    )
    for ct in table.coil_types:
        out += _fit_name(ct.name, COIL_TYPE_NAME_LEN, check_names)
        out += struct.pack(
            "<HHIIIHHIII",
            ct.max_duty_pm,
            ct.cooldown_pm,
            ct.max_on_ticks,
            ct.cooldown_base_ticks,
            ct.budget_burst_ticks,
            ct.budget_sustain_pm,
            ct.heat_cool_q16,
            ct.heat_gain_mk,
            ct.heat_limit_mk,
            ct.heat_resume_mk,
        )
    for name, type_index in table.channels:
        out += _fit_name(name, CHANNEL_NAME_LEN, check_names)
        out += struct.pack("<BB", type_index, 0)
    for p in table.patterns:
        out += _fit_name(p.name, PATTERN_NAME_LEN, check_names)
        out += struct.pack("<HHHBB", p.first_step, p.step_count, p.repeat, p.end_action, 0)
    for duration, duties in table.steps:
        if len(duties) != nch:
            raise ValueError(f"step has {len(duties)} duties for {nch} channels")
        out += struct.pack(f"<I{nch}H", duration, *duties)
    out += struct.pack("<I", crc32(bytes(out)))
    assert len(out) == total
    return bytes(out)


def _fit_name(name: str, n: int, check: bool) -> bytes:
    b = name.encode("ascii")
    if len(b) > n:
        raise ValueError(f"name {name!r} is longer than its {n}-byte field")
    if check and (not 1 <= len(b) <= n - 1 or any(ch not in NAME_CHARS for ch in b)):
        raise ValueError(f"name {name!r} is not 1..{n - 1} characters of A-Z a-z 0-9 _ - . +")
    return b + b"\0" * (n - len(b))


def name_ok(field_bytes: bytes) -> bool:
    """Spec 2.6: 1..n-1 allowed characters, then only NUL bytes to the end of the field."""
    n = len(field_bytes)
    i = 0
    while i < n and field_bytes[i] != 0:
        if field_bytes[i] not in NAME_CHARS:
            return False
        i += 1
    if i == 0 or i == n:
        return False
    return all(b == 0 for b in field_bytes[i:])


def _first_duplicate(names: list[bytes]) -> int:
    seen: set[bytes] = set()
    for j, nm in enumerate(names):
        if nm in seen:
            return j
        seen.add(nm)
    return -1


def decode(data: bytes) -> Table:
    """Parse ``data`` with the structural checks of spec section 3 steps 1-5, in that order.

    Raises ``TableError`` (code and location exactly as the C validator reports them) on the
    first error. Does not run the worst-case run check: use ``validate`` for that.
    """
    data = bytes(data)
    n = len(data)
    if n < MIN_BYTES:
        raise TableError(ErrorCode.E_TRUNCATED, offset=n)
    if data[0:4] != MAGIC:
        raise TableError(ErrorCode.E_MAGIC, offset=0)
    version, header_size, total = struct.unpack_from("<HHI", data, 4)
    if version != VERSION:
        raise TableError(ErrorCode.E_VERSION, offset=4, detail=f"version {version}")
    if header_size != HEADER_SIZE:
        raise TableError(ErrorCode.E_HEADER_SIZE, offset=6)
    if n < total:
        raise TableError(ErrorCode.E_TRUNCATED, offset=n, detail=f"{n} of {total} bytes")
    if n > total:
        raise TableError(ErrorCode.E_LENGTH, offset=8, detail=f"{n} bytes for {total}")
    crc = crc32(data[: total - 4])
    stored = struct.unpack_from("<I", data, total - 4)[0]
    if crc != stored:
        raise TableError(
            ErrorCode.E_CRC, offset=total - 4, detail=f"computed 0x{crc:08X}, stored 0x{stored:08X}"
        )
    (tick_us, pwm, nch, nct, npat, max_on, nst, flags, res0, res1) = struct.unpack_from(
        "<HHBBBBHHII", data, 12
    )
    if not 1 <= tick_us <= 10000:
        raise TableError(ErrorCode.E_TICK, offset=12)
    if pwm == 0:
        raise TableError(ErrorCode.E_PWM_PERIOD, offset=14)
    if not 1 <= nch <= MAX_CHANNELS:
        raise TableError(ErrorCode.E_CHANNEL_COUNT, offset=16, detail=f"{nch} channels")
    if not 1 <= nct <= MAX_COIL_TYPES:
        raise TableError(ErrorCode.E_COIL_TYPE_COUNT, offset=17)
    if not 1 <= npat <= MAX_PATTERNS:
        raise TableError(ErrorCode.E_PATTERN_COUNT, offset=18)
    if not 1 <= max_on <= nch:
        raise TableError(ErrorCode.E_MAX_CHANNELS_ON, offset=19)
    if not 1 <= nst <= MAX_STEPS:
        raise TableError(ErrorCode.E_STEP_COUNT, offset=20)
    if flags != 0:
        raise TableError(ErrorCode.E_RESERVED, offset=22)
    if res0 != 0:
        raise TableError(ErrorCode.E_RESERVED, offset=24)
    if res1 != 0:
        raise TableError(ErrorCode.E_RESERVED, offset=28)
    if computed_length(nch, nct, npat, nst) != total:
        raise TableError(ErrorCode.E_LENGTH, offset=8, detail="does not match the counts")

    # Coil types: each field in table order; errors carry only the offset.
    coil_types: list[CoilType] = []
    for i in range(nct):
        o = HEADER_SIZE + COIL_TYPE_SIZE * i
        if not name_ok(data[o : o + COIL_TYPE_NAME_LEN]):
            raise TableError(ErrorCode.E_NAME, offset=o)
        f = struct.unpack_from("<HHIIIHHIII", data, o + 8)
        ct = CoilType(_name(data[o : o + 8]), *f)
        checks = (
            (8, 1 <= ct.max_duty_pm <= 1000),
            (12, ct.max_on_ticks >= 1),
            (20, 1 <= ct.budget_burst_ticks <= 4_000_000),
            (24, 1 <= ct.budget_sustain_pm <= 1000),
            (26, 1 <= ct.heat_cool_q16 <= 65535),
            (28, ct.heat_gain_mk <= 1_000_000_000),
            (32, 1 <= ct.heat_limit_mk <= 1_000_000_000),
            (36, ct.heat_resume_mk < ct.heat_limit_mk),
        )
        for off, ok in checks:
            if not ok:
                raise TableError(ErrorCode.E_COIL_LIMIT, offset=o + off)
        coil_types.append(ct)

    base = HEADER_SIZE + COIL_TYPE_SIZE * nct
    channels: list[tuple[str, int]] = []
    for c in range(nch):
        o = base + CHANNEL_SIZE * c
        if not name_ok(data[o : o + CHANNEL_NAME_LEN]):
            raise TableError(ErrorCode.E_NAME, offset=o, channel=c)
        type_index, reserved = data[o + 10], data[o + 11]
        if type_index >= nct:
            raise TableError(ErrorCode.E_COIL_TYPE_REF, offset=o + 10, channel=c)
        if reserved != 0:
            raise TableError(ErrorCode.E_RESERVED, offset=o + 11, channel=c)
        channels.append((_name(data[o : o + CHANNEL_NAME_LEN]), type_index))
    dup = _first_duplicate(
        [data[base + CHANNEL_SIZE * c : base + CHANNEL_SIZE * c + 10] for c in range(nch)]
    )
    if dup >= 0:
        raise TableError(
            ErrorCode.E_NAME,
            offset=base + CHANNEL_SIZE * dup,
            channel=dup,
            detail="duplicate channel name",
        )

    base += CHANNEL_SIZE * nch
    patterns: list[Pattern] = []
    for p in range(npat):
        o = base + PATTERN_SIZE * p
        if not name_ok(data[o : o + PATTERN_NAME_LEN]):
            raise TableError(ErrorCode.E_NAME, offset=o, pattern=p)
        first, count, repeat, end_action, reserved = struct.unpack_from("<HHHBB", data, o + 16)
        if count < 1 or first + count > nst:
            raise TableError(ErrorCode.E_PATTERN_RANGE, offset=o + 16, pattern=p)
        if end_action != 0:
            raise TableError(ErrorCode.E_END_ACTION, offset=o + 22, pattern=p)
        if reserved != 0:
            raise TableError(ErrorCode.E_RESERVED, offset=o + 23, pattern=p)
        patterns.append(Pattern(_name(data[o : o + 16]), first, count, repeat, end_action))
    dup = _first_duplicate(
        [data[base + PATTERN_SIZE * p : base + PATTERN_SIZE * p + 16] for p in range(npat)]
    )
    if dup >= 0:
        raise TableError(
            ErrorCode.E_NAME,
            offset=base + PATTERN_SIZE * dup,
            pattern=dup,
            detail="duplicate pattern name",
        )

    base += PATTERN_SIZE * npat
    step_size = 4 + 2 * nch
    steps: list[tuple[int, list[int]]] = []
    for s in range(nst):
        o = base + step_size * s
        duration = struct.unpack_from("<I", data, o)[0]
        if duration == 0 or duration % pwm != 0:
            raise TableError(ErrorCode.E_STEP_DURATION, offset=o, step=s)
        duties = list(struct.unpack_from(f"<{nch}H", data, o + 4))
        on = 0
        for c, d in enumerate(duties):
            if d > coil_types[channels[c][1]].max_duty_pm:
                raise TableError(ErrorCode.E_DUTY, offset=o + 4 + 2 * c, step=s, channel=c)
            if d > 0:
                if pwm * d // 1000 < 1:
                    raise TableError(
                        ErrorCode.E_DUTY_TOO_SMALL, offset=o + 4 + 2 * c, step=s, channel=c
                    )
                on += 1
        if on > max_on:
            raise TableError(
                ErrorCode.E_CHANNELS_ON, offset=o, step=s, detail=f"{on} on, max {max_on}"
            )
        steps.append((duration, duties))

    return Table(
        tick_us=tick_us,
        pwm_period_ticks=pwm,
        max_channels_on=max_on,
        coil_types=coil_types,
        channels=channels,
        patterns=patterns,
        steps=steps,
        crc=crc,
        length=total,
    )


def _name(field_bytes: bytes) -> str:
    return field_bytes.split(b"\0", 1)[0].decode("ascii")


def validate(data: bytes) -> Table:
    """Full validation as a board does it: ``decode`` plus the run check of every pattern."""
    from smadrive.limits import run_check_table

    table = decode(data)
    run_check_table(table)
    return table


def canonical_text(table: Table) -> str:
    """The canonical text form of spec section 7 (``\\n`` line endings, final newline)."""
    lines = [
        f"table v1 crc=0x{table.crc:08X} length={table.length} tick_us={table.tick_us} "
        f"pwm_period={table.pwm_period_ticks} channels={table.channel_count} "
        f"max_on={table.max_channels_on}"
    ]
    for i, ct in enumerate(table.coil_types):
        lines.append(
            f"type {i} {ct.name} max_duty={ct.max_duty_pm} max_on={ct.max_on_ticks} "
            f"cool_base={ct.cooldown_base_ticks} cool_pm={ct.cooldown_pm} "
            f"burst={ct.budget_burst_ticks} sustain={ct.budget_sustain_pm} "
            f"cool_q16={ct.heat_cool_q16} gain={ct.heat_gain_mk} limit={ct.heat_limit_mk} "
            f"resume={ct.heat_resume_mk}"
        )
    for i, (name, t) in enumerate(table.channels):
        lines.append(f"channel {i} {name} type={t}")
    for i, p in enumerate(table.patterns):
        end = "off" if p.end_action == 0 else str(p.end_action)
        lines.append(
            f"pattern {i} {p.name} steps={p.first_step}+{p.step_count} repeat={p.repeat} end={end}"
        )
    for i, (duration, duties) in enumerate(table.steps):
        lines.append(f"step {i} duration={duration} duty={','.join(str(d) for d in duties)}")
    return "\n".join(lines) + "\n"
