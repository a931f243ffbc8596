"""TOML pattern source (docs/pattern-source.md) to a checked model; errors name file and key."""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from smadrive.table import NAME_CHARS
from smadrive.units import UnitError, parse_quantity

__all__ = [
    "SourceError",
    "Robot",
    "CoilTypeSpec",
    "Coil",
    "StepSpec",
    "ShiftSpec",
    "PatternSpec",
    "Source",
    "load_source",
    "parse_source",
    "keypath",
    "split_keypath",
    "shift_period",
]

COIL_NAME_MAX = 9
COIL_TYPE_NAME_MAX = 7
PATTERN_NAME_MAX = 15
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


class SourceError(Exception):
    """An error in a pattern source: file, key path (mandatory), TOML line (when found)."""

    def __init__(self, path: str, key: str, message: str, line: int | None = None):
        self.path = path
        self.key = key
        self.msg = message
        self.line = line
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.path if self.line is None else f"{self.path}:{self.line}"
        return f"{where}: {self.key}: {self.msg}" if self.key else f"{where}: {self.msg}"


def keypath(*parts: str | int) -> str:
    """Join key parts into a dotted path; ints become [i], keys that need it are quoted."""
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            k = p if _BARE_KEY.match(p) else '"' + p.replace('"', '\\"') + '"'
            out += ("." if out else "") + k
    return out


@dataclass
class Robot:
    name: str
    channels: int
    tick: float  # s
    pwm_period: float  # s
    max_channels_on: int
    ring: list[str]


@dataclass
class CoilTypeSpec:
    """A coil type's limits in SI units, as written in the source."""

    name: str
    max_duty: float  # fraction
    max_on: float  # s
    cooldown: float  # s, base
    cooldown_ratio: float  # multiple of the on-time
    budget_burst: float  # s
    budget_sustain: float  # fraction
    power: float  # W
    r_thermal: float  # K/W
    tau: float  # s
    max_rise: float  # K
    resume_rise: float  # K


@dataclass
class Coil:
    name: str
    channel: int
    type: str


@dataclass
class StepSpec:
    """One explicit step: coils on with their duty (fraction), duration in s; key for errors."""

    on: dict[str, float]
    duration: float
    key: str
    duty_keys: frozenset[str] = frozenset()  # coils whose duty has its own key (duty.<coil>)


@dataclass
class ShiftSpec:
    """A generated pattern: ``base`` shifted by one coil per step along robot.ring."""

    base: list[str]
    step: float
    duty: float
    count: int | None
    key: str


@dataclass
class PatternSpec:
    name: str
    repeat: int  # 0 = forever
    end: str
    steps: list[StepSpec] | None
    shift: ShiftSpec | None
    key: str
    description: str = ""

    def expand(self, robot: Robot, step_override: float | None = None) -> list[StepSpec]:
        """The explicit steps (a shift pattern generated along robot.ring)."""
        if self.steps is not None:
            return self.steps
        sh = self.shift
        assert sh is not None
        ring = robot.ring
        idx = [ring.index(c) for c in sh.base]
        count = sh.count if sh.count is not None else shift_period(idx, len(ring))
        step = sh.step if step_override is None else step_override
        return [
            StepSpec(
                on={ring[(i + k) % len(ring)]: sh.duty for i in idx},
                duration=step,
                key=sh.key,
            )
            for k in range(count)
        ]


def shift_period(indices: list[int], ring_len: int) -> int:
    """Smallest k >= 1 such that shifting the set by k coils gives the same set (BF: 4 of 8)."""
    s = frozenset(indices)
    for k in range(1, ring_len + 1):
        if frozenset((i + k) % ring_len for i in s) == s:
            return k
    return ring_len


@dataclass
class Source:
    path: str
    text: str
    robot: Robot
    coil_types: dict[str, CoilTypeSpec]
    coils: dict[str, Coil]
    patterns: dict[str, PatternSpec]

    def error(self, key: str, message: str) -> SourceError:
        return SourceError(self.path, key, message, locate(self.text, key))

    def coil_on_channel(self, channel: int) -> Coil:
        for c in self.coils.values():
            if c.channel == channel:
                return c
        raise KeyError(channel)


