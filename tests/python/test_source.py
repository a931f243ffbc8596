"""Tests of smadrive.source: the TOML pattern source, its checks and its error locations."""

from __future__ import annotations

import pytest

from smadrive.source import (
    SourceError,
    keypath,
    load_source,
    locate,
    parse_source,
    shift_period,
)

from smadrive_testing import GOOD, SHIPPED


def bad(old: str, new: str) -> SourceError:
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    with pytest.raises(SourceError) as ei:
        parse_source(text, "t.toml")
    return ei.value


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_sources_load(path):
    src = load_source(path)
    assert src.patterns


def test_a_good_source_loads_into_the_expected_model():
    src = parse_source(GOOD, "t.toml")
    assert src.robot.channels == 3 and src.robot.tick == pytest.approx(1e-4)
    walk = src.patterns["walk"]
    assert walk.repeat == 2
    assert walk.steps[1].on == {"Y": 1.0, "Z": pytest.approx(0.4)}
    assert walk.steps[1].duration == pytest.approx(0.5)
    roll = src.patterns["roll"]
    assert roll.repeat == 0
    steps = roll.expand(src.robot)
    assert [list(s.on) for s in steps] == [["X"], ["Y"], ["Z"]]
    assert [list(s.on) for s in roll.expand(src.robot)][0] == ["X"]
    assert roll.expand(src.robot, step_override=0.2)[0].duration == 0.2


def test_shift_period_of_the_papers_patterns():
    ring = "ABCDEFGH"
    idx = lambda s: [ring.index(c) for c in s]  # noqa: E731
    assert shift_period(idx("BF"), 8) == 4
    assert shift_period(idx("BG"), 8) == 8
    assert shift_period(idx("BFG"), 8) == 8
    assert shift_period(idx("ABE"), 8) == 8
    assert shift_period(idx("ACEG"), 8) == 2


def test_shift_count_overrides_the_period():
    src = parse_source(GOOD.replace('duty = "50 %" }', 'duty = "50 %", count = 5 }'), "t.toml")
    assert len(src.patterns["roll"].expand(src.robot)) == 5


def test_error_names_file_line_and_key_path():
    e = bad('{ on = ["Y", "Z"]', '{ on = ["Y", "Q"]')
    assert str(e) == 't.toml:31: patterns.walk.steps[1].on[1]: coil "Q" is not on this robot'


@pytest.mark.parametrize(
    "old,new,key,msg",
    [
        ('duration = "1 s"', "duration = 1", "patterns.walk.steps[0].duration", "has no unit"),
        (
            'duration = "1 s"',
            'duration = "0 s"',
            "patterns.walk.steps[0].duration",
            "longer than 0 s",
        ),
        (
            'duration = "1 s"',
            'durration = "1 s"',
            "patterns.walk.steps[0].durration",
            "unknown key 'durration'",
        ),
        ('tau = "1 s"', 'tau = "1 K"', "coil_types.T1.tau", "expected a time"),
        ("max_rise", "max_raise", "coil_types.T1.max_raise", "unknown key"),
        ('name = "t"', 'name = "t"\ncolor = 1', "robot.color", "unknown key"),
        ("Z = { channel = 2", "Z = { channel = 3", "coils.Z.channel", "out of range 0..2"),
        ("Z = { channel = 2", "Z = { channel = 1", "coils.Z.channel", 'already used by coil "Y"'),
        (
            'Z = { channel = 2, type = "T1"',
            'Z = { channel = 2, type = "T9"',
            "coils.Z.type",
            'unknown coil type "T9"',
        ),
        ("repeat = 2", 'repeat = "often"', "patterns.walk.repeat", '"forever"'),
        ("repeat = 2", "repeat = 0", "patterns.walk.repeat", "out of range 1..65535"),
        (
            'duty = { Z = "40 %" }',
            'duty = { X = "40 %" }',
            "patterns.walk.steps[1].duty.X",
            'not in "on"',
        ),
        ('duty = { Z = "40 %" }', 'duty = "140 %"', "patterns.walk.steps[1].duty", "at most 100 %"),
        ('base = ["X"]', 'base = ["Q"]', "patterns.roll.shift.base[0]", "not on this robot"),
        ('ring = ["X", "Y", "Z"]', 'ring = ["X", "Y"]\n', "", ""),  # fine: ring may be partial
        (
            "[patterns.roll]",
            '[patterns."roll with space"]',
            'patterns."roll with space"',
            "must be 1 to 15 characters",
        ),
        (
            'X = { channel = 0, type = "T1" }',
            'X = { channel = 0, type = "T1" }\nTooLongName = { channel = 0, type = "T1" }',
            "coils.TooLongName",
            "1 to 9 characters",
        ),
        (
            '["X"], duration = "1 s" }',
            '["X", "X"], duration = "1 s" }',
            "patterns.walk.steps[0].on[1]",
            "listed twice",
        ),
        (
            "[patterns.roll]\nshift",
            "[patterns.roll]\nsteps = []\nshift",
            "patterns.roll",
            "exactly one of",
        ),
        ('end = "off"', "", "", ""),
    ],
)
def test_source_errors_name_the_key(old, new, key, msg):
    if old not in GOOD or not key:
        text = GOOD.replace(old, new, 1)
        parse_source(text, "t.toml")  # accepted
        return
    e = bad(old, new)
    assert e.key == key
    assert msg in e.msg
    assert e.path == "t.toml"


def test_channel_without_coil_is_an_error():
    e = bad('Z = { channel = 2, type = "T1" }\n', "")
    assert e.key == "coils" and "channel 2 has no coil" in e.msg


def test_toml_syntax_error_has_a_line():
    e = bad('max_on = "10 s"', 'max_on = "10 s')
    assert e.line == 11 and "TOML syntax" in e.msg


def test_missing_section_is_named():
    e = bad("[coils]", "[coilz]")
    assert "coilz" in str(e)


def test_keypath_quotes_keys_that_need_it():
    assert keypath("patterns", "S111_to_S-1-11", "steps", 3) == "patterns.S111_to_S-1-11.steps[3]"
    assert keypath("patterns", "a.b", "on", 0) == 'patterns."a.b".on[0]'


def test_locate_finds_nested_keys():
    assert locate(GOOD, "coil_types.T1.tau") == 18
    assert locate(GOOD, "patterns.walk.steps[2]") == 32
    assert locate(GOOD, "patterns.roll.shift") == 36
    assert locate(GOOD, "coils.Y") == 24
    assert locate(GOOD, "nothing.here") is None


def test_unreadable_file_is_a_source_error(tmp_path):
    with pytest.raises(SourceError, match="cannot read"):
        load_source(tmp_path / "missing.toml")
    p = tmp_path / "latin1.toml"
    p.write_bytes(b"name = '\xe9'\n")
    with pytest.raises(SourceError, match="not UTF-8"):
        load_source(p)


def test_locate_in_an_array_of_tables():
    text = GOOD.replace(
        """steps = [
  { on = ["X"], duration = "1 s" },
  { on = ["Y", "Z"], duration = "500 ms", duty = { Z = "40 %" } },
  { on = [], duration = "3 s" },
]""",
        """[[patterns.walk.steps]]
on = ["X"]
duration = "1 s"

[[patterns.walk.steps]]
on = ["Q"]
duration = "1 s"
""",
    )
    with pytest.raises(SourceError) as ei:
        parse_source(text, "t.toml")
    assert ei.value.key == "patterns.walk.steps[1].on[0]"
    assert text.splitlines()[ei.value.line - 1] == 'on = ["Q"]'
