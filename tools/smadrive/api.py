"""The public Python API of smadrive boards: identify, flash, run, stop, estop, clear, record.

esptool's layering: the `smadrive` commands call this module, this module calls
smadrive.protocol (frames) over smadrive.boards (addresses). Every failure is a
smadrive.errors.SmadriveError with a one-line message, a hint and an exit code.

    from smadrive import api
    with api.connect("qemu://?channels=9") as board:
        print(board.info().crc_text)
        result = board.flash(Path("out/bf.bin").read_bytes(), progress=print)
        board.run("BF")
        board.record("out/edges.jsonl", duration=5.0)
        board.stop()
"""

from __future__ import annotations

import csv
import json
import struct
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from smadrive import protocol as pr
from smadrive.boards import OpenBoard, describe, open_board
from smadrive.errors import (
    ChannelMismatchError,
    Interrupted,
    LinkLostError,
    NoBoardError,
    SmadriveError,
    TableRefusedError,
    VerifyError,
)
from smadrive.table import Table, TableError, validate

#: Formats of `record`: JSON lines (one object per line) or CSV.
RECORD_FORMATS = ("jsonl", "csv")


@dataclass
class BoardInfo:
    """The identify reply in readable form (protocol.md, IDENTIFY)."""

    address: str
    board: str
    firmware: str
    protocol: int
    channels: int
    tick_us: int
    window: int
    max_block: int
    max_table: int
    active_slot: int | None
    crc: int | None  # CRC of the active table, None when the board holds no valid table
    pwm_period: int
    patterns: int
    max_channels_on: int
    reset_reason: str
    slots: list[dict] = field(default_factory=list)

    @property
    def crc_text(self) -> str:
        return "none" if self.crc is None else f"0x{self.crc:08X}"

    def to_dict(self) -> dict:
        d = asdict(self)
        d["crc"] = None if self.crc is None else f"0x{self.crc:08X}"
        for s in d["slots"]:
            s["crc"] = f"0x{s['crc']:08X}"
        return d

    @classmethod
    def from_identify(cls, address: str, d: dict) -> BoardInfo:
        have = d["active_slot"] is not None and d["pwm_period"] != 0
        return cls(
            address=address,
            board=d["board"],
            firmware=d["firmware"],
            protocol=d["protocol"],
            channels=d["channels"],
            tick_us=d["tick_us"],
            window=d["window"],
            max_block=d["max_block"],
            max_table=d["max_table"],
            active_slot=d["active_slot"],
            crc=d["crc"] if have else None,
            pwm_period=d["pwm_period"],
            patterns=d["patterns"] if have else 0,
            max_channels_on=d["max_channels_on"] if have else 0,
            reset_reason=pr.RESET_REASONS.get(d["reset_reason"], str(d["reset_reason"])),
            slots=[dict(s) for s in d["slots"]],
        )


@dataclass
class FlashResult:
    crc: int
    length: int
    skipped: bool  # the board already held this table (same CRC): nothing was sent
    slot: int | None
    seconds: float
    wire_bytes: int = 0  # bytes sent on the link for the upload, framing included
    retransmits: int = 0
    stopped_run: bool = False  # a running pattern was stopped before the upload
    fault: str | None = None  # a fault latched on the board (flashing does not clear it)


@dataclass
class RecordResult:
    path: str
    events: int
    edges: int
    board_seconds: float
    wall_seconds: float
    gaps: int  # telemetry frames lost on the wire (sequence gaps)
    lost: int  # events the board dropped (LOST events' counts)
    run_ended: bool
    first_tick: int | None = None
    last_tick: int | None = None


def check_table(data: bytes, name: str = "table") -> Table:
    """The board's full check of a table, on the host: structure, CRC, every run check."""
    try:
        return validate(data)
    except TableError as e:
        raise TableRefusedError(
            f"{name}: the table breaks its own rules or limits: {e.message()}",
            "fix the pattern source and check it with `smadrive check`",
        ) from None


