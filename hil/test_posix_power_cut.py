"""posix only: a real power cut (the process dies) in each phase of an upload keeps the old table.

Deterministic companion of test_power_cut.py's random points: one cut at a fixed flash byte
operation in each phase (erase start, erase, table, header, the commit marker's last byte),
and a SIGKILL after a block of a second upload.
"""

from __future__ import annotations

import struct

import pytest
import support as su
from smadrive import protocol as pr


@pytest.fixture
def posix(target):
    if target.kind != "posix":
        pytest.skip("exact flash cut points are a posix port feature")
    return target


# Byte operations of an upload on posix: erase 16384, the table (padded to 4), header 24,
# commit marker 4. A cut in each part, the last one at the marker's last byte.
@pytest.mark.destructive
@pytest.mark.parametrize("part", ["erase-start", "erase", "table", "header", "marker"])
def test_a_cut_during_upload_leaves_the_previous_table_active(posix, part):
    n = posix.channels
    old = su.walk_table(n)
    new = su.build_table(n, 100, [(200, [500] * n), (100, [0] * n)])
    padded = (len(new) + 3) // 4 * 4
    cut = {
        "erase-start": 0,
        "erase": 9000,
        "table": 16384 + 10,
        "header": 16384 + padded + 10,
        "marker": 16384 + padded + 24 + 3,
    }[part]
    posix.link().upload(old)
    posix.boot(extra=["--power-cut-after-bytes", str(cut)])
    link = posix.link(timeout=0.3, retries=2)
    link.begin_timeout = link.end_timeout = 1.0
    with pytest.raises((pr.LinkTimeout, pr.ProtocolError, OSError)):
        link.upload(new)
    assert posix.wait_exit(5) == 75, "the simulated power cut did not happen"
    posix.boot()
    link = posix.link()
    crc = link.identify()["crc"]
    # At the marker's last byte the new table may be complete: then it is the one that boots.
    assert crc == su.crc_of(old) or (part == "marker" and crc == su.crc_of(new))
    assert link.upload(new)["crc"] == su.crc_of(new)  # and uploads still work


@pytest.mark.destructive
def test_sigkill_mid_upload_leaves_the_previous_table_active(posix):
    old, new = su.walk_table(posix.channels), su.walk_table(posix.channels, salt=1)
    link = posix.link()
    link.upload(old)
    f = link.request(pr.UPLOAD_BEGIN, struct.pack("<II", len(new), su.crc_of(new)), 5)
    link.check(f, "begin")
    link.check(link.request(pr.UPLOAD_BLOCK, struct.pack("<I", 0) + new[:100]), "block")
    posix.kill()  # SIGKILL: no cleanup of any kind
    posix.boot()
    link = posix.link()
    assert link.identify()["crc"] == su.crc_of(old)
    assert link.status()["levels"] == 0
