"""Tests of smadrive.compiler: source quantities to table integers, run-check errors mapped back."""

from __future__ import annotations

import math

import pytest

from smadrive.compiler import compile_source, derive_coil_type, round_half_up
from smadrive.source import SourceError, load_source, parse_source
from smadrive.table import validate

from smadrive_testing import GOOD, SHIPPED


def compile_text(text: str, **kw):
    return compile_source(parse_source(text, "t.toml"), **kw)


def compile_error(text: str, **kw) -> SourceError:
    with pytest.raises(SourceError) as ei:
        compile_text(text, **kw)
    return ei.value


def test_round_half_up_rounds_every_half_upward():
    assert [round_half_up(x) for x in (0.5, 1.5, 2.5, 2.4999, -0.5)] == [1, 2, 3, 2, 0]


def test_coil_type_integers_follow_the_documented_formulas():
    ct = derive_coil_type(parse_source(GOOD, "t.toml"), "T1")
    q16 = round_half_up(65536 * (1 - math.exp(-0.01 / 1.0)))
    assert q16 == 652
    assert ct.heat_cool_q16 == q16
    assert ct.heat_gain_mk == round_half_up(60_000 * q16 / 65536) == 597
    assert (ct.max_duty_pm, ct.max_on_ticks, ct.cooldown_base_ticks, ct.cooldown_pm) == (
        1000, 100_000, 5000, 1000,
    )  # fmt: skip
    assert (ct.budget_burst_ticks, ct.budget_sustain_pm) == (200_000, 500)
    assert (ct.heat_limit_mk, ct.heat_resume_mk) == (80_000, 50_000)


def test_steps_become_ticks_and_per_mille_duties():
    t = compile_text(GOOD).table
    assert t.tick_us == 100 and t.pwm_period_ticks == 100
    assert t.steps[:3] == [(10_000, [1000, 0, 0]), (5000, [0, 1000, 400]), (30_000, [0, 0, 0])]
    assert [(p.name, p.first_step, p.step_count, p.repeat) for p in t.patterns] == [
        ("walk", 0, 3, 2), ("roll", 3, 3, 0),
    ]  # fmt: skip
    assert t.steps[3:] == [(6000, [500, 0, 0]), (6000, [0, 500, 0]), (6000, [0, 0, 500])]


def test_step_override_applies_to_shift_patterns_only():
    t = compile_text(GOOD, step_override=2.0).table
    assert t.steps[0][0] == 10_000  # explicit step untouched
    assert [d for d, _ in t.steps[3:]] == [20_000, 20_000, 20_000]
    # at 0.2 s the roll pattern is refused: X is back after 0.4 s, needs 0.5 s + 0.2 s
    assert "[E_COOLDOWN]" in compile_error(GOOD, step_override=0.2).msg


def test_pattern_selection_keeps_file_order():
    t = compile_text(GOOD, patterns=["roll", "walk"]).table
    assert [p.name for p in t.patterns] == ["walk", "roll"]
    t = compile_text(GOOD, patterns=["roll"]).table
    assert [p.name for p in t.patterns] == ["roll"] and len(t.steps) == 3
    e = compile_error(GOOD, patterns=["nope"])
    assert 'no pattern "nope"' in str(e)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_patterns_compile_and_validate(path):
    res = compile_source(load_source(path))
    validate(res.data)


def test_shipped_crawls_also_pass_at_the_simulations_best_step():
    path = next(p for p in SHIPPED if p.name == "circular.toml")
    res = compile_source(load_source(path), patterns=["BF", "BG", "BFG", "ABE"], step_override=0.2)
    validate(res.data)


def test_shipped_limits_refuse_a_coil_held_on_for_minutes():
    for path in SHIPPED:
        text = path.read_text()
        src = load_source(path)
        coil = next(iter(src.coils))
        text += (
            f'\n[patterns.hold]\nrepeat = 1\nsteps = [ {{ on = ["{coil}"], duration = "2 min" }},'
            f' {{ on = [], duration = "10 min" }} ]\n'
        )
        e = compile_error(text, patterns=["hold"])
        assert "maximum on-time" in e.msg, path.name


