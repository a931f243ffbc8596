"""Shared by the board and twin commands: --port, loading a table to send, exit-code errors."""

from __future__ import annotations

import functools
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import click

from smadrive.errors import ExitCode, Interrupted, SmadriveError, TableRefusedError


class CliError(click.ClickException):
    """A SmadriveError on the command line: "Error: <what failed>; <what to do>", its code."""

    def __init__(self, err: SmadriveError):
        super().__init__(err.line())
        self.exit_code = int(err.code)


def _terminate(signum, _frame):
    # SIGTERM unwinds like Ctrl-C, so that `with` blocks stop the emulated boards they
    # started (a plain SIGTERM death would leave sma_posix or QEMU running).
    raise KeyboardInterrupt


def handles_errors(fn):
    """Turn SmadriveError (and a bare Ctrl-C or SIGTERM) into one line on stderr and its exit
    code."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
        ):
            signal.signal(signal.SIGTERM, _terminate)
        try:
            return fn(*args, **kwargs)
        except SmadriveError as e:
            raise CliError(e) from None
        except KeyboardInterrupt:
            raise CliError(Interrupted("interrupted by Ctrl-C")) from None

    return wrapper


def port_option(fn):
    return click.option(
        "-p",
        "--port",
        "port",
        required=True,
        envvar="SMADRIVE_PORT",
        metavar="ADDRESS",
        help="board address: a pyserial URL (/dev/ttyACM0, socket://host:port) or posix://, "
        "qemu://, twin:// (an emulated board started for this command); env SMADRIVE_PORT",
    )(fn)


@dataclass
class TableToSend:
    path: str
    data: bytes
    pattern_names: list[str]


def load_table(path: str, patterns: list[str] | None = None, step: float | None = None):
    """A table to send to a board from a .bin or a .toml; a limit breach exits TABLE_REFUSED."""
    from smadrive.commands.common import Failure, is_binary
    from smadrive.compiler import compile_source
    from smadrive.source import SourceError, load_source
    from smadrive.table import TableError, decode

    if is_binary(path):
        if patterns or step is not None:
            raise SmadriveError(
                f"{path}: --pattern and --step apply to sources, not to tables",
                "compile the source with them, or drop them",
                ExitCode.USAGE,
            )
        try:
            data = Path(path).read_bytes()
        except OSError as e:
            raise SmadriveError(f"{path}: cannot read: {e.strerror}") from None
        try:
            t = decode(data)
        except TableError as e:
            raise TableRefusedError(f"{path}: not a valid table: {e.message()}") from None
        return TableToSend(path, data, [p.name for p in t.patterns])
    try:
        src = load_source(path)
    except SourceError as e:
        e.path = path
        raise SmadriveError(str(e), "fix the source; `smadrive check` shows every error") from None
    except Failure as e:  # pragma: no cover - defensive: load_source raises SourceError
        raise SmadriveError(e.message) from None
    try:
        res = compile_source(src, patterns=patterns or None, step_override=step)
    except SourceError as e:
        e.path = path
        try:
            compile_source(
                src, patterns=patterns or None, step_override=step, run_check_patterns=False
            )
        except SourceError:
            raise SmadriveError(str(e), "fix the source") from None
        raise TableRefusedError(
            f"{e}", "a board refuses a table that breaks a coil limit: change the pattern"
        ) from None
    return TableToSend(path, res.data, list(res.pattern_names))


def echo_err(msg: str) -> None:
    click.echo(msg, err=True)


def stderr_is_tty() -> bool:
    return sys.stderr.isatty()
