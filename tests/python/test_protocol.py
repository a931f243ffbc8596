"""Tests of smadrive.protocol against crafted byte streams and a scripted board model.

The board model follows firmware/core/proto.c and cmd.c: go-back-N sequence filter with a
reply cache (a duplicate gets its stored reply and is not applied again), ERROR frames naming
the expected sequence number, an upload store that takes blocks in order. Faults are injected
per frame in each direction: drop, corrupt, duplicate, truncate.
"""

from __future__ import annotations

import random
import struct
import zlib
from collections import deque

import pytest

from smadrive import protocol as pr
from smadrive.errors import ExitCode

# ---------------------------------------------------------------- a scripted board


class FakeBoard:
    def __init__(self, window: int = 4, channels: int = 9, table: bytes = b""):
        self.window = window
        self.channels = channels
        self.connected = False
        self.expected = 0
        self.cache: deque = deque(maxlen=8)  # (seq, type, payload)
        self.table = table
        self.up: dict | None = None
        self.applied: list[tuple[int, int]] = []  # (type, seq) of every command applied
        self.runs = 0

    def reply(self, type_: int, seq: int, payload: bytes) -> bytes:
        return pr.frame(type_, seq, payload)

    def error(self, status: int, detail: int = -1) -> bytes:
        return pr.frame(
            pr.ERROR, self.expected, bytes([status]) + struct.pack("<5i", detail, *[-1] * 4)
        )

    def feed(self, chunk: bytes) -> list[bytes]:
        """Bytes between delimiters -> wire replies."""
        f = pr.parse_frame(chunk)
        if f is None:
            return [self.error(64)] if self.connected else []
        if f.type == pr.CONNECT:
            self.connected = True
            self.expected = (f.seq + 1) & 0xFF
            self.cache.clear()
            p = bytes([0, 1, self.window]) + struct.pack("<HH", 256, 420)
            self.cache.append((f.seq, pr.CONNECT | pr.REPLY, p))
            return [self.reply(pr.CONNECT | pr.REPLY, f.seq, p)]
        if not self.connected:
            return [self.error(69)]
        if f.seq != self.expected:
            for seq, t, p in self.cache:
                if seq == f.seq:
                    return [self.reply(t, seq, p)]
            return [self.error(68, self.expected)]
        p = self.execute(f)
        self.applied.append((f.type, f.seq))
        self.cache.append((f.seq, f.type | pr.REPLY, p))
        self.expected = (f.seq + 1) & 0xFF
        return [self.reply(f.type | pr.REPLY, f.seq, p)]

    def execute(self, f: pr.Frame) -> bytes:
        def err(status: int, detail: int = -1) -> bytes:
            return bytes([status]) + struct.pack("<5i", detail, -1, -1, -1, -1)

        if f.type == pr.UPLOAD_BEGIN:
            length, crc = struct.unpack("<II", f.payload)
            self.up = {"length": length, "crc": crc, "buf": bytearray(), "next": 0}
            return bytes([0, 1])
        if f.type == pr.UPLOAD_BLOCK:
            if self.up is None:
                return err(71)
            (off,) = struct.unpack_from("<I", f.payload)
            if off != self.up["next"]:
                return err(72, self.up["next"])
            self.up["buf"] += f.payload[4:]
            self.up["next"] += len(f.payload) - 4
            return bytes([0]) + struct.pack("<I", self.up["next"])
        if f.type == pr.UPLOAD_END:
            up, self.up = self.up, None
            data = bytes(up["buf"])
            if len(data) != up["length"]:
                return err(79)
            if zlib.crc32(data[:-4]) != up["crc"]:
                return err(6)
            if data[16] != self.channels:
                return err(75)
            self.table = data
            return bytes([0, 1]) + struct.pack("<II", up["crc"], 1)
        if f.type == pr.RUN:
            self.runs += 1
            return bytes([0, 0])
        if f.type == pr.STOP:
            return bytes([0])
        return err(66)


