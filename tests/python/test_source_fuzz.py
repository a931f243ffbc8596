"""Property tests (hypothesis) of the pattern compiler's front end on hostile input: mutated
TOML sources and random structures either compile to a valid table or raise SourceError
naming the file, never any other exception. SMA_FUZZ_EXAMPLES=N runs N examples per test
(bench/fuzz.sh); the default keeps the normal pytest run to a few seconds."""

from __future__ import annotations

import json
import os
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smadrive.compiler import compile_source
from smadrive.source import SourceError, parse_source
from smadrive.table import decode

from smadrive_testing import GOOD, SHIPPED

EXAMPLES = int(os.environ.get("SMA_FUZZ_EXAMPLES", "0")) or 60
PATH = "fuzz.toml"
SOURCES = [GOOD] + [p.read_text() for p in SHIPPED]
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
counts = {"examples": 0, "compiled": 0, "refused": 0}


def outcome(text: str) -> str:
    """Parse and compile `text`; 'compiled' or 'refused'. Anything else escapes and fails."""
    counts["examples"] += 1
    try:
        src = parse_source(text, PATH)
        result = compile_source(src)
    except SourceError as e:
        # The documented error: it names the file, and says what is wrong.
        assert e.path == PATH, e
        assert str(e).startswith(PATH) and e.msg, e
        counts["refused"] += 1
        return "refused"
    # A compiled table is one the validator accepts (decode is the structural check).
    table = decode(result.data)
    assert table.channel_count == src.robot.channels
    counts["compiled"] += 1
    return "compiled"


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    # bench/fuzz.sh reads this line (pytest -s); it is the number of examples actually run.
    print(
        f"\nsource fuzz: {counts['examples']} examples "
        f"({counts['compiled']} compiled, {counts['refused']} refused)"
    )


# ---- mutated sources ---------------------------------------------------------------------

# Tokens a hostile or careless author might put anywhere: wrong units, edge numbers, other
# types, TOML punctuation.
TOKENS = [
    '"0 s"',
    '"1 us"',
    '"-1 s"',
    '"1e400 s"',
    '"nan %"',
    '"inf K"',
    '"10"',
    '"100 %"',
    '"101 %"',
    '"0.00001 %"',
    '"1 parsec"',
    '"5 W"',
    '"0 K/W"',
    '"1e-9 s"',
    '"36000 s"',
    "0",
    "-1",
    "1e308",
    "nan",
    "inf",
    "true",
    "[]",
    "{}",
    '[""]',
    '["A", "A"]',
    '"forever"',
    "65536",
    "256",
    "23",
    '"ZZ"',
    '"I"',
    '""',
    "{ channel = 99 }",
    '{ type = "nope" }',
    "=",
    "[[x]]",
    "[patterns.",
    '"\\u0000"',
    "'lit'",
]


@st.composite
def mutated_source(draw, texts=None):
    """One of `texts` (default: the test source and every shipped one), damaged 1-4 times."""
    text = draw(st.sampled_from(texts or SOURCES))
    lines = text.split("\n")
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["value", "delete", "duplicate", "swap", "chars", "cut"]))
        line = lines[i]
        if action == "value" and "=" in line:
            key = line.split("=", 1)[0]
            lines[i] = key + "= " + draw(st.sampled_from(TOKENS))
        elif action == "value":
            # a quantity or number inside the line gets another one
            m = list(re.finditer(r'"[^"]*"|\b\d+(\.\d+)?\b', line))
            if m:
                g = draw(st.sampled_from(m))
                lines[i] = line[: g.start()] + draw(st.sampled_from(TOKENS)) + line[g.end() :]
        elif action == "delete":
            del lines[i]
            if not lines:
                lines = [""]
        elif action == "duplicate":
            lines.insert(i, line)
        elif action == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif action == "chars":
            at = draw(st.integers(0, len(line)))
            lines[i] = line[:at] + draw(st.text(max_size=6)) + line[at:]
        else:
            lines = lines[: i + 1]
            lines[-1] = line[: draw(st.integers(0, len(line)))]
    return "\n".join(lines)


@FUZZ
@given(mutated_source())
def test_a_mutated_source_compiles_or_is_refused_with_a_source_error(text):
    outcome(text)


# ---- random structures -------------------------------------------------------------------

NAMES = st.sampled_from(["A", "B", "C", "X", "T1", "walk", "a b", "é", "", "I" * 20])
SCALARS = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.sampled_from(TOKENS).map(lambda t: t.strip('"')),
    st.text(max_size=12),
)
QUANTITIES = st.builds(
    lambda x, u: f"{x:g} {u}",
    st.floats(-1e6, 1e6, allow_nan=False),
    st.sampled_from(["s", "ms", "us", "%", "W", "K/W", "K", "Hz", ""]),
)
VALUES = st.recursive(
    st.one_of(SCALARS, QUANTITIES),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(NAMES, inner, max_size=4)),
    max_leaves=12,
)


