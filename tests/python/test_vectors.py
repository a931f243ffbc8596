"""Tests against the golden vectors: byte-identical compiles, exact errors, reproducibility."""

from __future__ import annotations

import importlib.util
import sys

import pytest

from smadrive.compiler import compile_source
from smadrive.source import SourceError, parse_source
from smadrive.table import TableError, canonical_text, validate

from smadrive_testing import VECTORS

VALID = sorted(p for p in (VECTORS / "valid").iterdir() if p.is_dir())
INVALID = sorted(p for p in (VECTORS / "invalid").iterdir() if p.is_dir())


def test_there_are_enough_vectors():
    assert len(VALID) >= 12
    binary = [p for p in INVALID if (p / "table.bin").exists()]
    source = [p for p in INVALID if (p / "source.toml").exists()]
    assert len(binary) >= 12 and len(source) >= 6
    assert not set(binary) & set(source)


@pytest.mark.parametrize("case", VALID, ids=lambda p: p.name)
def test_valid_vector_compiles_byte_identical_and_dumps_its_text(case):
    data = (case / "table.bin").read_bytes()
    res = compile_source(parse_source((case / "source.toml").read_text(), "source.toml"))
    assert res.data == data  # byte-identical compile
    assert canonical_text(validate(data)) == (case / "expected.txt").read_text()


@pytest.mark.parametrize("case", INVALID, ids=lambda p: p.name)
def test_invalid_vector_fails_with_exactly_its_error(case):
    expected = (case / "error.txt").read_text()
    assert expected.endswith("\n") and expected.count("\n") == 1
    expected = expected[:-1]
    if (case / "table.bin").exists():
        with pytest.raises(TableError) as ei:
            validate((case / "table.bin").read_bytes())
        assert ei.value.line() == expected
    else:
        assert expected.startswith("SOURCE ")
        with pytest.raises(SourceError) as ei:
            compile_source(parse_source((case / "source.toml").read_text(), "source.toml"))
        assert expected[len("SOURCE ") :] in str(ei.value)


def test_generator_reproduces_the_vectors_byte_for_byte():
    spec = importlib.util.spec_from_file_location("generate", VECTORS / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    sys.modules["generate"] = gen  # dataclasses look their module up while it executes
    spec.loader.exec_module(gen)
    assert gen.main(["--check"]) == 0


def test_steady_at_cap_sits_exactly_on_the_boundary():
    from smadrive.limits import run_check
    from smadrive.table import decode

    table = decode((VECTORS / "valid" / "steady_at_cap" / "table.bin").read_bytes())
    assert run_check(table, 0, 1 << 22) is None
    with pytest.raises(TableError) as ei:
        run_check(table, 0, (1 << 22) - 1)
    assert ei.value.line() == (
        f"E_NOT_STEADY offset=- pattern=0 step=1 channel=- period={(1 << 22) - 1}"
    )
