"""Host side of the smadrive board protocol: COBS frames, sequence numbers, acks, window, errors.

The one home of the protocol client (docs/spec/protocol.md; the board side is
firmware/core/proto.c and cmd.c). A superset of hil/smaproto.py, which it replaces: the same
names, plus exceptions that name the operation and the reason, progress callbacks, and a
go-back-N window that recovers from corrupted, lost and duplicated frames.

    port = serial.serial_for_url("socket://127.0.0.1:4444", baudrate=115200, timeout=0.02)
    link = Link(port)
    link.connect()
    info = link.identify()
    link.upload(table_bytes, progress=lambda done, total: ...)
    link.telemetry(EDGES | EVENTS)
    link.run("BF")

Needs only the standard library and a pyserial-like port (read(n), write(b), a read timeout,
optionally in_waiting).
"""

from __future__ import annotations

import struct
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

from smadrive.errors import (
    BoardFaultError,
    BoardRefusedError,
    ExitCode,
    LinkLostError,
    SmadriveError,
)

# Message types (protocol.md section 4).
CONNECT, IDENTIFY, STATUS = 0x01, 0x02, 0x03
UPLOAD_BEGIN, UPLOAD_BLOCK, UPLOAD_END = 0x10, 0x11, 0x12
RUN, STOP, ESTOP, CLEAR_FAULT = 0x20, 0x21, 0x22, 0x23
HEARTBEAT, TELEMETRY_CFG = 0x30, 0x31
TELEMETRY, ERROR, REPLY = 0x70, 0x7F, 0x80
MOTION = 0x71  # twin-only: predicted motion (protocol.md section 7.1); boards never send it

TYPE_NAMES = {
    CONNECT: "connect",
    IDENTIFY: "identify",
    STATUS: "status",
    UPLOAD_BEGIN: "upload begin",
    UPLOAD_BLOCK: "upload block",
    UPLOAD_END: "upload end",
    RUN: "run",
    STOP: "stop",
    ESTOP: "estop",
    CLEAR_FAULT: "clear fault",
    HEARTBEAT: "heartbeat",
    TELEMETRY_CFG: "telemetry",
}

# Telemetry enable bits and event kinds (section 7).
EDGES, EVENTS = 0x01, 0x02
EV_EDGE, EV_HOLD, EV_FAULT, EV_LOST, EV_RUN, EV_FAULT_CLEAR = 1, 2, 3, 4, 5, 6
EVENT_NAMES = {
    EV_EDGE: "edge",
    EV_HOLD: "hold",
    EV_FAULT: "fault",
    EV_LOST: "lost",
    EV_RUN: "run",
    EV_FAULT_CLEAR: "fault_clear",
}
RUN_END_CAUSES = {0: "done", 1: "stop", 2: "fault"}

# Limits of the board side (firmware/core/include/sma/proto.h).
BLOCK_MAX = 256
WINDOW_MAX = 8
# How far before a pipeline's first number the board may still expect: a stalled one sent at
# most a segment of frames past what it applied (upload segments are 16 frames).
RENUMBER_MAX = 64
TABLE_MAX = 13292

