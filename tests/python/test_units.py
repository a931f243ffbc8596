"""Tests of smadrive.units: quantities with mandatory units to SI floats, with clear errors."""

from __future__ import annotations

import pytest

from smadrive.units import UnitError, format_seconds, parse_quantity


@pytest.mark.parametrize(
    "text,dim,value",
    [
        ("0.2 s", "time", 0.2),
        ("200 ms", "time", 0.2),
        ("100 us", "time", 1e-4),
        ("100 µs", "time", 1e-4),
        ("0.2s", "time", 0.2),
        ("2 min", "time", 120.0),
        ("60 %", "fraction", 0.6),
        ("0.1 %", "fraction", 0.001),
        ("0.7 W", "power", 0.7),
        ("100 mW", "power", 0.1),
        ("150 K/W", "thermal_resistance", 150.0),
        ("80 K", "temperature_rise", 80.0),
        ("500 mK", "temperature_rise", 0.5),
        ("1e3 ms", "time", 1.0),
        (" 4 s ", "time", 4.0),
    ],
)
def test_quantities_convert_to_si(text, dim, value):
    assert parse_quantity(text, dim) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("bare", [4, 0.2, "4", "0.2"])
def test_bare_numbers_are_refused_with_an_example(bare):
    with pytest.raises(UnitError, match="has no unit.*e.g."):
        parse_quantity(bare, "time")


def test_unknown_unit_lists_the_units_of_the_dimension():
    with pytest.raises(UnitError, match=r"unknown unit 'sec'.*s, ms, us"):
        parse_quantity("4 sec", "time")


def test_wrong_dimension_is_named():
    with pytest.raises(UnitError, match="is a power, expected a time"):
        parse_quantity("0.7 W", "time")


@pytest.mark.parametrize("bad", ["-1 s", "nan s", "inf s", "s", "", "1 2 s", True, [1]])
def test_malformed_or_negative_quantities_are_refused(bad):
    with pytest.raises(UnitError):
        parse_quantity(bad, "time")


def test_format_seconds_picks_a_readable_unit():
    assert format_seconds(0.6) == "0.6 s"
    assert format_seconds(20) == "20 s"
    assert format_seconds(0.05) == "50 ms"
    assert format_seconds(1e-4) == "100 us"
    assert format_seconds(0) == "0 s"
