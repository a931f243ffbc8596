#!/usr/bin/env python3
"""Uploads through a damaged line at a few byte error rates: how many complete, and that no
corrupt table is ever accepted (out/reliability/noisy_link.json, bench/reliability.py).

    .venv/bin/python bench/noisy_link.py                          # posix, 5 rates
    .venv/bin/python bench/noisy_link.py --rates 0,0.01 --uploads 6

The line is hil/noisy_link.py (each byte, with probability `rate`, dropped, duplicated or
one bit flipped, seeded, both ways) between the host and the posix port. Per rate: valid
uploads (their END reply must carry their CRC) and corrupt ones (a byte of the body flipped
after the CRC was computed: E_CRC; a wrong CRC announced: UPLOAD_CRC), then, on the clean
line, IDENTIFY must show the last table that completed (or one whose upload the host gave up
after the board had executed its END: the reply was lost, the table is verified). A host
that gives up (link lost after 8 retransmissions) is counted, not hidden.
"""

from __future__ import annotations

import argparse
import json
import random
import struct
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "hil"), str(ROOT / "tools")]

import serial
import support as su
import targets
from noisy_link import NoisyLink
from smadrive import protocol as pr

OUT = ROOT / "out" / "reliability" / "noisy_link.json"


def announce_wrong_crc(link: pr.Link, table: bytes) -> None:
    crc = su.crc_of(table) ^ 0x5A5A5A5A
    link.check(link.request(pr.UPLOAD_BEGIN, struct.pack("<II", len(table), crc),
                            link.begin_timeout), "upload begin")  # fmt: skip
    cmds = [(pr.UPLOAD_BLOCK, struct.pack("<I", o) + table[o : o + 128])
            for o in range(0, len(table), 128)]  # fmt: skip
    for r in link.pipeline(cmds):
        link.check(r, "upload block")
    link.check(link.request(pr.UPLOAD_END, timeout=link.end_timeout), "upload end")


def reconnect(link: pr.Link, r: dict) -> bool:
    """A new session after the host gave up, as the tools do (protocol.md 4.3)."""
    try:
        link.connect()
        return True
    except pr.LinkTimeout:
        r["reconnect_failed"] = r.get("reconnect_failed", 0) + 1
        return False


def one_rate(
    rate: float, uploads: int, corrupt: int, seed: int, exe: Path, work: Path
) -> dict:
    data = targets.board_data("posix", None)
    t = targets.Target(data, "posix", work, 9, posix_exe=exe)
    t.fresh()
    tables = [su.walk_table(9, salt=s) for s in range(1, uploads + 2)]
    t.link().upload(tables[0])
    # the tables the board may hold now: the last completed one, and any whose upload the
    # host gave up after its END was executed (the reply lost: verified and active)
    allowed = {su.crc_of(tables[0])}
    rng = random.Random(seed)
    proxy = NoisyLink(t.port, rate=rate, seed=seed).start()
    port = serial.serial_for_url(proxy.url, timeout=0.02)
    link = pr.Link(port, timeout=0.5)
    r = {"rate": rate, "uploads_tried": 0, "uploads_completed": 0, "gave_up": 0,
         "corrupt_tried": 0, "corrupt_refused": 0, "corrupt_accepted": 0,
         "corrupt_gave_up": 0}  # fmt: skip
    t0 = time.monotonic()
    try:
        link.connect()
        for k in range(uploads):
            table = tables[k + 1]
            r["uploads_tried"] += 1
            try:
                got = link.upload(table)
            except pr.LinkTimeout as e:
                r["gave_up"] += 1
                r.setdefault("gave_up_why", []).append(str(e))
                allowed.add(su.crc_of(table))
                if not reconnect(link, r):
                    break
                continue
            if got["crc"] != su.crc_of(table):
                raise AssertionError(f"rate {rate}: upload took 0x{got['crc']:08X}")
            r["uploads_completed"] += 1
            allowed = {su.crc_of(table)}
        for k in range(corrupt):
            r["corrupt_tried"] += 1
            base = tables[k % len(tables)]
            try:
                if k % 2 == 0:
                    bad = bytearray(base)
                    bad[rng.randrange(32, len(bad) - 4)] ^= 1 << rng.randrange(8)
                    link.upload(bytes(bad))
                else:
                    announce_wrong_crc(link, base)
                r["corrupt_accepted"] += 1  # must never happen
            except pr.LinkTimeout:
                r["corrupt_gave_up"] += 1
                if not reconnect(link, r):
                    break
            except pr.ProtocolError as e:
                if e.status not in (6, 78):
                    raise AssertionError(
                        f"rate {rate}: corrupt table refused with {e.name}"
                    ) from None
                r["corrupt_refused"] += 1
    finally:
        proxy.stop()
        port.close()
    seconds = time.monotonic() - t0
    up, down = proxy.stats["host->board"], proxy.stats["board->host"]
    r["bytes"] = up.bytes + down.bytes
    r["damaged"] = up.damaged + down.damaged
    r["measured_error_rate"] = r["damaged"] / r["bytes"] if r["bytes"] else 0.0
    r["retransmits"] = link.retransmits
    r["seconds"] = round(seconds, 1)
    info = t.link().identify()  # the clean line
    r["board_holds_a_verified_table"] = info["crc"] in allowed and bool(
        info["slots"][info["active_slot"]]["valid"]
    )
    t.close()
    if not r["board_holds_a_verified_table"]:
        raise AssertionError(f"rate {rate}: the board holds 0x{info['crc']:08X}, none of "
                             f"{sorted(hex(c) for c in allowed)}")  # fmt: skip
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="0,0.001,0.003,0.01,0.02")
    ap.add_argument("--uploads", type=int, default=3, help="valid uploads per rate")
    ap.add_argument("--corrupt", type=int, default=4, help="corrupt uploads per rate")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sma-posix", default=str(targets.sb.POSIX_EXE))
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="smadrive-noisy-") as tmp:
        for i, rate in enumerate(float(x) for x in args.rates.split(",")):
            work = Path(tmp) / f"r{i}"
            work.mkdir()
            row = one_rate(
                rate,
                args.uploads,
                args.corrupt,
                args.seed + i,
                Path(args.sma_posix),
                work,
            )
            rows.append(row)
            print(f"byte error rate {row['measured_error_rate']:.4f} (set {rate:g}): uploads "
                  f"{row['uploads_completed']}/{row['uploads_tried']} completed "
                  f"({row['gave_up']} gave up), corrupt {row['corrupt_refused']} refused, "
                  f"{row['corrupt_accepted']} accepted, {row['corrupt_gave_up']} gave up; "
                  f"{row['retransmits']} retransmissions, {row['seconds']} s", flush=True)  # fmt: skip
    d = {"board": "posix", "rates": rows,
         "corrupt_accepted": sum(r["corrupt_accepted"] for r in rows)}  # fmt: skip
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(d, indent=1) + "\n")
    print(
        f"corrupt tables accepted: {d['corrupt_accepted']} (target 0); written to {OUT}"
    )
    return 0 if d["corrupt_accepted"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