STATUS_NAMES = {
    0: "OK",
    64: "FRAME_CRC",
    65: "FRAME_BAD",
    66: "UNKNOWN_TYPE",
    67: "BAD_LENGTH",
    68: "SEQ",
    69: "NOT_CONNECTED",
    70: "BUSY",
    71: "STATE",
    72: "RANGE",
    73: "NO_TABLE",
    74: "PATTERN",
    75: "BOARD_CHANNELS",
    76: "FAULTED",
    77: "FLASH",
    78: "UPLOAD_CRC",
    79: "UPLOAD_SIZE",
}
# Table error codes 1..28 (pattern-table.md section 5) are statuses too: the board's validator.
TABLE_CODES = {
    1: "E_TRUNCATED",
    2: "E_MAGIC",
    3: "E_VERSION",
    4: "E_HEADER_SIZE",
    5: "E_LENGTH",
    6: "E_CRC",
    7: "E_TICK",
    8: "E_PWM_PERIOD",
    9: "E_CHANNEL_COUNT",
    10: "E_COIL_TYPE_COUNT",
    11: "E_PATTERN_COUNT",
    12: "E_MAX_CHANNELS_ON",
    13: "E_NAME",
    14: "E_COIL_LIMIT",
    15: "E_COIL_TYPE_REF",
    16: "E_PATTERN_RANGE",
    17: "E_END_ACTION",
    18: "E_STEP_DURATION",
    19: "E_DUTY",
    20: "E_DUTY_TOO_SMALL",
    21: "E_CHANNELS_ON",
    22: "E_COOLDOWN",
    23: "E_ON_TIME",
    24: "E_BUDGET",
    25: "E_THERMAL",
    26: "E_STEP_COUNT",
    27: "E_NOT_STEADY",
    28: "E_RESERVED",
}
STATUS_TEXT = {
    64: "a frame arrived corrupted (CRC mismatch)",
    65: "a frame arrived malformed",
    66: "the board does not know this command",
    67: "the command's payload has the wrong length",
    68: "sequence number out of order",
    69: "the board has no session (it was reset)",
    70: "the board is busy (running a pattern, or an upload is in progress)",
    71: "the command does not apply in the board's state",
    72: "size or offset out of range",
    73: "the board holds no valid table",
    74: "the table has no such pattern",
    75: "the table's channel count differs from the board's",
    76: "a fault is latched on the board",
    77: "the board's flash failed to erase, program or read back",
    78: "the written table's CRC differs from the announced one",
    79: "the upload ended before every byte was written",
}
FAULT_NAMES = {
    0: "NONE",
    19: "E_DUTY",
    21: "E_CHANNELS_ON",
    23: "E_ON_TIME",
    96: "ESTOP",
    97: "HEARTBEAT_LOST",
    98: "TIMING",
    99: "LOOP_STALL",
    100: "WATCHDOG",
}
RESET_REASONS = {0: "power", 1: "watchdog", 2: "software", 3: "pin", 4: "brown-out"}


def status_name(status: int) -> str:
    return STATUS_NAMES.get(status) or TABLE_CODES.get(status) or f"E{status}"


