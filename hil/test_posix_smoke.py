"""First hil check: identify, upload, verify the CRC, run, and receive tick-exact edges."""

from __future__ import annotations

import struct
import time

import smaproto


def staggered_table(channels: int) -> bytes:
    steps = []
    for k in range(3):
        duty = [
            ((c * 53 + k * 131) % 800) + 100 if (c + k) % 2 else 0
            for c in range(channels)
        ]
        steps.append((100 * (k + 1), duty))
    return smaproto.build_table(
        channels, 100, steps, [("walk", 0, 3, 2), ("all", 0, 3, 0)]
    )


def test_identify_reports_the_board(board, link):
    info = link.identify()
    assert info["protocol"] == 1
    assert info["channels"] == board.channels
    assert info["tick_us"] == 100
    assert info["window"] >= 1
    assert info["max_table"] == 13292


def test_upload_then_identify_reports_its_crc(board, link):
    table = staggered_table(board.channels)
    crc = struct.unpack("<I", table[-4:])[0]
    res = link.upload(table)
    assert res["crc"] == crc
    info = link.identify()
    assert info["crc"] == crc
    assert info["slots"][info["active_slot"]]["crc"] == crc
    assert info["pwm_period"] == 100


def test_run_edges_match_the_schedule_exactly(board, link):
    table = staggered_table(board.channels)
    link.upload(table)
    link.telemetry(smaproto.EDGES | smaproto.EVENTS)
    link.run("walk")

    def ended(evs):
        return any(e.kind == smaproto.EV_RUN and e.a == 0 for e in evs)

    events = link.collect(ended, timeout=10)
    start = next(e for e in events if e.kind == smaproto.EV_RUN and e.a == 1)
    edges = [(e.tick, e.channel, e.a) for e in events if e.kind == smaproto.EV_EDGE]
    assert not any(e.kind == smaproto.EV_LOST for e in events)
    seqs = [e.seq for e in events]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), (
        "telemetry sequence has a gap"
    )
    # walk: steps of 1, 2, 3 periods, twice: 12 periods from the run's first boundary.
    want = smaproto.expected_edges(table, 0, start.tick, 12)
    assert edges == want  # zero ticks of error in virtual time


def test_refuses_a_table_for_another_channel_count(board, link):
    other = 22 if board.channels == 9 else 9
    table = staggered_table(other)
    try:
        link.upload(table)
    except smaproto.ProtocolError as e:
        assert e.status == 75  # BOARD_CHANNELS
    else:
        raise AssertionError("upload of a wrong-channel-count table was accepted")
    assert link.identify()["active_slot"] is None


def test_estop_latches_until_cleared(board, link):
    link.upload(staggered_table(board.channels))
    link.run("all")
    link.estop()
    st = link.status()
    assert st["state"] == "fault" and st["fault"] == "ESTOP" and st["levels"] == 0
    try:
        link.run("all")
    except smaproto.ProtocolError as e:
        assert e.status == 76  # FAULTED
    else:
        raise AssertionError("run accepted while a fault is latched")
    assert link.clear_fault()
    assert link.status()["state"] == "idle"


def test_a_lost_heartbeat_stops_the_run(board, link):
    link.upload(staggered_table(board.channels))
    link.heartbeat(50)  # 50 ms of board time; in virtual time it passes at once
    link.run("all")
    deadline = time.monotonic() + 5
    while link.status()["state"] == "running" and time.monotonic() < deadline:
        time.sleep(0.05)
    st = link.status()
    assert st["state"] == "fault" and st["fault"] == "HEARTBEAT_LOST"
    assert st["levels"] == 0


def test_line_noise_is_refused_and_changes_nothing(board, link):
    before = link.identify()
    link.send(bytes(range(1, 200)) + b"\x00")  # garbage, then a delimiter
    link.send(b"\x05\x02\x00\x00\x00\x00")  # a frame with a bad CRC
    time.sleep(0.2)
    link._poll_frames()
    assert link.identify() == before
    assert link.status()["state"] == "idle"
