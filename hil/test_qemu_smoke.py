"""The mps2-an386 firmware image in QEMU over pyserial: identify, upload, CRC, run, exact edges,
and a power cut (QEMU killed) in the middle of an upload.

Runs with --board qemu (scripts/test's QEMU stage), which also runs the board-independent hil
tests against the image through the factory registered here.
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import qemu_board
from smadrive import protocol as smaproto


def _register_factory() -> None:
    """Make --board qemu known to conftest's board fixture (conftest.BOARDS)."""
    here = Path(__file__).resolve().parent / "conftest.py"
    for mod in list(sys.modules.values()):
        f = getattr(mod, "__file__", None)
        if f and Path(f).resolve() == here and hasattr(mod, "BOARDS"):
            qemu_board.register(mod.BOARDS)


_register_factory()


@pytest.fixture
def qemu(request, tmp_path):
    if request.config.getoption("--board") != "qemu":
        pytest.skip("QEMU checks run with --board qemu")
    serial = pytest.importorskip("serial")
    channels = int(request.config.getoption("--channels"))
    flash = tmp_path / "flash.bin"
    procs = []

    def boot():
        b = qemu_board.start_qemu(request, tmp_path, channels)
        procs.append(b.proc)
        port = serial.serial_for_url(b.url, baudrate=115200, timeout=0.02)
        link = smaproto.Link(port)
        link.connect()
        return b, link

    yield boot, flash
    for p in procs:
        qemu_board.stop_qemu(p)


def table_for(channels: int, scale: int) -> bytes:
    steps = []
    for k in range(3):
        duty = [
            ((c * 37 + k * 211 + scale) % 700) + 50 if (c + k) % 3 else 0
            for c in range(channels)
        ]
        steps.append((100 * (k + 1), duty))
    return smaproto.build_table(
        channels, 100, steps, [("walk", 0, 3, 1), ("loop", 0, 3, 0)]
    )


def crc_of(table: bytes) -> int:
    return struct.unpack("<I", table[-4:])[0]


def test_qemu_board_identifies_uploads_verifies_runs_and_reports_exact_edges(qemu):
    boot, _ = qemu
    b, link = boot()
    info = link.identify()
    assert info["board"] == qemu_board.BOARD_BY_CHANNELS[b.channels]
    assert info["channels"] == b.channels and info["tick_us"] == 100
    table = table_for(b.channels, 1)
    res = link.upload(table)
    assert res["crc"] == crc_of(table)
    assert link.identify()["crc"] == crc_of(table)
    link.telemetry(smaproto.EDGES | smaproto.EVENTS)
    link.run("walk")
    events = link.collect(
        lambda evs: any(e.kind == smaproto.EV_RUN and e.a == 0 for e in evs), 20
    )
    start = next(e for e in events if e.kind == smaproto.EV_RUN and e.a == 1)
    edges = [(e.tick, e.channel, e.a) for e in events if e.kind == smaproto.EV_EDGE]
    assert not any(e.kind == smaproto.EV_LOST for e in events)
    # walk: steps of 1, 2 and 3 periods, once: 6 periods; -icount time is exact to the tick.
    assert edges == smaproto.expected_edges(table, 0, start.tick, 6)
    assert link.status()["levels"] == 0


def test_table_survives_a_reboot_of_the_emulator(qemu):
    boot, _ = qemu
    b, link = boot()
    table = table_for(b.channels, 2)
    link.upload(table)
    qemu_board.stop_qemu(b.proc)
    _, link2 = boot()
    info = link2.identify()
    assert info["crc"] == crc_of(table)
    assert info["active_slot"] is not None


def test_power_cut_during_an_upload_keeps_the_previous_table(qemu):
    boot, _ = qemu
    b, link = boot()
    old = table_for(b.channels, 3)
    link.upload(old)
    # Second upload: begin and a few blocks of a larger table, then the power goes.
    new = smaproto.build_table(
        b.channels, 100, [(100, [10 * (c + 1) for c in range(b.channels)])] * 40
    )
    link.check(
        link.request(
            smaproto.UPLOAD_BEGIN, struct.pack("<II", len(new), crc_of(new)), 5.0
        ),
        "begin",
    )
    blocks = [
        (smaproto.UPLOAD_BLOCK, struct.pack("<I", o) + new[o : o + 256])
        for o in range(0, len(new) // 2, 256)
    ]
    for r in link.pipeline(blocks):
        link.check(r, "block")
    qemu_board.stop_qemu(b.proc)  # power cut with the new table half written
    _, link2 = boot()
    info = link2.identify()
    assert info["crc"] == crc_of(old)
    # The old table still runs.
    link2.run("loop")
    assert link2.status()["state"] == "running"
    link2.stop()