class FakePort:
    """A pyserial-like port in front of a FakeBoard, with per-frame fault hooks.

    to_board(i, wire) / to_host(i, wire) get the i-th frame in that direction and return the
    list of byte strings to deliver instead ([] drops it)."""

    def __init__(self, board: FakeBoard, to_board=None, to_host=None):
        self.board = board
        self.to_board = to_board or (lambda i, w: [w])
        self.to_host = to_host or (lambda i, w: [w])
        self.rx = bytearray()
        self.txbuf = bytearray()
        self.n_in = 0
        self.n_out = 0
        self.timeout = 0.0

    @property
    def in_waiting(self) -> int:
        return len(self.rx)

    def write(self, data: bytes) -> int:
        self.txbuf += data
        while (i := self.txbuf.find(0)) >= 0:
            wire, self.txbuf = bytes(self.txbuf[: i + 1]), self.txbuf[i + 1 :]
            for w in self.to_board(self.n_in, wire) if len(wire) > 1 else [wire]:
                self._deliver(w)
            self.n_in += len(wire) > 1
        return len(data)

    def _deliver(self, w: bytes) -> None:
        buf = bytearray()
        for b in w:
            if b == 0:
                if buf:
                    for rep in self.board.feed(bytes(buf)):
                        for r in self.to_host(self.n_out, rep):
                            self.rx += r
                        self.n_out += 1
                buf.clear()
            else:
                buf.append(b)

    def read(self, n: int) -> bytes:
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def close(self) -> None:
        pass


def link_for(port, window=None) -> pr.Link:
    lk = pr.Link(port, timeout=0.02, retries=6)
    lk.begin_timeout = lk.end_timeout = 0.02
    lk.connect()
    if window is not None:
        lk.window = window
    return lk


def table_of(n_blocks: float, channels: int = 9, seed: int = 1) -> bytes:
    """A table-shaped byte string: the channel count at offset 16, a valid CRC at the end."""
    rng = random.Random(seed)
    body = bytearray(rng.randbytes(int(256 * n_blocks) - 4))
    body[16] = channels
    return bytes(body) + struct.pack("<I", zlib.crc32(body))


def corrupt(w: bytes, at: int = 2) -> bytes:
    b = bytearray(w)
    b[at] ^= 0x5A
    if b[at] == 0:
        b[at] = 0x33
    return bytes(b)


# ---------------------------------------------------------------- framing


def test_cobs_round_trips_random_data_with_zeros_and_long_runs():
    rng = random.Random(7)
    cases = [b"", b"\0", b"\0\0", bytes(range(1, 256)), bytes([1] * 254), bytes([1] * 600)]
    cases += [
        bytes(rng.choice([0, 1, 255, rng.randrange(256)]) for _ in range(rng.randrange(700)))
        for _ in range(200)
    ]
    for data in cases:
        wire = pr.cobs_encode(data)
        assert wire[-1] == 0 and 0 not in wire[:-1]
        assert pr.cobs_decode(wire[:-1]) == data


def test_a_frame_with_one_flipped_byte_is_rejected():
    wire = pr.frame(pr.IDENTIFY | pr.REPLY, 5, b"\x00hello")
    assert pr.parse_frame(wire[:-1]).payload == b"\x00hello"
    for i in range(len(wire) - 1):
        bad = corrupt(wire, i)[:-1]
        if 0 in bad:
            continue  # a new delimiter: a split frame, covered by the stream test
        assert pr.parse_frame(bad) is None


def test_stream_with_noise_truncated_and_duplicated_frames_yields_only_whole_frames():
    good = pr.frame(pr.STATUS | pr.REPLY, 9, b"\x00abc")
    tlm = pr.frame(
        pr.TELEMETRY, 0, struct.pack("<HB", 10, 1) + struct.pack("<IBBBB", 77, 1, 2, 1, 0)
    )
    stream = b"\x13\x37garbage\x00" + good[:5] + good + good + tlm + corrupt(good, 3) + good
    port = FakePort(FakeBoard())
    port.rx += stream
    lk = pr.Link(port, timeout=0.01)
    frames = []
    for _ in range(5):
        frames += lk._poll_frames()
    assert [(f.type, f.seq, f.payload) for f in frames] == [
        (pr.STATUS | pr.REPLY, 9, b"\x00abc")
    ] * 2  # a truncated frame swallows the next one up to its delimiter: both are dropped
    assert lk.bad_frames == 3  # the garbage, the truncated start with the next frame, the flip
    assert [(e.seq, e.tick, e.kind, e.channel, e.a) for e in lk.events] == [(10, 77, 1, 2, 1)]


