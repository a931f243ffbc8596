"""Minimal host side of the smadrive board protocol (docs/spec/protocol.md) and a table builder.

Used by the hil tests; written so the tools can reuse it or move it into tools/smadrive/:
no dependency beyond the standard library and a pyserial-like port object (read(n), write(b),
with a read timeout set on the port).

    link = Link(serial.serial_for_url("/tmp/sma.pty", timeout=0.05))
    link.connect()
    info = link.identify()
    link.upload(table_bytes)
    link.telemetry(EDGES | EVENTS)
    link.run(0)
    events = link.collect(until=lambda evs: len(evs) > 100, timeout=5)
"""

from __future__ import annotations

import struct
import time
import zlib
from dataclasses import dataclass, field

# Message types (protocol.md section 4).
CONNECT, IDENTIFY, STATUS = 0x01, 0x02, 0x03
UPLOAD_BEGIN, UPLOAD_BLOCK, UPLOAD_END = 0x10, 0x11, 0x12
RUN, STOP, ESTOP, CLEAR_FAULT = 0x20, 0x21, 0x22, 0x23
HEARTBEAT, TELEMETRY_CFG = 0x30, 0x31
TELEMETRY, ERROR, REPLY = 0x70, 0x7F, 0x80

# Telemetry enable bits and event kinds (section 7).
EDGES, EVENTS = 0x01, 0x02
EV_EDGE, EV_HOLD, EV_FAULT, EV_LOST, EV_RUN, EV_FAULT_CLEAR = 1, 2, 3, 4, 5, 6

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


def cobs_encode(data: bytes) -> bytes:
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
    seq: int
    tick: int
    kind: int
    channel: int
    a: int
    b: int


class ProtocolError(Exception):
    def __init__(self, status: int, detail: tuple = (), what: str = ""):
        self.status = status
        self.detail = detail
        name = STATUS_NAMES.get(status, f"E{status}")
        super().__init__(f"{what}: {name} ({status}) detail={detail}")


def error_detail(payload: bytes) -> tuple:
    """(offset, pattern, step, channel, period) of an error reply, -1 where not applicable."""
    if len(payload) >= 21:
        return struct.unpack_from("<5i", payload, 1)
    return ()


