#!/usr/bin/env bash
# Stack high-water mark of the mps2-an386 firmware on the M4 (QEMU) after a full session:
# connect, identify, upload and validate a 22-channel table, run it with edge telemetry, status,
# stop. The reset handler paints the stack; QEMU's monitor reads it back afterwards.
# usage: bench/firmware_stack.sh [CHANNELS]   (needs the arm build)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python; [ -x "$PY" ] || PY=python3
exec "$PY" - "${1:-22}" <<'PYEOF'
import re
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, "hil")
import serial  # pyserial
import qemu_board
import smaproto

PAINT = 0x57AC57AC
channels = int(sys.argv[1])
elf = qemu_board.MPS2_ELF
syms = {}
for line in subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True,
                           check=True).stdout.splitlines():
    parts = line.split()
    if len(parts) == 3:
        syms[parts[2]] = int(parts[0], 16)
bottom, top = syms["_sstack"], syms["_estack"]

steps = [(1000, [50 + ((c * 41 + k * 97) % 900) for c in range(channels)]) for k in range(3)]
steps.append((100, [0] * channels))
table = smaproto.build_table(channels, 100, steps, [("bench", 0, 4, 0)])

with tempfile.TemporaryDirectory() as tmp:
    mon = Path(tmp) / "mon.sock"
    port = qemu_board.free_port()
    cmd = qemu_board.qemu_command(elf, port, Path(tmp) / "flash.bin",
                                  qemu_board.BOARD_BY_CHANNELS[channels])
    cmd[cmd.index("-monitor") + 1] = f"unix:{mon},server=on,wait=off"
    log = open(Path(tmp) / "qemu.log", "w")
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log)
    try:
        for _ in range(500):
            if "waiting for connection" in (Path(tmp) / "qemu.log").read_text():
                break
            time.sleep(0.01)
        link = smaproto.Link(serial.serial_for_url(f"socket://127.0.0.1:{port}", timeout=0.02))
        link.connect()
        link.identify()
        link.upload(table)
        link.telemetry(smaproto.EDGES | smaproto.EVENTS)
        link.run("bench")
        link.collect(lambda evs: sum(e.kind == smaproto.EV_EDGE for e in evs) >= 44 * 25, 60)
        link.status()
        link.stop()
        link.identify()
        words = (top - bottom) // 4
        s = socket.socket(socket.AF_UNIX)
        s.connect(str(mon))
        s.sendall(f"xp /{words}xw 0x{bottom:x}\n".encode())
        out, deadline = b"", time.monotonic() + 10
        while time.monotonic() < deadline and out.count(b"\n") < words // 4 + 2:
            s.settimeout(0.5)
            try:
                out += s.recv(65536)
            except socket.timeout:
                pass
        s.close()
    finally:
        proc.kill()
        proc.wait()
values = []
for line in out.decode(errors="replace").splitlines():
    m = re.match(r"^\s*([0-9a-f]+):((?:\s+0x[0-9a-f]+)+)", line.replace("\r", ""))
    if m:
        values += [(int(m.group(1), 16) + 4 * i, int(v, 16)) for i, v in enumerate(m.group(2).split())]
values.sort()
if len(values) < words:
    print(f"monitor returned {len(values)} of {words} stack words")
    sys.exit(1)
untouched = 0
for _addr, v in values:
    if v != PAINT:
        break
    untouched += 4
used = (top - bottom) - untouched
print(f"mps2-an386 ({channels} channels): stack {top - bottom} B, high-water mark {used} B "
      f"after connect/identify/upload+validate/run/status/stop")
PYEOF