def coil_type_of(draw) -> dict:
    keys = [
        "max_duty",
        "max_on",
        "cooldown",
        "cooldown_ratio",
        "budget_burst",
        "budget_sustain",
        "power",
        "r_thermal",
        "tau",
        "max_rise",
        "resume_rise",
    ]
    good = {
        "max_duty": "100 %",
        "max_on": "10 s",
        "cooldown": "0.5 s",
        "cooldown_ratio": 1.0,
        "budget_burst": "20 s",
        "budget_sustain": "50 %",
        "power": "0.1 W",
        "r_thermal": "600 K/W",
        "tau": "1 s",
        "max_rise": "80 K",
        "resume_rise": "50 K",
    }
    out = {}
    for k in keys:
        choice = draw(st.integers(0, 9))
        if choice < 6:
            out[k] = good[k]
        elif choice < 9:
            out[k] = draw(st.one_of(QUANTITIES, SCALARS))
    return out


@st.composite
def structure(draw):
    """A source-shaped document with random sizes, names and values."""
    n = draw(st.integers(0, 24))
    coils = [chr(ord("A") + i) for i in range(min(n, 26))]
    doc = {
        "robot": {
            "name": draw(st.sampled_from(["r", "", "x" * 40])),
            "channels": draw(st.sampled_from([n, n + 1, 0, 23, -1])),
            "tick": draw(st.sampled_from(["100 us", "1 ms", "0 s", "1.5 us", "20 ms"])),
            "pwm_period": draw(st.sampled_from(["10 ms", "1 ms", "100 us", "7 s", "0 s"])),
            "max_channels_on": draw(st.integers(-1, 24)),
        },
        "coil_types": {draw(NAMES) or "T": coil_type_of(draw)},
        "coils": {},
        "patterns": {},
    }
    if draw(st.booleans()):
        doc["robot"]["ring"] = draw(st.lists(st.sampled_from(coils or ["A"]), max_size=9))
    tname = next(iter(doc["coil_types"]))
    for i, c in enumerate(coils):
        doc["coils"][c] = {"channel": draw(st.sampled_from([i, i, i, 0, n, -1])), "type": tname}
    for p in range(draw(st.integers(0, 3))):
        if draw(st.booleans()):
            steps = []
            for _ in range(draw(st.integers(0, 4))):
                steps.append(
                    {
                        "on": draw(st.lists(st.sampled_from(coils or ["A"]), max_size=4)),
                        "duration": draw(st.sampled_from(["1 s", "10 ms", "15 ms", "0 s", "1 us"])),
                    }
                )
            pat = {"steps": steps}
        else:
            pat = {
                "shift": {
                    "base": draw(st.lists(st.sampled_from(coils or ["A"]), max_size=3)),
                    "step": draw(st.sampled_from(["0.6 s", "10 ms", "3 ms"])),
                    "duty": draw(st.sampled_from(["100 %", "50 %", "0 %", "0.01 %"])),
                }
            }
        pat["repeat"] = draw(st.sampled_from([1, 2, 0, -3, "forever", "never"]))
        doc["patterns"][f"p{p}"] = pat
    # then random damage: a value anywhere replaced by anything
    for _ in range(draw(st.integers(0, 3))):
        table = draw(st.sampled_from(sorted(doc)))
        if isinstance(doc[table], dict) and doc[table]:
            key = draw(st.sampled_from(sorted(doc[table])))
            doc[table][key] = draw(VALUES)
    return doc


def toml_value(v) -> str:
    """A TOML rendering of v (inline tables and arrays); non-representable floats as strings."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if v == v and v not in (float("inf"), float("-inf")) else str(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"


def toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else toml_value(str(k))


def to_toml(doc: dict) -> str:
    out = []
    for table, body in doc.items():
        if isinstance(body, dict) and all(isinstance(x, dict) for x in body.values()) and body:
            for sub, inner in body.items():
                out.append(f"[{table}.{toml_key(sub)}]")
                out += [f"{toml_key(k)} = {toml_value(x)}" for k, x in inner.items()]
        elif isinstance(body, dict):
            out.append(f"[{table}]")
            out += [f"{toml_key(k)} = {toml_value(x)}" for k, x in body.items()]
        else:
            out.append(f"{toml_key(table)} = {toml_value(body)}")
    return "\n".join(out) + "\n"


@FUZZ
@given(structure())
def test_a_random_structure_compiles_or_is_refused_with_a_source_error(doc):
    outcome(to_toml(doc))


def test_the_fuzz_oracle_tells_apart_compiled_and_refused_sources():
    # The properties above are vacuous if every example were refused: the shipped sources
    # compile, and one bad value is a SourceError through the same oracle.
    assert outcome(GOOD) == "compiled"
    assert outcome(GOOD.replace('max_duty = "100 %"', 'max_duty = "101 %"')) == "refused"