class Session:
    """A connected board. Use `connect(address)`; close() or `with` ends it (and stops any
    emulated board it started)."""

    def __init__(self, board: OpenBoard, timeout: float = 0.5, retries: int = 8):
        self.board = board
        self.address = board.address
        self.link = pr.Link(board.port, timeout=timeout, retries=retries)
        self._info: BoardInfo | None = None

    # ---- life cycle ----
    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.board.close()

    def _connect(self, attempts: int = 1) -> None:
        try:
            for i in range(attempts):
                try:
                    self.link.connect()
                    return
                except pr.LinkTimeout:
                    if i == attempts - 1:
                        raise
        except pr.LinkTimeout:
            raise NoBoardError(
                f"{describe(self.address)}: no board answers",
                "check the address, the cable and that the board is powered and running "
                "smadrive firmware",
            ) from None

    # ---- commands ----
    def info(self, refresh: bool = True) -> BoardInfo:
        if refresh or self._info is None:
            self._info = BoardInfo.from_identify(self.address, self._guard(self.link.identify))
        return self._info

    def status(self) -> dict:
        return self._guard(self.link.status)

    def _guard(self, fn, *args):
        """Call a link operation; a timeout after connect means the link dropped."""
        try:
            return fn(*args)
        except pr.LinkTimeout as e:
            raise LinkLostError(
                f"{describe(self.address)}: {e.message}",
                "the link dropped: check the cable and the board's power, then retry",
            ) from None
        except OSError as e:  # the port itself failed (unplugged, the emulator died)
            raise LinkLostError(
                f"{describe(self.address)}: the port failed: {e}",
                "the link dropped: check the cable and the board's power, then retry",
            ) from None

    def run(self, pattern: str | int) -> int:
        """Start a pattern (name or index); returns its index. Refused when faulted."""
        info = self.info()
        if info.crc is None:
            raise TableRefusedError(
                f"{describe(self.address)}: run {pattern}: the board holds no valid table",
                "flash one first: smadrive flash FILE --port ADDRESS",
            )
        try:
            return self._guard(self.link.run, pattern)
        except pr.ProtocolError as e:
            if e.status == 74:
                raise TableRefusedError(
                    f"run {pattern}: the board's table (crc {info.crc_text}) has no such pattern",
                    "see its patterns with `smadrive info --port ADDRESS`",
                ) from None
            raise

    def stop(self) -> None:
        self._guard(self.link.stop)

    def estop(self) -> None:
        self._guard(self.link.estop)

    def clear(self) -> tuple[bool, str]:
        """Clear a latched fault; returns (cleared, the reason that was latched)."""
        f = self._guard(self.link.check, self._guard(self.link.request, pr.CLEAR_FAULT), "clear")
        return bool(f.payload[1]), pr.FAULT_NAMES.get(f.payload[2], str(f.payload[2]))

    def flash(
        self,
        data: bytes,
        *,
        force: bool = False,
        verify: bool = True,
        progress: Callable[[int, int], None] | None = None,
        name: str = "table",
    ) -> FlashResult:
        """Upload a table: check it on the host, skip if the board holds the same CRC (unless
        force), stop a running pattern, upload through the window, then verify by identify.

        The board's store writes the inactive slot and switches only after the whole table
        is written and verified, so on any failure (refusal, link loss, Ctrl-C) the board
        keeps its old table; this is checked after the failure and said in the message.
        """
        t0 = time.monotonic()
        table = check_table(data, name)
        info = self.info()
        if table.channel_count != info.channels:
            raise ChannelMismatchError(
                f"{name}: a {table.channel_count}-channel table does not fit "
                f"{info.board} ({info.channels} channels)",
                f"compile the source for a {info.channels}-channel board (robot.channels) "
                "or pick the matching board",
            )
        if table.tick_us != info.tick_us:
            raise ChannelMismatchError(
                f"{name}: the table's tick is {table.tick_us} us, {info.board} runs at "
                f"{info.tick_us} us",
                f'set robot.tick = "{info.tick_us} us" in the source',
            )
        if len(data) > info.max_table:
            raise ChannelMismatchError(
                f"{name}: {len(data)} bytes, the board stores at most {info.max_table}",
                "drop patterns or steps",
            )
        if not force and info.crc == table.crc:
            return FlashResult(table.crc, len(data), True, info.active_slot, 0.0)
        st = self.status()
        fault = str(st["fault"]) if st["state"] == "fault" else None
        stopped = False
        if st["state"] == "running":
            self.stop()
            stopped = True
        sent0, re0 = self.link.bytes_sent, self.link.retransmits
        old = info.crc_text
        try:
            res = self.link.upload(data, block=info.max_block, progress=progress)
        except KeyboardInterrupt:
            raise Interrupted(
                f"flash interrupted by Ctrl-C: {self._after_failure(table.crc, old)}",
                "run the flash again to load the new table",
            ) from None
        except pr.LinkTimeout as e:
            raise LinkLostError(
                f"{describe(self.address)}: link lost during {e.what}: "
                f"{self._after_failure(table.crc, old)}",
                "check the cable and the board's power, then flash again",
            ) from None
        except pr.ProtocolError as e:
            if e.status == 69:
                raise LinkLostError(
                    f"{describe(self.address)}: the board reset during the upload: "
                    f"{self._after_failure(table.crc, old)}",
                    "check the board's power, then flash again",
                ) from None
            raise type(e)(e.status, e.detail, f"{name}: {e.what}", e.hint or "") from None
        wire = self.link.bytes_sent - sent0
        if res["crc"] != table.crc:
            raise VerifyError(
                f"{name}: the board stored crc 0x{res['crc']:08X}, sent 0x{table.crc:08X}",
                "flash again; if it persists the board's flash is failing",
            )
        if verify:
            now = self.info()
            slot = now.slots[now.active_slot] if now.active_slot is not None else None
            if now.crc != table.crc or slot is None or not slot["valid"]:
                raise VerifyError(
                    f"{name}: after the upload the board reports table {now.crc_text}, "
                    f"expected 0x{table.crc:08X}",
                    "flash again; if it persists the board's flash is failing",
                )
        return FlashResult(
            table.crc,
            len(data),
            False,
            res["slot"],
            time.monotonic() - t0,
            wire,
            self.link.retransmits - re0,
            stopped,
            fault,
        )

    def _after_failure(self, new_crc: int, old: str) -> str:
        """After a failed upload: which table the board holds now, checked by identify."""
        if not self.board.alive():
            return f"the emulated board is gone; its flash keeps the old table {old}"
        saved = (self.link.timeout, self.link.retries)
        self.link.timeout, self.link.retries = 0.3, 2
        try:
            self.link.connect()
            now = BoardInfo.from_identify(self.address, self.link.identify())
        except (pr.LinkTimeout, pr.ProtocolError, KeyboardInterrupt, OSError):
            return (
                f"the board did not answer after it; its store keeps the old table {old} "
                "until an upload is verified"
            )
        finally:
            self.link.timeout, self.link.retries = saved
        if now.crc == new_crc:
            return f"the new table 0x{new_crc:08X} was already stored and verified"
        return f"the board keeps its old table {now.crc_text} (checked by identify)"

    def record(
        self,
        path: str | Path,
        duration: float | None = None,
        *,
        fmt: str | None = None,
        pattern: str | int | None = None,
        until_end: bool = False,
        edges: bool = True,
        wall_limit: float | None = None,
        meta: dict | None = None,
    ) -> RecordResult:
        """Record telemetry events to a file (JSON lines or CSV, docs/tools.md).

        Starts `pattern` if given (and stops it at the end). Ends when `duration` seconds of
        board time have passed since the run started (or since the first event), when the run
        ends (`until_end`), or after `wall_limit` seconds of wall time.
        """
        path = Path(path)
        fmt = fmt or ("csv" if path.suffix == ".csv" else "jsonl")
        if fmt not in RECORD_FORMATS:
            raise SmadriveError(f"record: unknown format {fmt!r}", "use jsonl or csv")
        info = self.info()
        if duration is None and not until_end and pattern is None:
            raise SmadriveError("record: nothing ends the recording", "give a duration")
        tick_s = info.tick_us * 1e-6
        limit_ticks = None if duration is None else int(round(duration / tick_s))
        wall_limit = wall_limit if wall_limit is not None else (duration or 10.0) * 20 + 10
        path.parent.mkdir(parents=True, exist_ok=True)
        header = {
            "type": "header",
            "format": "smadrive-telemetry",
            "version": 1,
            "board": info.board,
            "address": self.address,
            "firmware": info.firmware,
            "channels": info.channels,
            "tick_us": info.tick_us,
            "table_crc": info.crc_text,
            "pattern": pattern,
            **(meta or {}),
        }
        events = 0
        n_edges = 0
        lost = 0
        first_tick = None
        last_tick = None
        start_tick = None
        run_ended = False
        link = self.link
        link.events.clear()
        gaps0 = link.event_gaps
        t0 = time.monotonic()
        with open(path, "w", newline="") as f:
            if fmt == "jsonl":
                f.write(json.dumps(header) + "\n")
                writer = None
            else:
                for k, v in header.items():
                    f.write(f"# {k}: {v}\n")
                writer = csv.writer(f)
                writer.writerow(["seq", "tick", "t_s", "kind", "channel", "a", "b"])
            mask = (pr.EDGES if edges else 0) | pr.EVENTS
            self._guard(link.telemetry, mask)
            started_here = False
            try:
                if pattern is not None:
                    self.run(pattern)
                    started_here = True
                done = False
                while not done:
                    self._guard(link._poll_frames)
                    batch, link.events = link.events, []
                    for ev in batch:
                        if first_tick is None:
                            first_tick = ev.tick
                        last_tick = ev.tick
                        if ev.kind == pr.EV_RUN and ev.a == 1 and start_tick is None:
                            start_tick = ev.tick
                        if ev.kind == pr.EV_RUN and ev.a == 0 and start_tick is not None:
                            run_ended = True
                        if ev.kind == pr.EV_LOST:
                            lost += ev.tick
                        if ev.kind == pr.EV_EDGE:
                            n_edges += 1
                        events += 1
                        _write_event(f, writer, ev, tick_s)
                    ref = start_tick if start_tick is not None else first_tick
                    if limit_ticks is not None and ref is not None and last_tick is not None:
                        if last_tick - ref >= limit_ticks:
                            done = True
                    if until_end and run_ended:
                        done = True
                    if time.monotonic() - t0 > wall_limit:
                        done = True
            finally:
                if started_here and not run_ended:
                    try:
                        self.stop()
                        link.poll(0.05)
                        for ev in link.events:
                            events += 1
                            n_edges += ev.kind == pr.EV_EDGE
                            _write_event(f, writer, ev, tick_s)
                        link.events.clear()
                    except SmadriveError:
                        pass
                try:
                    link.telemetry(0)
                except SmadriveError:
                    pass
        ref = start_tick if start_tick is not None else first_tick
        board_s = 0.0 if ref is None or last_tick is None else (last_tick - ref) * tick_s
        return RecordResult(
            str(path),
            events,
            n_edges,
            board_s,
            time.monotonic() - t0,
            link.event_gaps - gaps0,
            lost,
            run_ended,
            first_tick,
            last_tick,
        )