def test_a_gap_in_telemetry_sequence_numbers_is_counted():
    def tlm(first, n):
        return pr.frame(pr.TELEMETRY, 0, struct.pack("<HB", first, n) + b"\x01\0\0\0\x01\0\0\0" * n)

    port = FakePort(FakeBoard())
    port.rx += tlm(0, 2) + tlm(2, 1) + tlm(5, 1)
    lk = pr.Link(port)
    lk._poll_frames()
    assert [e.seq for e in lk.events] == [0, 1, 2, 5]
    assert lk.event_gaps == 1


def test_noise_without_any_delimiter_does_not_grow_the_buffer_forever():
    port = FakePort(FakeBoard())
    port.rx += b"\x55" * 10000
    lk = pr.Link(port)
    for _ in range(3):
        lk._poll_frames()
    assert len(lk.rxbuf) <= 4096


# ---------------------------------------------------------------- request / retransmit


def test_lost_reply_is_retransmitted_and_the_board_applies_the_command_once():
    board = FakeBoard()
    port = FakePort(board, to_host=lambda i, w: [] if i == 1 else [w])  # i=0 is connect's
    lk = link_for(port)
    lk.run(0)
    assert board.runs == 1
    assert lk.retransmits == 1


def test_corrupted_command_gets_a_nak_and_is_resent_at_once():
    board = FakeBoard()
    port = FakePort(board, to_board=lambda i, w: [corrupt(w)] if i == 1 else [w])
    lk = link_for(port)
    lk.retransmits = 0
    lk.timeout = 5.0  # a NAK must not wait for the timeout
    lk.stop()
    assert lk.retransmits == 1 and lk.error_frames == 1


def test_duplicated_reply_is_ignored():
    board = FakeBoard()
    port = FakePort(board, to_host=lambda i, w: [w, w])
    lk = link_for(port)
    lk.run(0)
    lk.stop()
    assert board.runs == 1 and [t for t, _ in board.applied] == [pr.RUN, pr.STOP]


def test_no_reply_at_all_raises_link_timeout_naming_the_operation():
    port = FakePort(FakeBoard(), to_host=lambda i, w: [])
    lk = pr.Link(port, timeout=0.01, retries=3)
    with pytest.raises(pr.LinkTimeout) as e:
        lk.connect()
    assert "connect: no reply from the board" in str(e.value)
    assert e.value.code == ExitCode.LINK_LOST
    assert isinstance(e.value, TimeoutError)  # hil code catching TimeoutError still works


def test_command_before_connect_is_refused_as_not_connected():
    lk = pr.Link(FakePort(FakeBoard()), timeout=0.01)
    with pytest.raises(pr.ProtocolError) as e:
        lk.request(pr.STOP)
    assert e.value.status == 69 and "reset" in e.value.line()


def test_error_reply_names_operation_reason_and_exit_code():
    board = FakeBoard(channels=9)
    lk = link_for(FakePort(board))
    with pytest.raises(pr.ProtocolError) as e:
        lk.upload(table_of(2, channels=22))
    msg = str(e.value)
    assert msg.startswith("upload end: board refused: BOARD_CHANNELS (75)")
    assert "channel count differs" in msg
    assert e.value.code == ExitCode.BOARD_MISMATCH
    assert board.table == b""


def test_table_error_reply_carries_the_validator_location():
    payload = bytes([23]) + struct.pack("<5i", -1, 2, 1, 4, 99)
    err = pr.ProtocolError(23, pr.error_detail(payload), "upload end")
    assert "E_ON_TIME" in str(err) and "pattern 2, step 1, channel 4, period 99" in str(err)
    assert err.code == ExitCode.TABLE_REFUSED


# ---------------------------------------------------------------- upload through the window