def load_source(path: str | Path) -> Source:
    """Read and check a pattern source file; raises SourceError (never a bare exception)."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise SourceError(str(path), "", f"cannot read: {e.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SourceError(str(path), "", f"not UTF-8 text (byte {e.start})") from None
    return parse_source(text, p.name if p.name else str(path))


_TOML_LINE = re.compile(r"at line (\d+)")


def parse_source(text: str, path: str = "<source>") -> Source:
    """Check a pattern source given as text; ``path`` is used in messages."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = _TOML_LINE.search(str(e))
        raise SourceError(path, "", f"TOML syntax: {e}", int(m.group(1)) if m else None) from None
    return _Parser(path, text).parse(doc)


def locate(text: str, key: str) -> int | None:
    """Best-effort TOML line of ``key`` (a keypath) in ``text``; None when not found."""
    parts = split_keypath(key)
    if not parts:
        return None
    lines = text.splitlines()
    # longest table header that is a prefix of the path
    best_line, used = 0, 0
    for n in range(len(parts), 0, -1):
        names = [p for p in parts[:n] if isinstance(p, str)]
        if len(names) != n:
            continue
        for i, ln in enumerate(lines):
            h = _header(ln)
            if h is not None and h == names:
                best_line, used = i + 1, n
                break
        if used:
            break
    rest = parts[used:]
    if used and rest and isinstance(rest[0], int) and lines[best_line - 1].lstrip()[:2] == "[[":
        # array of tables: element i is the i-th [[...]] header of that name
        heads = [
            i + 1
            for i, ln in enumerate(lines)
            if ln.lstrip()[:2] == "[[" and _header(ln) == [p for p in parts[:used]]
        ]
        if rest[0] >= len(heads):
            return best_line
        best_line = heads[rest[0]]
        rest = rest[1:]
    pos_line = best_line  # 1-based line of the header (0 = top of file)
    found = pos_line if used else None
    # remaining parts: keys (search forward "key =") and indices (count '{' at depth 1)
    cur = max(pos_line - 1, 0)
    col = 0
    for part in rest:
        if isinstance(part, str):
            pat = re.compile(r"(^|[\s{,])" + re.escape(_quote_if(part)) + r"\s*=")
            hit = None
            for i in range(cur, len(lines)):
                h = _header(lines[i])
                if h is not None and i > cur and i + 1 != pos_line:
                    break
                m = pat.search(lines[i], col if i == cur else 0)
                if m:
                    hit = (i, m.end())
                    break
            if hit is None:
                return found
            cur, col = hit
            found = cur + 1
        else:
            hit = _nth_element(lines, cur, col, part)
            if hit is None:
                return found
            cur, col = hit
            found = cur + 1
    return found


def _quote_if(k: str) -> str:
    return k if _BARE_KEY.match(k) else '"' + k + '"'


def _significant(lines: list[str], line: int, col: int):
    """(line, col, char) of every character outside comments and whitespace; a string is
    reported once, as its opening quote."""
    for i in range(line, len(lines)):
        s = lines[i]
        j = col if i == line else 0
        while j < len(s):
            ch = s[j]
            if ch == "#":
                break
            if ch in "\"'":
                yield i, j, ch
                k = j + 1
                while k < len(s) and s[k] != ch:
                    k += 2 if s[k] == "\\" and ch == '"' else 1
                j = k + 1
                continue
            if not ch.isspace():
                yield i, j, ch
            j += 1


def _nth_element(lines: list[str], line: int, col: int, n: int) -> tuple[int, int] | None:
    """Position (line, col) of element n of the first array that starts after (line, col)."""
    depth = 0
    count = 0
    want_start = False
    for i, j, ch in _significant(lines, line, col):
        if depth == 0:
            if ch == "[":
                depth, want_start = 1, n == 0
            continue
        if want_start:
            if ch == "]" and depth == 1:
                return None
            return i, j
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
            if depth == 0:
                return None
        elif ch == "," and depth == 1:
            count += 1
            want_start = count == n
    return None


def _header(line: str) -> list[str] | None:
    s = line.strip()
    m = re.match(r"^\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$", s)
    if not m:
        return None
    out = []
    for part in re.findall(r'"((?:[^"\\]|\\.)*)"|\'([^\']*)\'|([A-Za-z0-9_-]+)', m.group(1)):
        out.append(next(x for x in part if x != "") if any(part) else "")
    return out


