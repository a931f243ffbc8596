"""posix only: a hung main loop is reset by the watchdog, and the board comes back faulted."""

from __future__ import annotations

import pytest
import support as su
from smadrive.errors import BoardFaultError


@pytest.mark.destructive
def test_a_hung_loop_is_reset_and_boots_with_the_watchdog_fault(target):
    if target.kind != "posix":
        pytest.skip("the hang is simulated by the posix port only")
    target.boot(extra=["--hang-after-ticks", "500"])
    link = target.link()
    link.upload(su.walk_table(target.channels))
    link.run("loop")  # time runs while running: the loop hangs at tick 500
    assert target.wait_exit(10) == 70, "the watchdog did not reset the hung loop"
    assert "watchdog reset: all channels off" in target.stderr_text()

    target.boot(extra=["--reset-reason", "watchdog"])
    link = target.link()
    st = link.status()
    assert st["state"] == "fault" and st["fault"] == "WATCHDOG" and st["levels"] == 0
    assert link.identify()["reset_reason"] == 1
    with pytest.raises(BoardFaultError):
        link.run("loop")  # refused until the host has looked and cleared
    assert link.clear_fault()
    link.run("loop")
    assert link.status()["state"] == "running"
