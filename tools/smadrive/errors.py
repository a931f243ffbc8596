"""The exit codes of every `smadrive` command (one enum) and the one-line errors that carry them."""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """Process exit status of `smadrive`; docs/tools.md has the table. Values never change."""

    OK = 0
    FAILURE = 1  # a bad source or table file (check, compile, show), a file that cannot be written
    USAGE = 2  # bad command line (click's own status)
    NO_BOARD = 3  # nothing answers at the address, or it cannot be opened
    BOARD_MISMATCH = 4  # the table does not fit the board: channel count, tick or size
    TABLE_REFUSED = 5  # the table breaks a limit or its structure is invalid (host or board check)
    BOARD_FAULT = 6  # the board has a fault latched (run refused until `smadrive clear`)
    LINK_LOST = 7  # the board stopped answering in the middle of an operation
    VERIFY = 8  # after an upload the board does not report the table that was sent
    PROTOCOL = 9  # any other refusal or malformed reply from the board
    TARGET_MISSING = 10  # an emulated target (posix, qemu, twin) is not built or not installed
    SIMULATION = 11  # the twin failed or gave no valid result
    DEPENDENCY_MISSING = 12  # a feature needs an optional dependency not installed (dask)
    CLUSTER = 13  # the Dask scheduler cannot be reached, or it has no workers
    INTERRUPTED = 130  # Ctrl-C (128 + SIGINT), after the board was left in a known state


class SmadriveError(Exception):
    """An error a user can act on: `message` says what failed, `hint` what to do about it."""

    code: ExitCode = ExitCode.FAILURE

    def __init__(self, message: str, hint: str = "", code: ExitCode | None = None):
        super().__init__(message)
        self.message = message
        self.hint = hint
        if code is not None:
            self.code = code

    def line(self) -> str:
        """The one line printed by the command line: what failed; what to do."""
        return f"{self.message}; {self.hint}" if self.hint else self.message


class NoBoardError(SmadriveError):
    code = ExitCode.NO_BOARD


class ChannelMismatchError(SmadriveError):
    code = ExitCode.BOARD_MISMATCH


class TableRefusedError(SmadriveError):
    code = ExitCode.TABLE_REFUSED


class BoardFaultError(SmadriveError):
    code = ExitCode.BOARD_FAULT


class LinkLostError(SmadriveError):
    code = ExitCode.LINK_LOST


class VerifyError(SmadriveError):
    code = ExitCode.VERIFY


class BoardRefusedError(SmadriveError):
    code = ExitCode.PROTOCOL


class TargetMissingError(SmadriveError):
    code = ExitCode.TARGET_MISSING


class SimulationError(SmadriveError):
    code = ExitCode.SIMULATION


class DependencyMissingError(SmadriveError):
    code = ExitCode.DEPENDENCY_MISSING


class ClusterError(SmadriveError):
    code = ExitCode.CLUSTER


class Interrupted(SmadriveError):
    """Ctrl-C, reported after the board's state was checked."""

    code = ExitCode.INTERRUPTED