def split_keypath(key: str) -> list[str | int]:
    """Inverse of ``keypath``: 'a."b.c"[2]' -> ['a', 'b.c', 2]."""
    out: list[str | int] = []
    for m in re.finditer(r'"((?:[^"\\]|\\.)*)"|\[(\d+)\]|([A-Za-z0-9_-]+)', key):
        if m.group(1) is not None:
            out.append(m.group(1).replace('\\"', '"'))
        elif m.group(2) is not None:
            out.append(int(m.group(2)))
        else:
            out.append(m.group(3))
    return out


class _Parser:
    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text

    def err(self, key: str, message: str) -> SourceError:
        return SourceError(self.path, key, message, locate(self.text, key))

    # --- generic helpers -------------------------------------------------------------------
    def table(self, value: object, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.err(key, f"must be a table, got {_kind(value)}")
        return value

    def keys(self, t: dict, key: str, required: tuple[str, ...], optional: tuple[str, ...] = ()):
        for k in t:
            if k not in required and k not in optional:
                allowed = ", ".join(required + optional)
                raise self.err(
                    keypath(*split_keypath(key), k) if key else k,
                    f"unknown key {k!r} (allowed here: {allowed})",
                )
        for k in required:
            if k not in t:
                raise self.err(key, f"missing key {k!r}")

    def quantity(self, value: object, key: str, dim: str) -> float:
        try:
            return parse_quantity(value, dim)
        except UnitError as e:
            raise self.err(key, str(e)) from None

    def integer(self, value: object, key: str, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.err(key, f"must be an integer, got {_kind(value)}")
        if not lo <= value <= hi:
            raise self.err(key, f"{value} is out of range {lo}..{hi}")
        return value

    def string(self, value: object, key: str) -> str:
        if not isinstance(value, str):
            raise self.err(key, f"must be a string, got {_kind(value)}")
        return value

    def name(self, value: str, key: str, what: str, maxlen: int) -> str:
        b = value.encode("utf-8")
        if not 1 <= len(b) <= maxlen or any(c not in NAME_CHARS for c in b):
            raise self.err(
                key,
                f"{what} name {value!r} must be 1 to {maxlen} characters of A-Z a-z 0-9 _ - . +",
            )
        return value

    # --- sections -----------------------------------------------------------------------------
    def parse(self, doc: dict) -> Source:
        self.keys(doc, "", ("robot", "coil_types", "coils", "patterns"))
        robot = self.robot(self.table(doc["robot"], "robot"))
        coil_types = self.coil_types(self.table(doc["coil_types"], "coil_types"))
        coils = self.coils(self.table(doc["coils"], "coils"), robot, coil_types)
        for i, c in enumerate(robot.ring):
            if c not in coils:
                raise self.err(keypath("robot", "ring", i), f'coil "{c}" is not on this robot')
        patterns_t = self.table(doc["patterns"], "patterns")
        if not patterns_t:
            raise self.err("patterns", "no patterns defined")
        patterns = {n: self.pattern(n, v, robot, coils) for n, v in patterns_t.items()}
        return Source(self.path, self.text, robot, coil_types, coils, patterns)

    def robot(self, t: dict) -> Robot:
        self.keys(
            t, "robot", ("name", "channels", "tick", "pwm_period", "max_channels_on"), ("ring",)
        )
        name = self.string(t["name"], "robot.name")
        channels = self.integer(t["channels"], "robot.channels", 1, 22)
        tick = self.quantity(t["tick"], "robot.tick", "time")
        pwm = self.quantity(t["pwm_period"], "robot.pwm_period", "time")
        max_on = self.integer(t["max_channels_on"], "robot.max_channels_on", 1, channels)
        ring: list[str] = []
        if "ring" in t:
            if not isinstance(t["ring"], list) or not t["ring"]:
                raise self.err("robot.ring", "must be a non-empty list of coil names")
            for i, c in enumerate(t["ring"]):
                ring.append(self.string(c, keypath("robot", "ring", i)))
                if ring.count(ring[-1]) > 1:
                    raise self.err(keypath("robot", "ring", i), f'coil "{c}" is twice in the ring')
        return Robot(name, channels, tick, pwm, max_on, ring)

    _TYPE_KEYS = (
        ("max_duty", "fraction"),
        ("max_on", "time"),
        ("cooldown", "time"),
        ("cooldown_ratio", None),
        ("budget_burst", "time"),
        ("budget_sustain", "fraction"),
        ("power", "power"),
        ("r_thermal", "thermal_resistance"),
        ("tau", "time"),
        ("max_rise", "temperature_rise"),
        ("resume_rise", "temperature_rise"),
    )

    def coil_types(self, t: dict) -> dict[str, CoilTypeSpec]:
        if not t:
            raise self.err("coil_types", "no coil types defined")
        out = {}
        for name, v in t.items():
            key = keypath("coil_types", name)
            self.name(name, key, "coil type", COIL_TYPE_NAME_MAX)
            v = self.table(v, key)
            self.keys(v, key, tuple(k for k, _ in self._TYPE_KEYS), ("description",))
            vals = {}
            for k, dim in self._TYPE_KEYS:
                kk = keypath("coil_types", name, k)
                if dim is None:
                    x = v[k]
                    if isinstance(x, str):
                        vals[k] = self.quantity(x, kk, "fraction")
                    elif isinstance(x, int | float) and not isinstance(x, bool):
                        if not math.isfinite(x) or x < 0:
                            raise self.err(kk, f"{x} must be a non-negative number")
                        vals[k] = float(x)
                    else:
                        raise self.err(
                            kk,
                            f"must be a number (a multiple of the on-time) or "
                            f'a percentage such as "100 %", got {_kind(x)}',
                        )
                else:
                    vals[k] = self.quantity(v[k], kk, dim)
            if vals["resume_rise"] >= vals["max_rise"]:
                raise self.err(keypath("coil_types", name, "resume_rise"), "must be below max_rise")
            if not 0 < vals["max_duty"] <= 1:
                raise self.err(keypath("coil_types", name, "max_duty"), "must be in (0, 100 %]")
            if not 0 < vals["budget_sustain"] <= 1:
                raise self.err(
                    keypath("coil_types", name, "budget_sustain"), "must be in (0, 100 %]"
                )
            if vals["tau"] <= 0:
                raise self.err(keypath("coil_types", name, "tau"), "must be positive")
            out[name] = CoilTypeSpec(name, **vals)
        if len(out) > 8:
            raise self.err("coil_types", f"{len(out)} coil types, a table holds at most 8")
        return out

    def coils(self, t: dict, robot: Robot, types: dict[str, CoilTypeSpec]) -> dict[str, Coil]:
        out: dict[str, Coil] = {}
        by_channel: dict[int, str] = {}
        for name, v in t.items():
            key = keypath("coils", name)
            self.name(name, key, "coil", COIL_NAME_MAX)
            v = self.table(v, key)
            self.keys(v, key, ("channel", "type"), ("description",))
            ch = self.integer(
                v["channel"], keypath("coils", name, "channel"), 0, robot.channels - 1
            )
            if ch in by_channel:
                raise self.err(
                    keypath("coils", name, "channel"),
                    f'channel {ch} is already used by coil "{by_channel[ch]}"',
                )
            typ = self.string(v["type"], keypath("coils", name, "type"))
            if typ not in types:
                raise self.err(
                    keypath("coils", name, "type"),
                    f'unknown coil type "{typ}" (defined: {", ".join(types)})',
                )
            by_channel[ch] = name
            out[name] = Coil(name, ch, typ)
        for ch in range(robot.channels):
            if ch not in by_channel:
                raise self.err(
                    "coils",
                    f"channel {ch} has no coil (robot.channels = "
                    f"{robot.channels}: every channel needs one)",
                )
        return out

    def coil_ref(self, value: object, key: str, coils: dict[str, Coil]) -> str:
        name = self.string(value, key)
        if name not in coils:
            raise self.err(key, f'coil "{name}" is not on this robot')
        return name

    def duty(self, value: object, key: str) -> float:
        d = self.quantity(value, key, "fraction")
        if not 0 < d <= 1:
            raise self.err(key, f"duty {value!r} must be above 0 % and at most 100 %")
        return d

    def pattern(self, name: str, v: object, robot: Robot, coils: dict[str, Coil]) -> PatternSpec:
        key = keypath("patterns", name)
        self.name(name, key, "pattern", PATTERN_NAME_MAX)
        v = self.table(v, key)
        self.keys(v, key, ("repeat",), ("steps", "shift", "end", "description"))
        if ("steps" in v) == ("shift" in v):
            raise self.err(key, "needs exactly one of 'steps' (explicit) or 'shift' (generated)")
        rep = v["repeat"]
        if rep == "forever":
            repeat = 0
        else:
            repeat = (
                self.integer(rep, keypath("patterns", name, "repeat"), 1, 65535)
                if not isinstance(rep, str)
                else None
            )
            if repeat is None:
                raise self.err(
                    keypath("patterns", name, "repeat"),
                    f'must be a count 1..65535 or "forever", got {rep!r}',
                )
        end = v.get("end", "off")
        if end != "off":
            raise self.err(
                keypath("patterns", name, "end"),
                f'{end!r}: the only end action in table v1 is "off"',
            )
        desc = self.string(v.get("description", ""), keypath("patterns", name, "description"))
        steps = shift = None
        if "steps" in v:
            arr = v["steps"]
            skey = keypath("patterns", name, "steps")
            if not isinstance(arr, list) or not arr:
                raise self.err(skey, "must be a non-empty list of steps")
            steps = [
                self.step(s, keypath("patterns", name, "steps", i), coils)
                for i, s in enumerate(arr)
            ]
        else:
            shift = self.shift(v["shift"], keypath("patterns", name, "shift"), robot, coils)
        return PatternSpec(name, repeat, end, steps, shift, key, desc)

    def step(self, v: object, key: str, coils: dict[str, Coil]) -> StepSpec:
        v = self.table(v, key)
        self.keys(v, key, ("on", "duration"), ("duty",))
        on_list = v["on"]
        if not isinstance(on_list, list):
            raise self.err(
                keypath(*split_keypath(key), "on"),
                "must be a list of coil names ([] for a rest step)",
            )
        names: list[str] = []
        for i, c in enumerate(on_list):
            k = keypath(*split_keypath(key), "on", i)
            n = self.coil_ref(c, k, coils)
            if n in names:
                raise self.err(k, f'coil "{n}" is listed twice')
            names.append(n)
        duration = self.quantity(v["duration"], keypath(*split_keypath(key), "duration"), "time")
        if duration <= 0:
            raise self.err(
                keypath(*split_keypath(key), "duration"), "a step must last longer than 0 s"
            )
        dkey = keypath(*split_keypath(key), "duty")
        duty = v.get("duty", "100 %")
        on: dict[str, float] = {}
        if isinstance(duty, dict):
            for c in duty:
                k = keypath(*split_keypath(dkey), c)
                if c not in coils:
                    raise self.err(k, f'coil "{c}" is not on this robot')
                if c not in names:
                    raise self.err(k, f'coil "{c}" has a duty but is not in "on"')
            for n in names:
                on[n] = self.duty(duty[n], keypath(*split_keypath(dkey), n)) if n in duty else 1.0
        else:
            d = self.duty(duty, dkey)
            on = {n: d for n in names}
        return StepSpec(
            on, duration, key, frozenset(duty) if isinstance(duty, dict) else frozenset()
        )

    def shift(self, v: object, key: str, robot: Robot, coils: dict[str, Coil]) -> ShiftSpec:
        v = self.table(v, key)
        self.keys(v, key, ("base", "step"), ("duty", "count"))
        if not robot.ring:
            raise self.err(key, "a shift pattern needs robot.ring (the coil order to shift along)")
        base = v["base"]
        bkey = keypath(*split_keypath(key), "base")
        if not isinstance(base, list) or not base:
            raise self.err(bkey, "must be a non-empty list of coil names")
        names = []
        for i, c in enumerate(base):
            k = keypath(*split_keypath(bkey), i)
            n = self.coil_ref(c, k, coils)
            if n not in robot.ring:
                raise self.err(k, f'coil "{n}" is not in robot.ring, so it cannot be shifted')
            if n in names:
                raise self.err(k, f'coil "{n}" is listed twice')
            names.append(n)
        step = self.quantity(v["step"], keypath(*split_keypath(key), "step"), "time")
        if step <= 0:
            raise self.err(keypath(*split_keypath(key), "step"), "a step must last longer than 0 s")
        duty = self.duty(v.get("duty", "100 %"), keypath(*split_keypath(key), "duty"))
        count = None
        if "count" in v:
            count = self.integer(v["count"], keypath(*split_keypath(key), "count"), 1, 256)
        return ShiftSpec(names, step, duty, count, key)


def _kind(v: object) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int):
        return f"the integer {v}"
    if isinstance(v, float):
        return f"the number {v}"
    if isinstance(v, str):
        return f"the string {v!r}"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__
