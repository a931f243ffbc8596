"""hil fixtures: the board under test chosen by --board, its data file, and a connected link.

    pytest hil --board posix            the posix port on a pty (default)
    pytest hil --board qemu             the mps2-an386 image in QEMU
    pytest hil --board twin             the twin's virtual board (smatwin serve)
    pytest hil --board /dev/ttyACM0     a real board (data: hil/boards/bench.toml)

`target` (hil/targets.py) is what every test uses: the board booted on a fresh flash.
Markers (pytest.ini): quick, destructive (needs a power cut), hardware (real boards only),
slow (only with --run-slow). See docs/hil.md.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import targets

ROOT = Path(__file__).resolve().parent.parent
POSIX_BIN = ROOT / "build" / "host" / "firmware" / "ports" / "posix" / "sma_posix"


def pytest_addoption(parser):
    parser.addoption(
        "--board",
        default="posix",
        help="board to test: posix (default), qemu, twin, or a pyserial URL of a real board",
    )
    parser.addoption(
        "--channels", default="9", help="emulated boards: 9 or 22 channels"
    )
    parser.addoption(
        "--twin-scene",
        default="auto",
        help="twin: the scene it serves (auto: the sphere's for 22 channels when the twin "
        "serves sphere scenes, else the twin's default ring)",
    )
    parser.addoption(
        "--board-data",
        default=None,
        help="board data file (default hil/boards/<board>.toml, bench.toml for a URL)",
    )
    parser.addoption(
        "--sma-posix", default=str(POSIX_BIN), help="posix: path to sma_posix"
    )
    parser.addoption(
        "--run-slow", action="store_true", help="also run tests marked slow"
    )
    parser.addoption(
        "--seed", default="1", help="seed of the random cut points and noise"
    )


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).resolve().parent
    skip = pytest.mark.skip(reason="slow: run with --run-slow")
    for item in items:
        if here in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.hil)
        if "slow" in item.keywords and not config.getoption("--run-slow"):
            item.add_marker(skip)


@pytest.fixture(scope="session")
def bdata(request) -> targets.BoardData:
    return targets.board_data(
        request.config.getoption("--board"), request.config.getoption("--board-data")
    )


@pytest.fixture(scope="session")
def seed(request) -> int:
    return int(request.config.getoption("--seed"))


def _skip_reason(request, data: targets.BoardData) -> str | None:
    """Why the board under test cannot run this test at all (None: it can)."""
    from smadrive import boards as sb

    node = request.node
    if data.kind == "posix":
        exe = Path(request.config.getoption("--sma-posix"))
        if not exe.exists():
            return f"posix port not built: {exe} missing (cmake --build --preset host)"
    if data.kind == "qemu":
        import shutil

        if shutil.which("qemu-system-arm") is None:
            return "qemu-system-arm not installed"
        if not sb.find_mps2_elf().exists():
            return f"mps2 image not built: {sb.MPS2_ELF} (cmake --build --preset arm)"
    twin_ok = sb.TWIN_EXE.exists() and sb.twin_serves(sb.TWIN_EXE)
    if data.kind == "twin" and not twin_ok:
        return (
            f"twin virtual board not available yet: {sb.TWIN_EXE} has no `serve` "
            "command (issue 5 item 1, in progress)"
        )
    if node.get_closest_marker("hardware") and data.kind != "serial":
        return f"hardware only: {data.name} is emulated"
    if node.get_closest_marker("destructive") and not data.can_kill:
        return f"destructive: {data.name} cannot be power-cut (board data can_kill = false)"
    return None


@pytest.fixture
def target(request, bdata, tmp_path):
    """The board under test, booted on a fresh flash (emulated) or opened (real board)."""
    reason = _skip_reason(request, bdata)
    if reason:
        pytest.skip(reason)
    address = request.config.getoption("--board")
    channels = int(request.config.getoption("--channels"))
    if bdata.kind == "serial":
        channels = bdata.channels
    t = targets.Target(
        bdata,
        address,
        tmp_path,
        channels,
        posix_exe=Path(request.config.getoption("--sma-posix")),
        scene=twin_scene(request.config, bdata, channels),
    )
    t.boot()
    if bdata.kind == "serial":
        lk = t.link()
        t.channels = lk.identify()["channels"]
        lk.stop()
        st = lk.status()
        if st["state"] == "fault":
            lk.clear_fault()
    yield t
    t.close()


_TWIN_SCENE: dict = {}


def twin_scene(config, data: targets.BoardData, channels: int) -> str | None:
    """The scene the twin serves: --twin-scene, or for `auto` the sphere's scene on a
    22-channel board if this twin build serves sphere scenes (probed once), else None (the
    twin's default, the ring: its channels 9..21 then drive nothing)."""
    if data.kind != "twin":
        return None
    opt = config.getoption("--twin-scene")
    if opt != "auto":
        return str(Path(opt).resolve())
    if channels != 22:
        return None
    if "sphere" not in _TWIN_SCENE:
        _TWIN_SCENE["sphere"] = targets.twin_serves_scene(targets.SPHERE_SCENE)
    return str(targets.SPHERE_SCENE) if _TWIN_SCENE["sphere"] else None


# ---- for hil/qemu_board.py and test_qemu_smoke.py (the ports engineer's QEMU smoke tests) ----


@dataclass
class Board:
    """What qemu_board.start_qemu returns (its factory registers itself in BOARDS)."""

    name: str
    url: str
    channels: int
    virtual_time: bool
    proc: subprocess.Popen | None = None
    flash: Path | None = None


BOARDS: dict = {}


@pytest.fixture
def vectors_dir() -> Path:
    return ROOT / "tests" / "vectors"


def pytest_report_header(config):
    return (
        f"smadrive hil: board={config.getoption('--board')} "
        f"channels={config.getoption('--channels')} "
        f"twin-scene={config.getoption('--twin-scene')} cwd={os.getcwd()}"
    )
