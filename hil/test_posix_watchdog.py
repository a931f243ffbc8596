"""posix only: a hung main loop is reset by the watchdog, and the board comes back faulted."""

from __future__ import annotations

import pytest
import smaproto
from conftest import start_posix, stop_board
from test_posix_smoke import staggered_table

serial = pytest.importorskip("serial")


def test_a_hung_loop_is_reset_and_boots_with_the_watchdog_fault(request, tmp_path):
    if request.config.getoption("--board") != "posix":
        pytest.skip("the hang is simulated by the posix port only")
    b = start_posix(request, tmp_path, 9, ["--hang-after-ticks", "500"])
    port = serial.serial_for_url(b.url, timeout=0.02)
    link = smaproto.Link(port)
    link.connect()
    link.upload(staggered_table(9))
    link.run("all")  # time runs while running: the loop hangs at tick 500
    assert b.proc.wait(timeout=10) == 70, "the watchdog did not reset the hung loop"
    assert "watchdog reset: all channels off" in b.proc.stderr.read()
    port.close()

    b = start_posix(request, tmp_path, 9, ["--reset-reason", "watchdog"])
    port = serial.serial_for_url(b.url, timeout=0.02)
    link = smaproto.Link(port)
    link.connect()
    st = link.status()
    assert st["state"] == "fault" and st["fault"] == "WATCHDOG" and st["levels"] == 0
    with pytest.raises(smaproto.ProtocolError) as e:
        link.run("all")
    assert e.value.status == 76  # FAULTED until the host has looked and cleared
    assert link.clear_fault()
    link.run("all")
    assert link.status()["state"] == "running"
    port.close()
    stop_board(b)