@dataclass
class Link:
    port: object
    timeout: float = 0.5
    retries: int = 8
    seq: int = 0
    window: int = 1
    rxbuf: bytearray = field(default_factory=bytearray)
    events: list = field(default_factory=list)
    next_event_seq: int | None = None
    bad_frames: int = 0

    # ---- framing ----
    def _poll_frames(self) -> list[Frame]:
        data = self.port.read(4096)
        frames = []
        if data:
            self.rxbuf += data
        while True:
            i = self.rxbuf.find(0)
            if i < 0:
                break
            chunk, self.rxbuf = bytes(self.rxbuf[:i]), self.rxbuf[i + 1 :]
            if not chunk:
                continue
            try:
                raw = cobs_decode(chunk)
            except ValueError:
                self.bad_frames += 1
                continue
            if len(raw) < 7 or zlib.crc32(raw[:-4]) != struct.unpack("<I", raw[-4:])[0]:
                self.bad_frames += 1
                continue
            f = Frame(raw[0], raw[1], raw[2], raw[3:-4])
            if f.type == TELEMETRY:
                self._telemetry(f.payload)
            else:
                frames.append(f)
        return frames

    def _telemetry(self, p: bytes) -> None:
        first, count = struct.unpack_from("<HB", p)
        for i in range(count):
            tick, kind, ch, a, b = struct.unpack_from("<IBBBB", p, 3 + 8 * i)
            self.events.append(Event((first + i) & 0xFFFF, tick, kind, ch, a, b))

    def send(self, wire: bytes) -> None:
        self.port.write(wire)

    def _next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFF
        return self.seq

    # ---- requests ----
    def request(
        self, type_: int, payload: bytes = b"", timeout: float | None = None
    ) -> Frame:
        """Send one command and wait for its reply, retransmitting on timeout or NAK."""
        seq = self._next_seq()
        return self._exchange(type_, seq, payload, timeout or self.timeout)

    def _exchange(self, type_: int, seq: int, payload: bytes, timeout: float) -> Frame:
        wire = frame(type_, seq, payload)
        for attempt in range(self.retries):
            # a 0x00 first ends any partial frame the board holds (protocol.md 4.3)
            self.send(wire if attempt == 0 else b"\x00" + wire)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                for f in self._poll_frames():
                    if f.type == (type_ | REPLY) and f.seq == seq:
                        return f
                    if f.type == ERROR:
                        deadline = 0  # NAK: retransmit now
                        break
        raise TimeoutError(f"no reply to type 0x{type_:02X} seq {seq}")

    def pipeline(
        self, commands: list[tuple[int, bytes]], timeout: float | None = None
    ) -> list:
        """Send commands with up to `window` unacknowledged (go-back-N), replies in order."""
        timeout = timeout or self.timeout
        base = (self.seq + 1) & 0xFF
        seqs = [(base + i) & 0xFF for i in range(len(commands))]
        replies: list[Frame | None] = [None] * len(commands)
        acked, sent, tries, resend = 0, 0, 0, False
        deadline = time.monotonic() + timeout
        while acked < len(commands):
            while sent < len(commands) and sent - acked < self.window:
                t, p = commands[sent]
                self.send((b"\x00" if resend else b"") + frame(t, seqs[sent], p))
                resend = False
                sent += 1
            for f in self._poll_frames():
                if f.type == ERROR:
                    sent, resend = (
                        acked,
                        True,
                    )  # go back to the first unacknowledged frame
                    continue
                if (
                    acked < len(commands)
                    and f.seq == seqs[acked]
                    and f.type == (commands[acked][0] | REPLY)
                ):
                    replies[acked] = f
                    acked += 1
                    deadline = time.monotonic() + timeout
            if time.monotonic() > deadline:
                tries += 1
                if tries > self.retries:
                    raise TimeoutError(f"pipeline stalled at {acked}/{len(commands)}")
                sent, resend = acked, True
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
        self.port.write(b"\x00")  # ends any partial frame the board may hold
        self.seq = int(time.monotonic() * 1000) & 0xFF
        f = self.check(self._exchange(CONNECT, self.seq, b"", self.timeout), "connect")
        version, window, max_block, max_out = struct.unpack_from("<BBHH", f.payload, 1)
        self.window = window
        return {
            "protocol": version,
            "window": window,
            "max_block": max_block,
            "max_payload": max_out,
        }

    def identify(self) -> dict:
        p = self.check(self.request(IDENTIFY), "identify").payload
        d = {
            "protocol": p[1],
            "firmware": f"{p[2]}.{p[3]}.{p[4]}",
            "board": p[5:21].rstrip(b"\0").decode(),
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
            d["slots"].append(
                {"valid": bool(valid), "sequence": seq, "length": length, "crc": crc}
            )
        d["crc"], d["pwm_period"] = struct.unpack_from("<IH", p, 59)
        d["max_channels_on"], d["coil_types"], d["patterns"] = p[65], p[66], p[67]
        n = d["channels"] if d["pwm_period"] else 0
        d["channel_type"] = list(p[68 : 68 + n])
        d["limits"] = [
            p[68 + n + 40 * i : 68 + n + 40 * (i + 1)] for i in range(d["coil_types"])
        ]
        return d

    def status(self) -> dict:
        p = self.check(self.request(STATUS), "status").payload
        n = p[49]
        return {
            "state": ["idle", "running", "fault"][p[1]],
            "fault": FAULT_NAMES.get(p[2], p[2]),
            "fault_channel": struct.unpack_from("<b", p, 3)[0],
            "fault_tick": struct.unpack_from("<I", p, 4)[0],
            "pattern": None if p[10] == 0xFF else p[10],
            "step": struct.unpack_from("<H", p, 11)[0],
            "period": struct.unpack_from("<I", p, 15)[0],
            "tick": struct.unpack_from("<I", p, 19)[0],
            "levels": struct.unpack_from("<I", p, 23)[0],
            "held": struct.unpack_from("<I", p, 27)[0],
            "rx_dropped": struct.unpack_from("<I", p, 31)[0],
            "tlm_seq": struct.unpack_from("<H", p, 35)[0],
            "tlm_lost": struct.unpack_from("<I", p, 37)[0],
            "heat_mk": list(struct.unpack_from(f"<{n}I", p, 50)),
        }

    def upload(self, table: bytes, block: int = 256) -> dict:
        crc = struct.unpack("<I", table[-4:])[0]
        f = self.request(UPLOAD_BEGIN, struct.pack("<II", len(table), crc), timeout=5.0)
        self.check(f, "upload begin")
        cmds = [
            (UPLOAD_BLOCK, struct.pack("<I", o) + table[o : o + block])
            for o in range(0, len(table), block)
        ]
        for i, r in enumerate(self.pipeline(cmds)):
            self.check(r, f"upload block {i}")
        f = self.check(self.request(UPLOAD_END, timeout=10.0), "upload end")
        slot, crc_back, seq = struct.unpack_from("<BII", f.payload, 1)
        return {"slot": slot, "crc": crc_back, "sequence": seq}

    def run(self, pattern: int | str) -> int:
        arg = (
            bytes([pattern]) if isinstance(pattern, int) else b"\xff" + pattern.encode()
        )
        return self.check(self.request(RUN, arg), "run").payload[1]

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

    def collect(self, until, timeout: float = 5.0) -> list[Event]:
        """Read telemetry until until(events) is true; returns the events so far."""
        deadline = time.monotonic() + timeout
        while not until(self.events):
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"telemetry: {len(self.events)} events, condition not met"
                )
            self._poll_frames()
        return self.events


# ---- pattern table v1 builder (docs/spec/pattern-table.md), for tests ----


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
) -> bytes:
    """A table with one coil type; steps = [(duration_ticks, [duty per channel])];
    patterns = [(name, first_step, step_count, repeat)] (default: one over all steps)."""
    coil = coil or CoilType()
    patterns = patterns or [("P0", 0, len(steps), 0)]
    total = (
        32
        + 40
        + 12 * channels
        + 24 * len(patterns)
        + (4 + 2 * channels) * len(steps)
        + 4
    )
    b = bytearray(b"SMAT")
    b += struct.pack(
        "<HHIHHBBBBHHII",
        1,
        32,
        total,
        tick_us,
        pwm_period,
        channels,
        1,
        len(patterns),
        max_on or channels,
        len(steps),
        0,
        0,
        0,
    )
    b += struct.pack(
        "<8sHHIIIHHIII",
        coil.name.encode(),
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
