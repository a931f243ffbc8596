"""Helpers of the board tests: a posix board kept alive across commands, CLI runs, tables."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from smadrive import boards
from smadrive.cli import main
from smadrive.protocol import CoilType, build_table

ROOT = Path(__file__).resolve().parents[2]
CIRCULAR = ROOT / "tools" / "patterns" / "circular.toml"
SPHERE = ROOT / "tools" / "patterns" / "sphere.toml"

needs_posix = pytest.mark.skipif(
    not boards.POSIX_EXE.exists(),
    reason=f"posix port not built: {boards.POSIX_EXE} missing (cmake --build --preset host)",
)
needs_qemu = pytest.mark.skipif(
    shutil.which("qemu-system-arm") is None or not boards.find_mps2_elf().exists(),
    reason="qemu-system-arm or the mps2-an386 image (cmake --build --preset arm) missing",
)
needs_twin = pytest.mark.skipif(
    not boards.TWIN_EXE.exists(),
    reason=f"twin not built: {boards.TWIN_EXE} missing (cmake --build --preset host)",
)


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def small_table(channels: int = 9, duty: int = 500, name: str = "P0", steps: int = 2) -> bytes:
    return build_table(
        channels,
        100,
        [
            (100 * (k + 1), [duty if (c + k) % 2 else 0 for c in range(channels)])
            for k in range(steps)
        ],
        [(name, 0, steps, 0)],
    )


def max_table(channels: int = 22) -> bytes:
    """The largest table v1 allows (13 292 bytes): 8 coil types, 16 patterns, 256 steps."""
    steps = [
        (100, [100 + (c * 37 + k * 11) % 300 if (c + k) % 3 == 0 else 0 for c in range(channels)])
        for k in range(256)
    ]
    pats = [(f"P{i}", 16 * i, 16, 0) for i in range(16)]
    return build_table(channels, 100, steps, pats, coil_types=8)


def limit_breaking_table(channels: int = 9) -> bytes:
    """Structurally valid, but channel 0 stays on longer than its max_on (E_ON_TIME)."""
    return build_table(
        channels,
        100,
        [(1000, [1000] + [0] * (channels - 1))],
        [("hot", 0, 1, 0)],
        coil=CoilType(max_on=500),
    )


def posix_board_gen():
    """A posix board (virtual time) that outlives single commands: its pty path is a plain
    pyserial address the CLI can open again and again."""
    if not boards.POSIX_EXE.exists():
        pytest.skip(f"posix port not built: {boards.POSIX_EXE} missing")
    b = boards.open_board("posix://?virtual_time=1")
    b.port.close()
    b.port = None
    yield b
    b.close()