def test_shipped_limits_refuse_the_jump_without_its_rest_step():
    path = next(p for p in SHIPPED if p.name == "circular-steel.toml")
    text = path.read_text().replace('  { on = [], duration = "25 s" },\n]', "]", 1)
    e = compile_error(text, patterns=["jump_fig8"])
    assert e.key.startswith("patterns.jump_fig8.steps[")
    assert "back-to-back run 2" in e.msg


def test_run_check_error_names_step_coil_and_time():
    text = GOOD.replace('{ on = [], duration = "3 s" }', '{ on = [], duration = "0.5 s" }')
    e = compile_error(text)
    # X is on 0..1 s and needs 0.5 s + 1 s of cooldown, but comes back at 2 s
    assert str(e).startswith("t.toml:30: patterns.walk.steps[0]: coil X is switched on again")
    assert "only 1 s after its last on-run, which needs 1.5 s" in e.msg
    assert "at t=2 s in the first run, repetition 2" in e.msg and "[E_COOLDOWN]" in e.msg


def test_run_check_error_in_a_shift_pattern_names_the_generated_step():
    text = GOOD.replace('step = "0.6 s"', 'step = "6 s"').replace(
        'max_on = "10 s"', 'max_on = "5 s"'
    )
    e = compile_error(text, patterns=["roll"])
    assert e.key == "patterns.roll.shift (generated step 0)"
    assert "maximum on-time (5 s)" in e.msg


@pytest.mark.parametrize(
    "old,new,key,msg",
    [
        (
            'duration = "1 s"',
            'duration = "15 ms"',
            "patterns.walk.steps[0].duration",
            "whole, non-zero number of PWM periods",
        ),
        (
            'duration = "1 s"',
            'duration = "1.00005 s"',
            "patterns.walk.steps[0].duration",
            "whole number of ticks",
        ),
        ('tick = "100 us"', 'tick = "0.5 us"', "robot.tick", "whole number of microseconds"),
        ('pwm_period = "10 ms"', 'pwm_period = "10 s"', "robot.pwm_period", "1..65535 ticks"),
        (
            'duty = { Z = "40 %" }',
            'duty = { Z = "40.05 %" }',
            "patterns.walk.steps[1].duty.Z",
            "whole number of per mille",
        ),
        (
            'max_duty = "100 %"',
            'max_duty = "50 %"',
            "patterns.walk.steps[0].duty",
            "above its type T1's max_duty 50 %",
        ),
        (
            'budget_burst = "20 s"',
            'budget_burst = "401 s"',
            "coil_types.T1.budget_burst",
            "allowed 1..4000000 ticks",
        ),
        ('tau = "1 s"', 'tau = "0.1 ms"', "coil_types.T1.tau", "heat_cool_q16 = 65536"),
        (
            '["Y", "Z"], duration',
            '["X", "Y", "Z"], duration',
            "patterns.walk.steps[1]",
            "3 coils on (X, Y, Z), robot.max_channels_on is 2",
        ),
        ('duty = "50 %" }', 'duty = "0.5 %" }', "patterns.roll.shift.duty", "less than one tick"),
        # Values too large to count (bench/fuzz_source.py found the first: OverflowError).
        (
            "cooldown_ratio = 1.0",
            "cooldown_ratio = 1e308",
            "coil_types.T1.cooldown_ratio",
            "out of range",
        ),
        ('max_on = "10 s"', 'max_on = "1e305 s"', "coil_types.T1.max_on", "out of range"),
        (
            'duration = "3 s"',
            'duration = "1e20 s"',
            "patterns.walk.steps[2].duration",
            "out of range",
        ),
        ('power = "0.1 W"', 'power = "1e305 W"', "coil_types.T1.power", "out of range"),
        ('max_rise = "80 K"', 'max_rise = "1e306 K"', "coil_types.T1.max_rise", "out of range"),
        ('tick = "100 us"', 'tick = "1e300 s"', "robot.tick", "out of range"),
        # ... and one that rounds to 0 per mille (was "internal: compiled table is invalid").
        (
            'budget_sustain = "50 %"',
            'budget_sustain = "1e-300 %"',
            "coil_types.T1.budget_sustain",
            "at least 0.1 %",
        ),
    ],
)
def test_compile_errors_name_the_key(old, new, key, msg):
    assert old in GOOD
    e = compile_error(GOOD.replace(old, new, 1))
    assert e.key == key and msg in e.msg, str(e)
