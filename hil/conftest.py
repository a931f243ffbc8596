"""hil fixtures: a `board` chosen by --board (default posix), and a connected protocol `link`.

A board fixture yields a Board: where to open its serial port (a pyserial URL), its channel
count, and whether time is virtual (edge timestamps then match the schedule exactly). New
boards (qemu-mps2, a real STM32F4 on /dev/ttyACM0) add a factory to BOARDS.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import smaproto

ROOT = Path(__file__).resolve().parent.parent
POSIX_BIN = ROOT / "build" / "host" / "firmware" / "ports" / "posix" / "sma_posix"


def pytest_addoption(parser):
    parser.addoption("--board", default="posix", help="board to test: posix (default)")
    parser.addoption("--channels", default="9", help="posix: channel count, 9 or 22")
    parser.addoption(
        "--sma-posix", default=str(POSIX_BIN), help="posix: path to sma_posix"
    )


@dataclass
class Board:
    name: str
    url: str
    channels: int
    virtual_time: bool
    proc: subprocess.Popen | None = None
    flash: Path | None = None


def start_posix(request, tmp_path: Path, channels: int, extra: list[str] = ()) -> Board:
    exe = Path(request.config.getoption("--sma-posix"))
    if not exe.exists():
        pytest.skip(
            f"posix port not built: {exe} missing (cmake --build --preset host)"
        )
    pty = tmp_path / "sma.pty"
    flash = tmp_path / "flash.bin"
    cmd = [
        str(exe),
        "--pty",
        str(pty),
        "--flash",
        str(flash),
        "--channels",
        str(channels),
        "--virtual-time",
        *extra,
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    line = proc.stdout.readline()
    if line.strip() != "READY":
        proc.kill()
        raise RuntimeError(f"sma_posix did not start: {line!r} {proc.stderr.read()}")
    for _ in range(100):
        if pty.exists():
            break
        time.sleep(0.01)
    return Board("posix", str(pty), channels, True, proc, flash)


def stop_board(b: Board) -> None:
    if b.proc is not None and b.proc.poll() is None:
        b.proc.terminate()
        try:
            b.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            b.proc.kill()


BOARDS = {"posix": start_posix}


@pytest.fixture
def board(request, tmp_path):
    name = request.config.getoption("--board")
    if name not in BOARDS:
        pytest.skip(f"unknown --board {name} (known: {', '.join(BOARDS)})")
    b = BOARDS[name](request, tmp_path, int(request.config.getoption("--channels")))
    yield b
    stop_board(b)


@pytest.fixture
def link(board):
    serial = pytest.importorskip("serial")
    port = serial.serial_for_url(board.url, baudrate=115200, timeout=0.02)
    port.reset_input_buffer()
    lk = smaproto.Link(port)
    lk.connect()
    yield lk
    port.close()


@pytest.fixture
def vectors_dir() -> Path:
    return ROOT / "tests" / "vectors"


def pytest_report_header(config):
    return f"smadrive hil: board={config.getoption('--board')} cwd={os.getcwd()}"
