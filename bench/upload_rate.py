#!/usr/bin/env python3
"""Upload time of the largest table (13 292 bytes) against the time its bytes need at the line rate.

    .venv/bin/python bench/upload_rate.py [--board qemu://?channels=22] [--runs 3] [--baud 115200]

For each run: a fresh emulated board, then `smadrive.api` flash of a maximal v1 table
(22 channels, 8 coil types, 16 patterns, 256 steps; checked by the host validator first) with
verify. Printed: the wall time of the whole flash (UPLOAD_BEGIN .. UPLOAD_END, verify), the
time of the block transfer alone, the bytes that crossed the link each way (framing, acks),
and the line-rate limits at 8N1 (10 bits a byte): the table's own bytes, and every byte of
the exchange (host frames + board replies, full duplex: the larger direction bounds it).

Over QEMU the mps2 UART model does not pace bytes at the configured baud rate, so the
emulated link can beat the line rate; a real 115200-baud UART cannot. The ratio is printed
either way. --pace sends the host's bytes no faster than the line rate (a real UART's
transmitter), which measures what the protocol (window, acks, barriers) costs at that rate.
"Blocks" is timed from the first block's acknowledgement to the last's.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

from smadrive import api
from smadrive import protocol as pr
from smadrive.table import validate


def max_table(channels: int = 22) -> bytes:
    steps = [
        (
            100,
            [
                100 + (c * 37 + k * 11) % 300 if (c + k) % 3 == 0 else 0
                for c in range(channels)
            ],
        )
        for k in range(256)
    ]
    pats = [(f"P{i}", 16 * i, 16, 0) for i in range(16)]
    return pr.build_table(channels, 100, steps, pats, coil_types=8)


def one_run(address: str, data: bytes, pace_s: float = 0.0) -> dict:
    with api.connect(address) as board:
        link = board.link
        if pace_s:
            # A host UART at the line rate: every byte takes pace_s to leave (the board's
            # replies are short and not paced): what the window costs at a real baud rate.
            raw_send = link.send
            ready = [time.monotonic()]

            def paced(wire: bytes) -> None:
                now = time.monotonic()
                ready[0] = max(ready[0], now) + len(wire) * pace_s
                raw_send(wire)
                if ready[0] > now:
                    time.sleep(ready[0] - now)

            link.send = paced
        marks = {}

        def progress(done: int, total: int) -> None:
            marks.setdefault("first", time.monotonic())
            if done >= total:
                marks["last"] = time.monotonic()

        tx0, rx0 = link.bytes_sent, link.bytes_received
        t0 = time.monotonic()
        r = board.flash(data, force=True, progress=progress)
        t1 = time.monotonic()
        assert not r.skipped and board.info().crc == r.crc
        return {
            "flash_s": t1 - t0,
            "upload_s": r.seconds,
            "blocks_s": marks["last"] - marks["first"],
            "tx": link.bytes_sent - tx0,
            "rx": link.bytes_received - rx0,
            "window": board.info().window,
            "retransmits": r.retransmits,
        }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", default="qemu://?channels=22")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--baud", type=int, default=115200)
    ap.add_argument(
        "--pace", action="store_true", help="pace host bytes at the line rate"
    )
    args = ap.parse_args()
    data = max_table(22)
    validate(data)
    assert len(data) == 13292
    byte_s = 10 / args.baud  # 8N1
    runs = [
        one_run(args.board, data, byte_s if args.pace else 0.0)
        for _ in range(args.runs)
    ]
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    table_line = len(data) * byte_s
    wire_line = max(med["tx"], med["rx"]) * byte_s
    paced = ", host bytes paced at the line rate" if args.pace else ""
    print(
        f"board {args.board}: window {med['window']:.0f}, {args.runs} runs, medians{paced}"
    )
    print(
        f"table: {len(data)} bytes (the largest v1 table), crc 0x{api.crc_of(data):08X}"
    )
    print(
        f"link bytes: {med['tx']:.0f} host->board (framing {med['tx'] / len(data) - 1:+.1%}), "
        f"{med['rx']:.0f} board->host; retransmits {med['retransmits']:.0f}"
    )
    print(f"line rate {args.baud} baud 8N1: {1 / byte_s:.0f} bytes/s")
    print(f"  table bytes alone at the line rate:   {table_line:.3f} s")
    print(f"  every byte of the exchange at it:     {wire_line:.3f} s")
    print(
        f"measured: blocks {med['blocks_s']:.3f} s ({med['blocks_s'] / table_line:.2f} x the "
        f"table's line time), whole flash {med['upload_s']:.3f} s incl. begin/end/verify "
        f"({med['upload_s'] / table_line:.2f} x)"
    )
    print(
        f"  (UPLOAD_END validates and commits on the board: "
        f"{med['upload_s'] - med['blocks_s']:.3f} s of the flash outside the block transfer)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
