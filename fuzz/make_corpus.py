"""Writes the seed corpus fuzz/corpus/<target>/ from the golden vectors, the protocol client's
own frames, the shipped scenes and store images; deterministic, so re-running changes nothing.

    .venv/bin/python fuzz/make_corpus.py          # rewrite fuzz/corpus/
    .venv/bin/python fuzz/make_corpus.py --check  # exit 1 if the files on disk differ
"""

from __future__ import annotations

import argparse
import os
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

from smadrive import protocol as P

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "tests" / "vectors"
OUT = ROOT / "fuzz" / "corpus"


def vector(name: str, kind: str = "valid") -> bytes:
    return (VECTORS / kind / name / "table.bin").read_bytes()


def harness_tables(fuzz_bin: Path) -> dict[str, bytes]:
    """The firmware target's own small tables (fast<i>-<channels>.bin), which validate in a
    fraction of the shipped tables' time: store seeds built on them fuzz faster."""
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, SMA_FUZZ_DUMP_TABLES=d)
        subprocess.run(
            [str(fuzz_bin / "fuzz_firmware"), "-runs=0", str(OUT / "firmware" / "run-stop")],
            env=env,
            check=True,
            capture_output=True,
        )
        return {p.stem: p.read_bytes() for p in sorted(Path(d).glob("*.bin"))}


# ---- fuzz_table: mode byte (bit 0 fix length, bit 1 fix CRC) + table bytes -------------------


def table_seeds() -> dict[str, bytes]:
    out = {}
    for kind in ("valid", "invalid"):
        for d in sorted((VECTORS / kind).iterdir()):
            if (d / "table.bin").is_file():
                out[f"{kind}-{d.name}"] = b"\x00" + (d / "table.bin").read_bytes()
    # The same small valid tables with the harness fixing length and CRC, so mutations of
    # their fields get past E_CRC at once.
    for name in ("minimal", "exact_limits", "multi_type", "repeat_n", "names", "steady_at_cap"):
        out[f"fixed-{name}"] = b"\x03" + vector(name)
    return out


# ---- fuzz_store: flags + per slot (64-byte header, u16 length, table) ------------------------


def slot_header(table: bytes, seq: int, commit: bool = True) -> bytes:
    """The slot header of docs/firmware.md (The store), as sma_store_end writes it."""
    h = struct.pack("<4sHHIII", b"SMAS", 1, 64, seq, len(table), struct.unpack("<I", table[-4:])[0])
    h += struct.pack("<I", zlib.crc32(h))
    h += b"\xff" * (60 - len(h)) + (b"CMIT" if commit else b"\xff\xff\xff\xff")
    assert len(h) == 64
    return h


def store_image(flags: int, slots: list[tuple[bytes, bytes]]) -> bytes:
    out = bytes([flags])
    for header, table in slots:
        out += header + struct.pack("<H", len(table)) + table
    return out


def store_seeds(fast_tables: dict[str, bytes]) -> dict[str, bytes]:
    """On the harness's small tables: a shipped table costs ~150 ms per boot under the
    sanitizers, these ~1 ms (the shipped ones are table seeds)."""
    circ, fast, steel = fast_tables["fast0-9"], fast_tables["fast1-9"], fast_tables["fast2-9"]
    sphere, maxch = fast_tables["fast0-22"], fast_tables["fast1-22"]
    erased = (b"\xff" * 64, b"")
    torn = bytearray(fast)
    torn[100] ^= 0x40  # a table byte changed after commit: the slot must not boot
    badhdr = bytearray(slot_header(fast, 2))
    badhdr[8] ^= 1  # sequence changed under the header CRC
    return {
        "erased": store_image(0, [erased, erased]),
        "one-valid": store_image(0, [(slot_header(circ, 1), circ), erased]),
        "two-valid": store_image(0, [(slot_header(circ, 1), circ), (slot_header(fast, 2), fast)]),
        "newer-in-slot0": store_image(
            0, [(slot_header(steel, 7), steel), (slot_header(fast, 6), fast)]
        ),
        "equal-sequence": store_image(
            0, [(slot_header(circ, 3), circ), (slot_header(steel, 3), steel)]
        ),
        "marker-missing": store_image(
            0, [(slot_header(circ, 1), circ), (slot_header(fast, 2, commit=False), fast)]
        ),
        "table-rotted": store_image(
            0, [(slot_header(circ, 1), circ), (slot_header(fast, 2), bytes(torn))]
        ),
        "header-crc-bad": store_image(0, [(slot_header(circ, 1), circ), (bytes(badhdr), fast)]),
        "wrong-board": store_image(0, [(slot_header(sphere, 1), sphere), erased]),
        "sphere-22": store_image(
            1, [(slot_header(sphere, 1), sphere), (slot_header(maxch, 2), maxch)]
        ),
        "sealed-by-harness": store_image(
            0x1E, [(b"\x00" * 64, vector("minimal")), (b"\x00" * 64, circ)]
        ),
    }


