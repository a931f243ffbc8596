"""Identify, upload and verify, skip-if-same, refused uploads that keep the old table running."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
import support as su
from smadrive import api
from smadrive import protocol as pr
from smadrive.compiler import compile_source
from smadrive.errors import BoardFaultError, ChannelMismatchError, ExitCode, Interrupted
from smadrive.source import load_source


@pytest.mark.quick
def test_identify_reports_the_board_its_data_file_describes(target):
    info = target.link().identify()
    d = target.data
    assert info["protocol"] == 1
    assert info["channels"] == target.channels
    assert info["board"] == d.board_name.format(channels=target.channels)
    assert info["tick_us"] == d.tick_us
    assert info["max_block"] == 256
    assert info["max_table"] == d.max_table
    if d.window:
        assert info["window"] == d.window
    assert 1 <= info["window"] <= 4


def test_upload_is_verified_by_identify_and_survives_a_new_session(target):
    table = su.walk_table(target.channels)
    link = target.link()
    before = link.identify()
    res = link.upload(table)
    assert res["crc"] == su.crc_of(table)
    info = target.link().identify()  # a new session
    slot = info["slots"][info["active_slot"]]
    assert info["crc"] == su.crc_of(table) and slot["valid"]
    assert slot["length"] == len(table) and slot["crc"] == su.crc_of(table)
    old = before["slots"][res["slot"]]
    assert slot["sequence"] > (old["sequence"] if old["valid"] else 0)
    assert info["pwm_period"] == 100 and info["patterns"] == 2
    assert info["channel_type"] == [0] * target.channels


def test_the_same_crc_is_not_uploaded_again(target):
    table = su.walk_table(target.channels, salt=1)
    link = target.link()
    session = _session(target, link)
    first = session.flash(table)
    assert not first.skipped
    seq = link.identify()["slots"][first.slot]["sequence"]
    sent = link.bytes_sent
    again = session.flash(table)
    assert again.skipped and again.crc == su.crc_of(table)
    # Nothing but IDENTIFY went out (a few dozen bytes), and the slot was not rewritten.
    assert link.bytes_sent - sent < 64
    info = link.identify()
    assert info["slots"][first.slot]["sequence"] == seq
    assert info["crc"] == su.crc_of(table)


def test_a_corrupted_upload_is_refused_and_the_old_table_keeps_running(target):
    old = su.walk_table(target.channels, salt=2)
    link = target.link()
    link.upload(old)
    link.run("loop")
    # The old table must keep playing through the refused upload: upload is refused while
    # running (BUSY), so stop, try the corrupted one, and run the old one again.
    with pytest.raises(pr.ProtocolError) as e:
        link.upload(su.walk_table(target.channels, salt=3))
    assert e.value.status == 70  # BUSY while running
    link.stop()
    good = su.walk_table(target.channels, salt=4)
    # A table cut short: UPLOAD_END before every byte -> UPLOAD_SIZE, offset = bytes written.
    link.check(
        link.request(
            pr.UPLOAD_BEGIN, struct.pack("<II", len(good), su.crc_of(good)), 5.0
        ),
        "begin",
    )
    link.check(
        link.request(pr.UPLOAD_BLOCK, struct.pack("<I", 0) + good[:100]), "block"
    )
    with pytest.raises(pr.ProtocolError) as e:
        link.check(link.request(pr.UPLOAD_END, timeout=10.0), "end")
    assert e.value.name == "UPLOAD_SIZE" and e.value.detail[0] == 100
    # The upload stays open (it may be resumed): the old table is active but RUN is BUSY
    # until an upload ends or a new UPLOAD_BEGIN abandons it (protocol.md 6.3, 6.4).
    st = link.status()
    assert st["uploading"] and st["upload_written"] == 100
    assert link.identify()["crc"] == su.crc_of(old)
    with pytest.raises(pr.ProtocolError) as e:
        link.run("walk")
    assert e.value.name == "BUSY"
    bad = bytearray(su.walk_table(target.channels, salt=3))
    bad[200] ^= 0x10  # one bit flipped after the CRC was computed
    err = su.refused(link, bytes(bad))
    assert err.name == "E_CRC" and err.detail[0] == len(bad) - 4
    # Announced CRC differs from the table's own (valid) CRC: UPLOAD_CRC.
    f = link.request(
        pr.UPLOAD_BEGIN, struct.pack("<II", len(good), su.crc_of(good) ^ 1), 5.0
    )
    link.check(f, "begin")
    for r in link.pipeline(
        [
            (pr.UPLOAD_BLOCK, struct.pack("<I", o) + good[o : o + 256])
            for o in range(0, len(good), 256)
        ]
    ):
        link.check(r, "block")
    with pytest.raises(pr.ProtocolError) as e:
        link.check(link.request(pr.UPLOAD_END, timeout=10.0), "end")
    assert e.value.name == "UPLOAD_CRC"
    info = link.identify()
    assert info["crc"] == su.crc_of(old)
    link.telemetry(pr.EDGES | pr.EVENTS)
    link.run("walk")
    evs = su.wait_for(link, su.ends())
    want = su.reference_of(old, evs)
    su.assert_same_edges(su.edges(evs), want.edges, target.data.timing_tolerance_ticks)


def test_a_22_channel_table_on_a_9_channel_board_is_refused_keeping_the_old(target):
    other = 22 if target.channels == 9 else 9
    link = target.link()
    old = su.walk_table(target.channels, salt=5)
    link.upload(old)
    err = su.refused(link, su.walk_table(other))
    assert err.status == 75 and err.name == "BOARD_CHANNELS"
    assert "channel count" in str(err)
    assert link.identify()["crc"] == su.crc_of(old)
    # The tools refuse it before sending a byte, with a message naming both counts.
    session = _session(target, link)
    sent = link.bytes_sent
    with pytest.raises(ChannelMismatchError) as e:
        session.flash(su.walk_table(other))
    assert f"{other}-channel table" in str(
        e.value
    ) and f"({target.channels} channels)" in str(e.value)
    assert e.value.code == ExitCode.BOARD_MISMATCH
    assert link.bytes_sent - sent < 64
    assert link.identify()["crc"] == su.crc_of(old)


SHIPPED = sorted(
    (Path(__file__).resolve().parent.parent / "tools" / "patterns").glob("*.toml")
)


@pytest.mark.parametrize("source", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_table_is_verified_whole_or_refused_for_its_channels_without_a_reset(
    target, source
):
    # The board validates a whole table (its run check plays every pattern) before it answers;
    # the sphere's long patterns once kept the M4 there past its watchdog (a reset mid-upload).
    compiled = compile_source(load_source(source))
    table = compiled.data
    link = target.link()
    old = su.walk_table(target.channels, salt=21)
    link.upload(old)
    before = link.identify()
    if compiled.table.channel_count == target.channels:
        res = link.upload(table)
        assert res["crc"] == su.crc_of(table)
        want = su.crc_of(table)
    else:  # sent anyway, past the tools' own check: the board's answer, not a reset
        err = su.refused(link, table)
        assert err.name == "BOARD_CHANNELS", str(err)
        want = su.crc_of(old)
    after = link.identify()
    assert after["crc"] == want
    assert (
        after["reset_reason"] == before["reset_reason"]
    )  # no watchdog reset on the way


def test_ctrl_c_during_flashing_leaves_the_old_table_and_says_so(target):
    n = target.channels
    old = su.walk_table(n, salt=14)
    new = su.build_table(n, 100, [(100, [(37 * k + c) % 900 + 50 for c in range(n)])
                                  for k in range(40)] + [(100, [0] * n)])  # fmt: skip
    link = target.link()
    link.upload(old)
    session = _session(target, link)

    def interrupt(done, total):
        if done >= 512:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        session.flash(new, progress=interrupt)
    assert e.value.code == ExitCode.INTERRUPTED
    assert (
        f"old table 0x{su.crc_of(old):08X}" in str(e.value)
        and "flash again" in e.value.hint
    )
    link = target.link()
    assert link.identify()["crc"] == su.crc_of(old)
    res = _session(target, link).flash(new)  # and the next flash goes through
    assert not res.skipped and link.identify()["crc"] == su.crc_of(new)


def test_a_board_in_fault_refuses_to_run_until_cleared(target):
    link = target.link()
    link.upload(su.walk_table(target.channels, salt=6))
    link.estop()
    st = link.status()
    assert st["state"] == "fault" and st["fault"] == "ESTOP" and st["levels"] == 0
    with pytest.raises(BoardFaultError) as e:
        link.run("loop")
    assert "fault latched" in str(e.value) and "clear" in e.value.hint
    assert e.value.code == ExitCode.BOARD_FAULT
    assert link.status()["state"] == "fault"
    assert link.clear_fault()
    assert not link.clear_fault()  # nothing latched any more
    link.run("loop")
    assert link.status()["state"] == "running"
    link.stop()


def test_run_without_a_table_or_with_an_unknown_pattern_is_refused(target):
    link = target.link()
    if (
        link.identify()["active_slot"] is None
    ):  # a fresh board (a bench board has a table)
        with pytest.raises(pr.ProtocolError) as e:
            link.run(0)
        assert e.value.name == "NO_TABLE"
    link.upload(su.walk_table(target.channels, salt=7))
    for bad in (2, "nosuch"):
        with pytest.raises(pr.ProtocolError) as e:
            link.run(bad)
        assert e.value.name == "PATTERN"
    assert link.status()["state"] == "idle"


def _session(target, link) -> api.Session:
    """smadrive.api.Session (what `smadrive flash` uses) on the test's port and session."""

    class View:  # the part of smadrive.boards.OpenBoard a Session uses
        address = target.address
        port = target.port

        def alive(self):
            return target.alive()

        def close(self):
            pass

    s = api.Session(View())
    s.link = link  # same sequence numbers as the test's link
    return s


@pytest.mark.quick
def test_garbage_on_the_line_is_refused_and_changes_nothing(target):
    link = target.link()
    before = link.identify()
    link.send(bytes(range(1, 200)) + b"\x00")  # noise, then a delimiter
    link.send(b"\x05\x02\x00\x00\x00\x00")  # a frame with a bad CRC
    link.poll(0.2)
    assert link.identify() == before
    st = link.status()
    assert st["state"] == "idle" and st["levels"] == 0 and not st["uploading"]
