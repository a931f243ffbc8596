"""Helpers shared by the subcommands: load a source or a table, fail in one line, write safely."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import click

from smadrive.compiler import CompileResult, compile_source
from smadrive.source import Source, SourceError, load_source
from smadrive.table import MAGIC, Table, TableError, decode
from smadrive.units import UnitError, parse_quantity


class Failure(click.ClickException):
    """A one-line failure: printed as "Error: <message>", exit status 1."""

    exit_code = 1


@dataclass
class Loaded:
    path: str
    table: Table
    data: bytes
    source: Source | None = None
    compiled: CompileResult | None = None
    run_error: TableError | None = None  # binary only: structure fine, run check failed


def is_binary(path: str) -> bool:
    if path.endswith(".bin"):
        return True
    try:
        with open(path, "rb") as f:
            return f.read(4) == MAGIC
    except OSError:
        return False


def load_any(
    path: str, patterns: list[str] | None = None, step: float | None = None, run_check: bool = True
) -> Loaded:
    """Compile a source (.toml) or decode a binary table; raise Failure with one line."""
    if is_binary(path):
        if patterns or step is not None:
            raise Failure(f"{path}: --pattern and --step apply to sources, not to tables")
        try:
            data = Path(path).read_bytes()
        except OSError as e:
            raise Failure(f"{path}: cannot read: {e.strerror}") from None
        try:
            table = decode(data)
        except TableError as e:
            raise Failure(f"{path}: {e.message()}") from None
        loaded = Loaded(path, table, data)
        if run_check:
            from smadrive.limits import run_check_table

            try:
                run_check_table(table)
            except TableError as e:
                loaded.run_error = e
        return loaded
    try:
        src = load_source(path)
        res = compile_source(src, patterns=patterns or None, step_override=step)
    except SourceError as e:
        e.path = path
        raise Failure(str(e)) from None
    return Loaded(path, res.table, res.data, src, res)


def parse_step(value: str | None, option: str = "--step") -> float | None:
    """A time option's value in seconds (None stays None); a bad one is a usage error that
    names `option`, the flag the user typed."""
    if value is None:
        return None
    try:
        s = parse_quantity(value, "time")
    except UnitError as e:
        raise click.BadParameter(str(e), param_hint=option) from None
    if s <= 0:
        raise click.BadParameter("must be longer than 0 s", param_hint=option)
    return s


def write_atomic(path: str, data: bytes) -> None:
    """Write via a temporary file in the same directory and os.replace: all or nothing."""
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