# ---- fuzz_firmware: config byte + operations (fuzz/src/fuzz_firmware.c) ----------------------


def raw(wire: bytes) -> bytes:
    """Operation 0 (raw wire bytes), as many as the wire needs (32 bytes each)."""
    out = b""
    for i in range(0, len(wire), 32):
        chunk = wire[i : i + 32]
        out += bytes([((len(chunk) - 1) << 3) | 0]) + chunk
    return out


def ticks(n8: int) -> bytes:
    """Operation 2: n8 * 8 ticks (n8 in 1..32)."""
    return bytes([((n8 - 1) << 3) | 2])


class Host:
    """The protocol client's frames (smadrive.protocol.frame) with consecutive seq numbers."""

    def __init__(self, first: int = 9):
        self.seq = first

    def connect(self) -> bytes:
        w = P.frame(P.CONNECT, self.seq)
        self.seq += 1
        return raw(w)

    def cmd(self, type_: int, payload: bytes = b"") -> bytes:
        w = P.frame(type_, self.seq, payload)
        self.seq = (self.seq + 1) & 0xFF
        return raw(w)

    def upload(self, table: bytes) -> bytes:
        crc = struct.unpack("<I", table[-4:])[0]
        out = self.cmd(P.UPLOAD_BEGIN, struct.pack("<II", len(table), crc))
        for off in range(0, len(table), 256):
            out += self.cmd(P.UPLOAD_BLOCK, struct.pack("<I", off) + table[off : off + 256])
        return out + self.cmd(P.UPLOAD_END)