@pytest.mark.parametrize("window", [1, 3, 8])
def test_upload_delivers_every_byte_in_order_and_reports_progress(window):
    board = FakeBoard(window=window)
    lk = link_for(FakePort(board))
    data = table_of(10.5)
    seen = []
    r = lk.upload(data, progress=lambda d, t: seen.append((d, t)))
    assert board.table == data and r["crc"] == zlib.crc32(data[:-4])
    assert seen[-1] == (len(data), len(data)) and seen == sorted(seen)
    assert lk.retransmits == 0


def test_upload_recovers_from_a_lost_block_by_going_back_to_the_expected_seq():
    board = FakeBoard(window=4)
    port = FakePort(board, to_board=lambda i, w: [] if i == 4 else [w])
    lk = link_for(port)
    data = table_of(8)
    lk.upload(data)
    assert board.table == data
    # go back once to the lost frame, not once per ERROR frame of the rest of the window
    assert 1 <= lk.retransmits <= 4


def test_upload_recovers_from_lost_acks_by_timeout():
    board = FakeBoard(window=4)
    port = FakePort(board, to_host=lambda i, w: [] if i in (3, 4, 5, 6) else [w])
    lk = link_for(port)
    data = table_of(8)
    lk.upload(data)
    assert board.table == data
    blocks = [s for t, s in board.applied if t == pr.UPLOAD_BLOCK]
    assert len(blocks) == len(set(blocks)) == 8  # each block applied exactly once


def test_upload_survives_duplicated_and_corrupted_frames_both_ways():
    board = FakeBoard(window=4)

    def to_board(i, w):
        return [w, w] if i % 3 == 0 else [corrupt(w)] if i % 7 == 5 else [w]

    def to_host(i, w):
        return [corrupt(w, 1)] if i % 5 == 2 else [w, w] if i % 4 == 1 else [w]

    lk = link_for(FakePort(board, to_board, to_host))
    data = table_of(12)
    lk.upload(data)
    assert board.table == data


def test_uploads_complete_across_one_percent_byte_noise_and_never_store_a_wrong_table():
    """1 % of the bytes dropped, flipped or duplicated (a third each), both directions."""
    rng = random.Random(2026)

    def noisy(i, w):
        out = bytearray()
        for b in w:
            r = rng.random()
            if r < 0.0033:
                continue  # dropped
            if r < 0.0067:
                b ^= 1 << rng.randrange(8)  # flipped
            out.append(b)
            if r > 0.9967:
                out.append(b)  # duplicated
        return [bytes(out)]

    done = 0
    for k in range(6):
        board = FakeBoard(window=rng.choice([1, 3, 8]))
        lk = pr.Link(FakePort(board, noisy, noisy), timeout=0.005, retries=30)
        lk.begin_timeout = lk.end_timeout = 0.005
        for _ in range(10):
            try:
                lk.connect()
                break
            except pr.LinkTimeout:
                continue
        data = table_of(rng.uniform(4, 20), seed=k)
        try:
            lk.upload(data)
        except (pr.LinkTimeout, pr.ProtocolError):
            assert board.table in (b"", data)  # failed: nothing half-written was accepted
            continue
        assert board.table == data
        done += 1
    assert done >= 5


def test_upload_shrinks_blocks_on_a_noisy_line_and_grows_them_back():
    board = FakeBoard(window=4)
    bad = set(range(3, 40))  # a burst of corrupted block frames, then a clean line

    def to_board(i, w):
        return [corrupt(w)] if i in bad and len(w) > 200 else [w]

    lk = link_for(FakePort(board, to_board))
    data = table_of(40)
    lk.upload(data, segment=4)
    assert board.table == data
    assert min(lk.block_sizes) < 256 and lk.block_sizes[-1] == 256


def test_upload_that_stalls_raises_link_timeout_naming_the_block_stage():
    board = FakeBoard(window=2)
    port = FakePort(board, to_board=lambda i, w: [w] if i < 4 else [])
    lk = link_for(port)
    with pytest.raises(pr.LinkTimeout) as e:
        lk.upload(table_of(6))
    assert "upload block" in str(e.value) and "stalled" in str(e.value)
    assert board.table == b""
