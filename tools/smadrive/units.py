"""Quantities with units for pattern sources: "0.2 s", "200 ms", "60 %", "0.7 W" to SI floats."""

from __future__ import annotations

import math
import re

__all__ = ["UnitError", "DIMENSIONS", "parse_quantity", "format_seconds"]


class UnitError(ValueError):
    """A quantity could not be read: bare number, unknown unit, wrong dimension, bad number."""


# unit symbol -> (dimension, factor to the SI/base unit of that dimension)
_UNITS: dict[str, tuple[str, float]] = {
    "s": ("time", 1.0),
    "ms": ("time", 1e-3),
    "us": ("time", 1e-6),
    "µs": ("time", 1e-6),
    "min": ("time", 60.0),
    "%": ("fraction", 1e-2),
    "‰": ("fraction", 1e-3),
    "permille": ("fraction", 1e-3),
    "W": ("power", 1.0),
    "mW": ("power", 1e-3),
    "K/W": ("thermal_resistance", 1.0),
    "K": ("temperature_rise", 1.0),
    "mK": ("temperature_rise", 1e-3),
}

#: The dimensions a source key can ask for, with their base unit (what parse_quantity returns).
DIMENSIONS = {
    "time": "s",
    "fraction": "1 (0.6 for 60 %)",
    "power": "W",
    "thermal_resistance": "K/W",
    "temperature_rise": "K",
}

_EXAMPLES = {
    "time": '"0.2 s", "200 ms" or "100 us"',
    "fraction": '"60 %"',
    "power": '"0.7 W" or "100 mW"',
    "thermal_resistance": '"150 K/W"',
    "temperature_rise": '"80 K"',
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\d\s.+-]\S*)\s*$")


def parse_quantity(value: object, dimension: str) -> float:
    """Read ``value`` (a string such as ``"200 ms"``) as a quantity of ``dimension``.

    Returns the value in the dimension's base unit (seconds, fraction, W, K/W, K). A bare
    number is refused: units are mandatory so that "0.2" can never mean 0.2 ms by accident.
    Negative values and non-finite numbers are refused too (no quantity here can be negative).

    >>> parse_quantity("200 ms", "time")
    0.2
    >>> parse_quantity("60 %", "fraction")
    0.6
    """
    if dimension not in DIMENSIONS:
        raise ValueError(f"unknown dimension {dimension!r}")
    example = _EXAMPLES[dimension]
    if isinstance(value, bool) or isinstance(value, int | float):
        raise UnitError(f"{value!r} has no unit: write it with a unit, e.g. {example}")
    if not isinstance(value, str):
        raise UnitError(f"expected a quantity such as {example}, got {type(value).__name__}")
    m = _QUANTITY.match(value)
    if not m:
        if re.match(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*$", value):
            raise UnitError(f"{value!r} has no unit: write it with a unit, e.g. {example}")
        raise UnitError(
            f"{value!r} is not a quantity: expected a number and a unit, e.g. {example}"
        )
    number, unit = m.group(1), m.group(2)
    if unit not in _UNITS:
        known = ", ".join(u for u, (d, _) in _UNITS.items() if d == dimension)
        raise UnitError(f"{value!r}: unknown unit {unit!r} (for this key use {known})")
    dim, factor = _UNITS[unit]
    if dim != dimension:
        raise UnitError(
            f"{value!r} is a {dim.replace('_', ' ')}, expected a "
            f"{dimension.replace('_', ' ')} such as {example}"
        )
    x = float(number)
    if not math.isfinite(x):
        raise UnitError(f"{value!r} is not a finite number")
    if x < 0:
        raise UnitError(f"{value!r} is negative")
    return x * factor


def format_seconds(seconds: float) -> str:
    """Human form of a duration: "0.6 s", "20 s", "100 us" (for summaries and messages)."""
    if seconds != 0 and abs(seconds) < 1e-3:
        return f"{seconds * 1e6:g} us"
    if seconds != 0 and abs(seconds) < 0.1:
        return f"{seconds * 1e3:g} ms"
    return f"{round(seconds, 6):g} s"
