"""posix only: a real power cut (the process dies) at points of an upload keeps the old table."""

from __future__ import annotations

import struct

import pytest
import smaproto
from conftest import start_posix, stop_board
from test_posix_smoke import staggered_table

serial = pytest.importorskip("serial")


def connect(b):
    port = serial.serial_for_url(b.url, timeout=0.02)
    link = smaproto.Link(port, retries=3)
    link.connect()
    return port, link


@pytest.fixture
def posix_only(request):
    if request.config.getoption("--board") != "posix":
        pytest.skip("power cuts are simulated by the posix port only")


# Byte operations of an upload on posix: erase 16384, the table (padded to 4), header 24,
# commit marker 4. A cut in each part, the last one at the marker's last byte.
@pytest.mark.parametrize("part", ["erase-start", "erase", "table", "header", "marker"])
def test_a_cut_during_upload_leaves_the_previous_table_active(
    request, tmp_path, posix_only, part
):
    old = staggered_table(9)
    new = smaproto.build_table(9, 100, [(200, [500] * 9), (100, [0] * 9)])
    padded = (len(new) + 3) // 4 * 4
    cut = {
        "erase-start": 0,
        "erase": 9000,
        "table": 16384 + 10,
        "header": 16384 + padded + 10,
        "marker": 16384 + padded + 24 + 3,
    }[part]
    b = start_posix(request, tmp_path, 9)
    port, link = connect(b)
    link.upload(old)
    port.close()
    stop_board(b)

    b = start_posix(request, tmp_path, 9, ["--power-cut-after-bytes", str(cut)])
    port, link = connect(b)
    with pytest.raises((TimeoutError, OSError, smaproto.ProtocolError)):
        link.upload(new)
    assert b.proc.wait(timeout=5) == 75, "the simulated power cut did not happen"
    port.close()

    b = start_posix(request, tmp_path, 9)
    port, link = connect(b)
    info = link.identify()
    assert info["crc"] == struct.unpack("<I", old[-4:])[0]
    assert (
        link.upload(new)["crc"] == struct.unpack("<I", new[-4:])[0]
    )  # and it still works
    port.close()
    stop_board(b)


def test_sigkill_mid_upload_leaves_the_previous_table_active(
    request, tmp_path, posix_only
):
    old, new = staggered_table(9), staggered_table(9)[:-40]
    b = start_posix(request, tmp_path, 9)
    port, link = connect(b)
    link.upload(old)
    crc = struct.unpack("<I", old[-4:])[0]
    f = link.request(
        smaproto.UPLOAD_BEGIN, struct.pack("<II", len(old), crc ^ 1), timeout=5
    )
    link.check(f, "begin")
    link.check(
        link.request(smaproto.UPLOAD_BLOCK, struct.pack("<I", 0) + new[:100]), "block"
    )
    b.proc.kill()  # SIGKILL: no cleanup of any kind
    b.proc.wait(timeout=5)
    port.close()
    b = start_posix(request, tmp_path, 9)
    port, link = connect(b)
    assert link.identify()["crc"] == crc
    port.close()
    stop_board(b)