def firmware_seeds() -> dict[str, bytes]:
    out = {}
    h = Host()
    out["identify-status"] = (
        b"\x02" + h.connect() + h.cmd(P.IDENTIFY) + h.cmd(P.STATUS) + ticks(4) + h.cmd(P.STATUS)
    )
    h = Host()
    out["run-stop"] = (
        b"\x02"
        + h.connect()
        + h.cmd(P.TELEMETRY_CFG, b"\x03")
        + h.cmd(P.RUN, b"\x00")
        + ticks(32)
        + ticks(32)
        + h.cmd(P.STATUS)
        + h.cmd(P.STOP)
        + ticks(2)
    )
    h = Host()
    out["mix-patterns"] = (
        b"\x06"
        + h.connect()
        + h.cmd(P.TELEMETRY_CFG, b"\x03")
        + h.cmd(P.RUN, b"\xffburst")
        + ticks(16)
        + h.cmd(P.RUN, b"\xffburst")
        + ticks(32)
        + h.cmd(P.CLEAR_FAULT)
        + h.cmd(P.RUN, b"\x02")
        + ticks(32)
        + h.cmd(P.RUN, b"\x01")
        + ticks(32)
        + h.cmd(P.STATUS)
    )
    h = Host()
    out["heartbeat-lost"] = (
        b"\x02"
        + h.connect()
        + h.cmd(P.HEARTBEAT, struct.pack("<H", 2))
        + h.cmd(P.RUN, b"\x00")
        + ticks(8)
        + h.cmd(P.STATUS)
    )
    h = Host()
    out["estop-clear"] = (
        b"\x02"
        + h.connect()
        + h.cmd(P.RUN, b"\x00")
        + ticks(4)
        + raw(P.frame(P.ESTOP, 200))
        + h.cmd(P.RUN, b"\x00")
        + h.cmd(P.CLEAR_FAULT)
        + h.cmd(P.RUN, b"\x00")
        + ticks(4)
    )
    h = Host()
    out["upload-circular"] = (
        b"\x00" + h.connect() + h.upload(vector("circular")) + h.cmd(P.IDENTIFY)
    )
    h = Host()
    out["upload-refused"] = b"\x02" + h.connect() + h.upload(vector("minimal"))
    h = Host()
    out["upload-sphere-22"] = b"\x01" + h.connect() + h.upload(vector("sphere"))
    h = Host()
    bad = bytearray(P.frame(P.STATUS, 10))
    bad[3] ^= 0x10
    out["corrupt-and-resend"] = (
        b"\x02"
        + h.connect()
        + raw(bytes(bad))
        + raw(b"\x00")
        + h.cmd(P.STATUS)
        + raw(P.frame(P.STATUS, 99))
        + raw(P.frame(P.STATUS, 9))
    )
    # Harness operations: uploads of its tables, reboot, skipped ticks, slow host, stall.
    h = Host()
    out["harness-ops"] = (
        b"\x12"
        + bytes([0 << 3 | 3])
        + h.cmd(P.RUN, b"\x00")
        + bytes([3 << 3 | 1, P.RUN, 0xFF, 1, 1])
        + ticks(8)
        + bytes([(31 << 3) | 5])
        + bytes([2 << 3 | 4])
        + bytes([1 << 3 | 6])
        + bytes([20 << 3 | 7])
    )
    # Operation 4 with arg >= 16: RUN by index. Burst, then pulse while channel 0 is still
    # on: its next on-period comes before its cooldown (a hold); burst over burst: on-time.
    run = [bytes([(16 + k) << 3 | 4]) for k in range(3)]
    out["mix-holds"] = b"\x12" + run[1] + ticks(3) + run[2] + ticks(16)
    out["mix-faults-22"] = (
        b"\x15" + run[1] + ticks(3) + run[2] + ticks(16) + run[1] + ticks(32) + run[1] + ticks(32)
    )
    # Table 2 (small budget, P = 10): a burst replayed over itself is held for its budget,
    # a pulse replayed every period for its heat.
    up2 = bytes([2 << 3 | 3])
    out["hold-budget"] = b"\x10" + up2 + (run[1] + ticks(2)) * 20
    out["hold-thermal"] = b"\x10" + up2 + (run[2] + ticks(1)) * 12
    out["upload-mutated"] = (
        b"\x13" + bytes([(1 | 8 | 16) << 3 | 3, 0x40, 0x00, 0x07]) + bytes([4 << 3 | 6])
    )
    out["telemetry-slow"] = (
        b"\x16"
        + bytes([1 << 3 | 1, P.TELEMETRY_CFG, 0xFF, 1, 3])
        + bytes([1 << 3 | 1, P.RUN, 0xFF, 1, 0])
        + bytes([2 << 3 | 5])
        + ticks(16)
    )
    return out


# ---- fuzz_scene: the shipped scenes, one with overrides --------------------------------------


def scene_seeds() -> dict[str, bytes]:
    out = {}
    for f in sorted((ROOT / "sim" / "scenes").glob("*.toml")):
        out[f.stem] = f.read_bytes()
    first = min((ROOT / "sim" / "scenes").glob("*.toml")).read_bytes()
    out["with-overrides"] = first + b'\x00options.dt = "1 ms"\x00terrain.kind = "step"'
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare with the files on disk")
    ap.add_argument(
        "--fuzz-bin",
        type=Path,
        default=ROOT / "build" / "fuzz" / "fuzz",
        help="the fuzz build's binaries (cmake --preset fuzz)",
    )
    args = ap.parse_args()
    differ = []
    seeds = {
        "table": table_seeds,
        "firmware": firmware_seeds,
        "store": lambda: store_seeds(harness_tables(args.fuzz_bin)),
        "scene": scene_seeds,
    }
    for target, make in seeds.items():
        d = OUT / target
        want = make()
        have = {p.name: p.read_bytes() for p in d.glob("*")} if d.is_dir() else {}
        if have != want:
            differ.append(target)
        if not args.check:
            d.mkdir(parents=True, exist_ok=True)
            for name in set(have) - set(want):
                (d / name).unlink()
            for name, data in want.items():
                (d / name).write_bytes(data)
        print(f"{target}: {len(want)} seeds, {sum(map(len, want.values()))} bytes")
    if args.check and differ:
        print(f"corpus differs from make_corpus.py: {', '.join(differ)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