def cobs_encode(data: bytes) -> bytes:
    """COBS encoding of data followed by the 0x00 frame delimiter."""
    out = bytearray([0])
    code_at, run = 0, 1
    for b in data:
        if b == 0:
            out[code_at] = run
            code_at, run = len(out), 1
            out.append(0)
        else:
            out.append(b)
            run += 1
            if run == 0xFF:
                out[code_at] = run
                code_at, run = len(out), 1
                out.append(0)
    out[code_at] = run
    out.append(0)
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Inverse of cobs_encode for the bytes between two delimiters; ValueError if invalid."""
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        if code == 0 or i + code > len(data):
            raise ValueError("bad COBS")
        out += data[i + 1 : i + code]
        i += code
        if code != 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def frame(type_: int, seq: int, payload: bytes = b"", aux: int = 0) -> bytes:
    """Wire bytes of one frame: COBS(type, seq, aux, payload, CRC-32 LE) + 0x00."""
    body = bytes([type_, seq & 0xFF, aux]) + payload
    return cobs_encode(body + struct.pack("<I", zlib.crc32(body)))


def parse_frame(chunk: bytes) -> Frame | None:
    """Decode the bytes between delimiters into a Frame, None if COBS or the CRC is bad."""
    try:
        raw = cobs_decode(chunk)
    except ValueError:
        return None
    if len(raw) < 7 or zlib.crc32(raw[:-4]) != struct.unpack("<I", raw[-4:])[0]:
        return None
    return Frame(raw[0], raw[1], raw[2], raw[3:-4])


@dataclass
class Frame:
    type: int
    seq: int
    aux: int
    payload: bytes

    @property
    def status(self) -> int:
        return self.payload[0] if self.payload else -1


@dataclass
class Event:
    """One telemetry event (protocol.md section 7): seq, board tick, kind, channel, a, b."""

    seq: int
    tick: int
    kind: int
    channel: int
    a: int
    b: int


@dataclass
class Motion:
    """One twin motion sample (protocol.md 7.1): board tick, centre of mass, ring rotation,
    shell particles on the ground, active force of the coil on each channel."""

    tick: int
    com_x_mm: float
    com_y_mm: float
    angle_rad: float
    contacts: int
    force_mN: list


def parse_motion(p: bytes) -> Motion | None:
    """Decode a MOTION payload; None if malformed."""
    if len(p) < 18 or len(p) != 18 + 4 * p[4]:
        return None
    tick, n, contacts, x, y, a = struct.unpack_from("<IBBiii", p)
    forces = struct.unpack_from(f"<{n}i", p, 18)
    return Motion(tick, x * 1e-3, y * 1e-3, a * 1e-6, contacts, [f * 1e-3 for f in forces])


class ProtocolError(SmadriveError):
    """The board answered a command with a non-zero status.

    `status` is the reply's status byte, `detail` the location (offset, pattern, step,
    channel, period) of an error reply, `what` the operation ("upload end").
    """

    def __init__(self, status: int, detail: tuple = (), what: str = "", hint: str = ""):
        self.status = status
        self.detail = tuple(detail)
        self.what = what
        self.name = status_name(status)
        reason = STATUS_TEXT.get(status) or (
            f"the board's table check failed: {self.name}{_location(self.detail)}"
            if status in TABLE_CODES
            else f"status {status}"
        )
        super().__init__(f"{what}: board refused: {self.name} ({status}): {reason}", hint)
        self.code = _status_exit_code(status)


def _status_exit_code(status: int) -> ExitCode:
    if status == 75:
        return ExitCode.BOARD_MISMATCH
    if status == 76:
        return ExitCode.BOARD_FAULT
    if status in TABLE_CODES:
        return ExitCode.TABLE_REFUSED
    return ExitCode.PROTOCOL


def _location(detail: tuple) -> str:
    if len(detail) != 5:
        return ""
    names = ("offset", "pattern", "step", "channel", "period")
    parts = [f"{n} {v}" for n, v in zip(names, detail, strict=True) if v != -1]
    return f" at {', '.join(parts)}" if parts else ""


class LinkTimeout(LinkLostError, TimeoutError):
    """No reply after every retransmission: the link dropped or nothing is at the address."""

    def __init__(self, what: str, detail: str = "", hint: str = ""):
        self.what = what
        super().__init__(
            f"{what}: no reply from the board{(' (' + detail + ')') if detail else ''}",
            hint or "check the cable/address and that the board is powered, then retry",
        )


class Stalled(Exception):  # noqa: N818 - a control-flow signal of pipeline(budget=), not an error
    """pipeline() spent its retransmission budget; `replies` were acknowledged before."""

    def __init__(self, replies: list):
        super().__init__(f"stalled after {len(replies)} replies")
        self.replies = replies


def error_detail(payload: bytes) -> tuple:
    """(offset, pattern, step, channel, period) of an error reply, -1 where not applicable."""
    if len(payload) >= 21:
        return struct.unpack_from("<5i", payload, 1)
    return ()


#: Progress callback of uploads and pipelines: (units done, units total).
Progress = Callable[[int, int], None]


@dataclass
class Link:
    """One session with a board over a byte port. Not thread-safe; one Link per port."""

    port: object
    timeout: float = 1.0
    retries: int = 8
    seq: int = 0
    window: int = 1
    rxbuf: bytearray = field(default_factory=bytearray)
    events: list = field(default_factory=list)
    motion: list = field(default_factory=list)  # Motion samples (twin only)
    next_event_seq: int | None = None
    bad_frames: int = 0
    retransmits: int = 0
    event_gaps: int = 0
    error_frames: int = 0
    on_event: Callable[[Event], None] | None = None
    max_block: int = BLOCK_MAX
    begin_timeout: float = 5.0  # protocol.md section 5: flash erase
    end_timeout: float = 10.0  # full table validation and commit
    bytes_sent: int = 0
    bytes_received: int = 0

    # ---- framing ----
    def _read(self) -> bytes:
        waiting = getattr(self.port, "in_waiting", None)
        if waiting is None:
            return self.port.read(4096)
        # At least one byte (or the port's timeout), then whatever else already arrived: a
        # fixed-size read would wait out the timeout on every short reply.
        data = self.port.read(max(1, min(waiting, 65536)))
        more = getattr(self.port, "in_waiting", 0)
        if data and more:
            data += self.port.read(more)
        return data

    def _poll_frames(self) -> list[Frame]:
        data = self._read()
        frames = []
        if data:
            self.bytes_received += len(data)
            self.rxbuf += data
        while True:
            i = self.rxbuf.find(0)
            if i < 0:
                if len(self.rxbuf) > 4 * 1024:  # noise without a delimiter: no frame is that long
                    self.bad_frames += 1
                    self.rxbuf.clear()
                break
            chunk, self.rxbuf = bytes(self.rxbuf[:i]), self.rxbuf[i + 1 :]
            if not chunk:
                continue
            f = parse_frame(chunk)
            if f is None:
                self.bad_frames += 1
                continue
            if f.type == TELEMETRY:
                self._telemetry(f.payload)
            elif f.type == MOTION:
                m = parse_motion(f.payload)
                if m is not None:  # not a reply: never a reason to retransmit
                    self.motion.append(m)
            else:
                frames.append(f)
        return frames

    def _telemetry(self, p: bytes) -> None:
        if len(p) < 3:
            self.bad_frames += 1
            return
        first, count = struct.unpack_from("<HB", p)
        if len(p) < 3 + 8 * count:
            self.bad_frames += 1
            return
        if self.next_event_seq is not None and first != self.next_event_seq:
            self.event_gaps += 1
        self.next_event_seq = (first + count) & 0xFFFF
        for i in range(count):
            tick, kind, ch, a, b = struct.unpack_from("<IBBBB", p, 3 + 8 * i)
            ev = Event((first + i) & 0xFFFF, tick, kind, ch, a, b)
            self.events.append(ev)
            if self.on_event is not None:
                self.on_event(ev)

    def send(self, wire: bytes) -> None:
        self.bytes_sent += len(wire)
        self.port.write(wire)

    def _next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFF
        return self.seq

    # ---- requests ----
    def request(self, type_: int, payload: bytes = b"", timeout: float | None = None) -> Frame:
        """Send one command and wait for its reply, retransmitting on timeout or NAK."""
        seq = self._next_seq()
        return self._exchange(type_, seq, payload, timeout or self.timeout)

    def _exchange(self, type_: int, seq: int, payload: bytes, timeout: float) -> Frame:
        what = TYPE_NAMES.get(type_, f"type 0x{type_:02X}")
        try:
            return self._exchange_io(type_, seq, payload, timeout, what)
        except (LinkTimeout, ProtocolError):
            raise
        except OSError as e:  # pyserial's SerialException too: the port itself failed
            raise LinkTimeout(what, f"the port failed: {e}") from None

    def _exchange_io(self, type_: int, seq: int, payload: bytes, timeout: float, what: str):
        wire = frame(type_, seq, payload)
        for attempt in range(self.retries + 1):
            if attempt:
                self.retransmits += 1
            # Before a retransmission a 0x00 ends any partial frame the board still holds,
            # which would otherwise swallow the retransmitted one (protocol.md section 2).
            self.send(b"\x00" + wire if attempt else wire)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                bad = self.bad_frames
                frames = self._poll_frames()
                if self.bad_frames != bad and not any(
                    f.type == (type_ | REPLY) and f.seq == seq for f in frames
                ):
                    # A damaged frame arrived: most likely our reply. Asking again now costs
                    # a duplicate (answered from the board's cache); waiting costs the timeout.
                    frames.append(Frame(ERROR, seq, 0, b"\x40"))
                for f in frames:
                    if f.type == (type_ | REPLY) and f.seq == seq:
                        return f
                    if f.type == ERROR:
                        self.error_frames += 1
                        if f.status == 69 and type_ != CONNECT:
                            raise ProtocolError(
                                69,
                                error_detail(f.payload),
                                what,
                                "the board was reset; reconnect and retry",
                            )
                        deadline = 0  # NAK: retransmit now
                        break
        raise LinkTimeout(what, f"seq {seq}, {self.retries + 1} attempts of {timeout:g} s")

    def pipeline(
        self,
        commands: list[tuple[int, bytes]],
        timeout: float | None = None,
        progress: Progress | None = None,
        budget: int | None = None,
    ) -> list:
        """Send commands with up to `window` unacknowledged (go-back-N); replies in order.

        A corrupted or lost frame makes the board answer the next ones with an ERROR frame
        naming the sequence number it expects: sending resumes there (once per distinct
        expectation, not once per ERROR). A lost reply is recovered by the timeout: the board
        answers a retransmitted command it already applied from its reply cache.

        With `budget`, more than that many retransmitted frames end the call early with
        Stalled(replies so far), the link's sequence set after the last acknowledged command
        (callers that can change their commands, like upload, then go on with shorter ones).
        A failing port (a pty whose board died) is a LinkTimeout like a silent one.
        """
        try:
            return self._pipeline_io(commands, timeout, progress, budget)
        except (LinkTimeout, Stalled):
            raise
        except OSError as e:
            t = commands[0][0] if commands else 0
            raise LinkTimeout(TYPE_NAMES.get(t, "pipeline"), f"the port failed: {e}") from None

    def _pipeline_io(self, commands, timeout, progress, budget) -> list:
        timeout = timeout or self.timeout
        base = (self.seq + 1) & 0xFF
        seqs = [(base + i) & 0xFF for i in range(len(commands))]
        replies: list[Frame | None] = [None] * len(commands)
        acked, sent, tries, redone = 0, 0, 0, 0
        went_back_to: int | None = None
        deadline = time.monotonic() + timeout
        window = max(1, min(self.window, WINDOW_MAX))

        def go_back(idx: int) -> None:
            nonlocal sent, redone
            if budget is not None and redone + (sent - idx) > budget and sent > idx:
                # Past everything sent, not back to the last acknowledged: the board may have
                # applied frames whose replies were lost, and reusing their numbers would make
                # it answer new commands from its reply cache. Where it missed some, its
                # ERROR names an earlier number and the next pipeline renumbers from there.
                self.seq = seqs[sent - 1]
                raise Stalled(replies[:acked])
            self.retransmits += sent - idx
            redone += sent - idx
            if sent > idx:
                self.send(b"\x00")  # end a partial frame before the retransmissions
            sent = idx

        while acked < len(commands):
            while sent < len(commands) and sent - acked < window:
                t, p = commands[sent]
                self.send(frame(t, seqs[sent], p))
                sent += 1
            bad = self.bad_frames
            frames = self._poll_frames()
            if self.bad_frames != bad and acked < sent:
                # A damaged frame: perhaps a lost reply. Resend from the oldest unacknowledged
                # now rather than after the timeout (duplicates are answered from the cache).
                frames.append(Frame(ERROR, seqs[acked], 0, b"\x40"))
            for f in frames:
                if acked == len(commands):
                    break  # all acknowledged: what else arrived (a stale ERROR) is moot
                if f.type == ERROR:
                    self.error_frames += 1
                    if f.status == 69:
                        raise ProtocolError(
                            69, (), "upload", "the board was reset; reconnect and retry"
                        )
                    expected = f.seq
                    if expected == went_back_to:
                        continue  # the rest of a window already being resent
                    if acked == 0 and 0 < ((base - expected) & 0xFF) <= RENUMBER_MAX:
                        # The board expects a number before this call's first: an earlier
                        # pipeline stalled and the board never applied its last frames (their
                        # data is resent by the caller). Number these commands from there.
                        base = expected
                        seqs[:] = [(base + i) & 0xFF for i in range(len(commands))]
                        go_back(0)
                        went_back_to = base
                        continue
                    idx = next((i for i in range(acked, sent) if seqs[i] == expected), acked)
                    go_back(idx)
                    went_back_to = seqs[idx]
                    continue
                if (
                    acked < len(commands)
                    and f.seq == seqs[acked]
                    and f.type == (commands[acked][0] | REPLY)
                ):
                    replies[acked] = f
                    acked += 1
                    sent = max(sent, acked)
                    tries = 0
                    went_back_to = None
                    deadline = time.monotonic() + timeout
                    if progress is not None:
                        progress(acked, len(commands))
            if time.monotonic() > deadline:
                tries += 1
                if tries > self.retries:
                    first_type = commands[acked][0]
                    raise LinkTimeout(
                        TYPE_NAMES.get(first_type, f"type 0x{first_type:02X}"),
                        f"stalled at {acked}/{len(commands)} frames",
                    )
                go_back(acked)
                went_back_to = None
                deadline = time.monotonic() + timeout
        self.seq = seqs[-1] if seqs else self.seq
        return replies

    @staticmethod
    def check(f: Frame, what: str) -> Frame:
        if f.status != 0:
            raise ProtocolError(f.status, error_detail(f.payload), what)
        return f

    # ---- commands ----
    def connect(self) -> dict:
        self.send(b"\x00")  # ends any partial frame the board may hold
        self.seq = int(time.monotonic() * 1000) & 0xFF
        f = self.check(self._exchange(CONNECT, self.seq, b"", self.timeout), "connect")
        version, window, max_block, max_out = struct.unpack_from("<BBHH", f.payload, 1)
        self.window = window
        self.max_block = max_block
        return {
            "protocol": version,
            "window": window,
            "max_block": max_block,
            "max_payload": max_out,
        }

    def identify(self) -> dict:
        p = self.check(self.request(IDENTIFY), "identify").payload
        if len(p) < 68:
            raise BoardRefusedError(f"identify: reply of {len(p)} bytes, expected at least 68")
        d = {
            "protocol": p[1],
            "firmware": f"{p[2]}.{p[3]}.{p[4]}",
            "board": p[5:21].rstrip(b"\0").decode(errors="replace"),
            "channels": p[21],
            "window": p[22],
            "tick_us": struct.unpack_from("<H", p, 23)[0],
            "max_block": struct.unpack_from("<H", p, 25)[0],
            "max_table": struct.unpack_from("<I", p, 27)[0],
            "active_slot": None if p[31] == 0xFF else p[31],
            "reset_reason": p[32],
            "slots": [],
        }
        for off in (33, 46):
            valid, seq, length, crc = struct.unpack_from("<BIII", p, off)
            d["slots"].append({"valid": bool(valid), "sequence": seq, "length": length, "crc": crc})
        d["crc"], d["pwm_period"] = struct.unpack_from("<IH", p, 59)
        d["max_channels_on"], d["coil_types"], d["patterns"] = p[65], p[66], p[67]
        n = d["channels"] if d["pwm_period"] else 0
        d["channel_type"] = list(p[68 : 68 + n])
        d["limits"] = [p[68 + n + 40 * i : 68 + n + 40 * (i + 1)] for i in range(d["coil_types"])]
        return d

    def status(self) -> dict:
        p = self.check(self.request(STATUS), "status").payload
        n = p[49]
        return {
            "state": ["idle", "running", "fault"][p[1]] if p[1] < 3 else f"state {p[1]}",
            "fault": FAULT_NAMES.get(p[2], p[2]),
            "fault_channel": struct.unpack_from("<b", p, 3)[0],
            "fault_tick": struct.unpack_from("<I", p, 4)[0],
            "fault_count": struct.unpack_from("<H", p, 8)[0],
            "pattern": None if p[10] == 0xFF else p[10],
            "step": struct.unpack_from("<H", p, 11)[0],
            "repetition": struct.unpack_from("<H", p, 13)[0],
            "period": struct.unpack_from("<I", p, 15)[0],
            "tick": struct.unpack_from("<I", p, 19)[0],
            "levels": struct.unpack_from("<I", p, 23)[0],
            "held": struct.unpack_from("<I", p, 27)[0],
            "rx_dropped": struct.unpack_from("<I", p, 31)[0],
            "tlm_seq": struct.unpack_from("<H", p, 35)[0],
            "tlm_lost": struct.unpack_from("<I", p, 37)[0],
            "telemetry": p[41],
            "heartbeat_ms": struct.unpack_from("<H", p, 42)[0],
            "uploading": bool(p[44]),
            "upload_written": struct.unpack_from("<I", p, 45)[0],
            "heat_mk": list(struct.unpack_from(f"<{n}I", p, 50)),
            "hold_code": list(p[50 + 4 * n : 50 + 5 * n]),
        }

    def upload(
        self,
        table: bytes,
        block: int = 256,
        progress: Progress | None = None,
        adaptive: bool = True,
        segment: int = 16,
    ) -> dict:
        """UPLOAD_BEGIN, the blocks through the window, UPLOAD_END; progress(bytes, total).

        Blocks go in segments of `segment` frames; each block reply carries the board's next
        expected offset, and the next segment starts there (so a block the board applied but
        whose reply was lost is never sent twice, and a RANGE refusal just moves the start).
        With `adaptive`, a segment that had to retransmit more than a quarter of its frames
        ends early and halves the block size (down to 32 bytes); a clean one doubles it back
        (up to `block`): on a noisy line a long frame is rarely received whole.
        """
        top = max(1, min(block, self.max_block or BLOCK_MAX))
        size = top
        crc = struct.unpack("<I", table[-4:])[0]
        f = self.request(UPLOAD_BEGIN, struct.pack("<II", len(table), crc), self.begin_timeout)
        self.check(f, "upload begin")
        off = 0
        index = 0
        stalls = 0
        self.block_sizes: list[int] = []
        while off < len(table):
            offsets = list(range(off, len(table), size))[:segment]
            cmds = [(UPLOAD_BLOCK, struct.pack("<I", o) + table[o : o + size]) for o in offsets]

            def on_ack(done: int, _total: int, base=off, size=size) -> None:
                if progress is not None:
                    progress(min(len(table), base + done * size), len(table))

            budget = max(4, len(cmds) // 4) if adaptive and size > 32 else None
            re0 = self.retransmits
            try:
                replies = self.pipeline(cmds, progress=on_ack, budget=budget)
                stalled = False
            except Stalled as e:
                replies, stalled = e.replies, True
            self.block_sizes.append(size)
            for k, r in enumerate(replies):
                if r.status == 72 and len(r.payload) >= 5:  # RANGE: the board names its offset
                    off = struct.unpack_from("<i", r.payload, 1)[0]
                    break
                self.check(r, f"upload block {index + k} (offset {offsets[k]})")
                off = struct.unpack_from("<I", r.payload, 1)[0]
            index += len(replies)
            stalls = stalls + 1 if stalled and not replies else 0
            if stalls > self.retries:
                raise LinkTimeout("upload block", f"no progress at offset {off}")
            if adaptive:
                if stalled or (self.retransmits - re0) * 4 > len(cmds):
                    size = max(32, size // 2)
                elif self.retransmits == re0 and size < top:
                    size = min(top, size * 2)
        f = self.check(self.request(UPLOAD_END, timeout=self.end_timeout), "upload end")
        slot, crc_back, seq = struct.unpack_from("<BII", f.payload, 1)
        return {"slot": slot, "crc": crc_back, "sequence": seq}

    def run(self, pattern: int | str) -> int:
        arg = bytes([pattern]) if isinstance(pattern, int) else b"\xff" + pattern.encode()
        try:
            return self.check(self.request(RUN, arg), f"run {pattern}").payload[1]
        except ProtocolError as e:
            if e.status == 76:
                raise BoardFaultError(
                    f"run {pattern}: the board has a fault latched",
                    "check the robot, then `smadrive clear --port URL` and run again",
                ) from None
            raise

    def stop(self) -> None:
        self.check(self.request(STOP), "stop")

    def estop(self) -> None:
        self.check(self.request(ESTOP), "estop")

    def clear_fault(self) -> bool:
        return bool(self.check(self.request(CLEAR_FAULT), "clear").payload[1])

    def heartbeat(self, timeout_ms: int) -> None:
        self.check(self.request(HEARTBEAT, struct.pack("<H", timeout_ms)), "heartbeat")

    def telemetry(self, mask: int) -> int:
        f = self.check(self.request(TELEMETRY_CFG, bytes([mask])), "telemetry")
        return struct.unpack_from("<H", f.payload, 1)[0]

    def poll(self, duration: float = 0.0) -> list[Event]:
        """Read incoming frames for `duration` seconds (at least one read); returns events."""
        deadline = time.monotonic() + duration
        while True:
            self._poll_frames()
            if time.monotonic() >= deadline:
                return self.events

    def collect(self, until, timeout: float = 5.0) -> list[Event]:
        """Read telemetry until until(events) is true; returns the events so far."""
        deadline = time.monotonic() + timeout
        while not until(self.events):
            if time.monotonic() > deadline:
                raise TimeoutError(f"telemetry: {len(self.events)} events, condition not met")
            self._poll_frames()
        return self.events


# ---- pattern table v1 builder (docs/spec/pattern-table.md), for tests and benches ----


@dataclass
class CoilType:
    name: str = "T0"
    max_duty: int = 1000
    cooldown_pm: int = 0
    max_on: int = 4_000_000_000
    cool_base: int = 0
    burst: int = 4_000_000
    sustain: int = 1000
    cool_q16: int = 65535
    gain: int = 0
    limit: int = 1_000_000_000
    resume: int = 0


def build_table(
    channels: int,
    pwm_period: int,
    steps: list[tuple[int, list[int]]],
    patterns: list[tuple[str, int, int, int]] | None = None,
    coil: CoilType | None = None,
    max_on: int | None = None,
    tick_us: int = 100,
    coil_types: int = 1,
) -> bytes:
    """A table with `coil_types` copies of one coil type (channels use type 0);
    steps = [(duration_ticks, [duty per channel])]; patterns = [(name, first_step,
    step_count, repeat)] (default: one over all steps)."""
    coil = coil or CoilType()
    patterns = patterns or [("P0", 0, len(steps), 0)]
    total = (
        32 + 40 * coil_types + 12 * channels + 24 * len(patterns) + (4 + 2 * channels) * len(steps)
    ) + 4
    b = bytearray(b"SMAT")
    b += struct.pack(
        "<HHIHHBBBBHHII",
        1,
        32,
        total,
        tick_us,
        pwm_period,
        channels,
        coil_types,
        len(patterns),
        max_on or channels,
        len(steps),
        0,
        0,
        0,
    )
    for k in range(coil_types):
        b += struct.pack(
            "<8sHHIIIHHIII",
            (coil.name if coil_types == 1 else f"{coil.name[:5]}{k}").encode(),
            coil.max_duty,
            coil.cooldown_pm,
            coil.max_on,
            coil.cool_base,
            coil.burst,
            coil.sustain,
            coil.cool_q16,
            coil.gain,
            coil.limit,
            coil.resume,
        )
    for c in range(channels):
        b += struct.pack("<10sBB", f"C{c}".encode(), 0, 0)
    for name, first, count, rep in patterns:
        b += struct.pack("<16sHHHBB", name.encode(), first, count, rep, 0, 0)
    for dur, duty in steps:
        b += struct.pack(f"<I{channels}H", dur, *duty)
    b += struct.pack("<I", zlib.crc32(bytes(b)))
    assert len(b) == total
    return bytes(b)


def parse_schedule(table: bytes) -> dict:
    """The parts of a table the schedule needs: period, channel count, patterns, steps."""
    (period,) = struct.unpack_from("<H", table, 14)
    n, ntypes, npat = table[16], table[17], table[18]
    (nsteps,) = struct.unpack_from("<H", table, 20)
    off = 32 + 40 * ntypes + 12 * n
    pats = []
    for i in range(npat):
        first, count, rep = struct.unpack_from("<HHH", table, off + 24 * i + 16)
        pats.append((first, count, rep))
    off += 24 * npat
    steps = []
    for i in range(nsteps):
        dur, *duty = struct.unpack_from(f"<I{n}H", table, off + (4 + 2 * n) * i)
        steps.append((dur, duty))
    return {"period": period, "channels": n, "patterns": pats, "steps": steps}


def expected_edges(table: bytes, pattern: int, start_tick: int, periods: int) -> list:
    """(tick, channel, level) of every edge of `periods` PWM periods of `pattern` starting at
    the boundary `start_tick`, from all-low, per pattern-table.md section 1 (no guard holds)."""
    s = parse_schedule(table)
    p, n = s["period"], s["channels"]
    first, count, rep = s["patterns"][pattern]
    duties = []
    r = 0
    while len(duties) < periods and (rep == 0 or r < rep):
        for k in range(count):
            dur, duty = s["steps"][first + k]
            duties += [duty] * (dur // p)
        r += 1
    duties = duties[:periods]
    duties += [[0] * n] * (periods - len(duties) + 1)
    edges, level = [], [0] * n
    for i, duty in enumerate(duties):
        b = start_tick + i * p
        for c in range(n):
            hi = p * duty[c] // 1000
            if (hi > 0) != bool(level[c]):
                level[c] = 1 if hi > 0 else 0
                edges.append((b, c, level[c]))
            if 0 < hi < p:
                edges.append((b + hi, c, 0))
                level[c] = 0
    return sorted(edges)