def _write_event(f, writer, ev: pr.Event, tick_s: float) -> None:
    kind = pr.EVENT_NAMES.get(ev.kind, str(ev.kind))
    if writer is not None:
        writer.writerow([ev.seq, ev.tick, f"{ev.tick * tick_s:.6f}", kind, ev.channel, ev.a, ev.b])
        return
    d = {
        "type": "event",
        "seq": ev.seq,
        "tick": ev.tick,
        "t_s": round(ev.tick * tick_s, 6),
        "kind": kind,
        "channel": ev.channel,
        "a": ev.a,
        "b": ev.b,
    }
    if ev.kind == pr.EV_EDGE:
        d["level"] = ev.a
    f.write(json.dumps(d) + "\n")


def read_record(path: str | Path) -> tuple[dict, list[dict]]:
    """Read a recording back: (header, events), each event a dict as in the JSON lines form."""
    path = Path(path)
    text = path.read_text()
    if text.startswith("{"):
        lines = [json.loads(x) for x in text.splitlines() if x.strip()]
        return lines[0], [x for x in lines[1:] if x.get("type") == "event"]
    header: dict = {}
    rows = []
    body = []
    for line in text.splitlines():
        if line.startswith("# "):
            k, _, v = line[2:].partition(": ")
            header[k] = v
        else:
            body.append(line)
    for r in csv.DictReader(body):
        ev = {
            "type": "event",
            "seq": int(r["seq"]),
            "tick": int(r["tick"]),
            "t_s": float(r["t_s"]),
            "kind": r["kind"],
            "channel": int(r["channel"]),
            "a": int(r["a"]),
            "b": int(r["b"]),
        }
        if ev["kind"] == "edge":
            ev["level"] = ev["a"]
        rows.append(ev)
    return header, rows


def connect(address: str, *, timeout: float = 0.5, retries: int = 8) -> Session:
    """Open a board address (pyserial URL, posix://, qemu://, twin://) and connect to it."""
    board = open_board(address)
    session = Session(board, timeout=timeout, retries=retries)
    try:
        # An emulated board may need a moment after its port opens (QEMU boots the guest
        # on the first connection): more attempts, same per-attempt timeout.
        session._connect(attempts=3 if board.kind != "serial" else 1)
    except BaseException:
        board.close()
        raise
    return session


def crc_of(data: bytes) -> int:
    return struct.unpack("<I", data[-4:])[0]
