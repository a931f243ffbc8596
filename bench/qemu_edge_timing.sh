#!/usr/bin/env bash
# Edge timing error of the mps2-an386 image in QEMU (-icount, virtual time) against the table:
# boots the image, uploads a 22-channel (or --channels 9) table, runs it and compares every
# telemetry edge with the schedule. Prints edges compared and the largest error in ticks.
# usage: bench/qemu_edge_timing.sh [CHANNELS] [PERIODS]   (needs the arm build)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python; [ -x "$PY" ] || PY=python3
exec "$PY" - "${1:-22}" "${2:-40}" <<'PYEOF'
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, "hil")
import serial  # pyserial
import qemu_board
import smaproto

channels, periods = int(sys.argv[1]), int(sys.argv[2])
# Every channel on with its own duty in each step (all edges inside the period differ), 3 steps
# of 10 periods, then one period all off (a coil on in every period never validates:
# E_NOT_STEADY); the pattern repeats until the run covers `periods` periods.
steps = []
for k in range(3):
    duty = [50 + ((c * 41 + k * 97) % 900) for c in range(channels)]
    steps.append((100 * 10, duty))
steps.append((100, [0] * channels))
table = smaproto.build_table(channels, 100, steps, [("bench", 0, 4, 0)])
with tempfile.TemporaryDirectory() as tmp:
    proc, url = qemu_board.boot_qemu(
        flash=Path(tmp) / "flash.bin", board=qemu_board.BOARD_BY_CHANNELS[channels]
    )
    try:
        link = smaproto.Link(serial.serial_for_url(url, baudrate=115200, timeout=0.02))
        link.connect()
        link.upload(table)
        link.telemetry(smaproto.EDGES | smaproto.EVENTS)
        link.run("bench")
        per_period = 2 * channels
        link.collect(
            lambda evs: sum(e.kind == smaproto.EV_EDGE for e in evs) >= per_period * (periods + 2),
            timeout=120,
        )
        link.stop()
    finally:
        qemu_board.stop_qemu(proc)
events = link.events
start = next(e for e in events if e.kind == smaproto.EV_RUN and e.a == 1)
got = [(e.tick, e.channel, e.a) for e in events if e.kind == smaproto.EV_EDGE]
want = smaproto.expected_edges(table, 0, start.tick, periods)
got = [g for g in got if g[0] < start.tick + periods * 100]
want = [w for w in want if w[0] < start.tick + periods * 100]
lost = sum(e.kind == smaproto.EV_LOST for e in events)
if len(got) != len(want) or lost:
    print(f"edges: got {len(got)}, table says {len(want)}, telemetry lost events {lost}")
    sys.exit(1)
err = max((abs(g[0] - w[0]) for g, w in zip(got, want)), default=0)
mismatch = sum(g != w for g, w in zip(got, want))
print(f"qemu mps2-an386, {channels} channels, {periods} PWM periods, -icount shift=4")
print(f"edges compared: {len(got)}   mismatched: {mismatch}   max timing error: {err} ticks")
sys.exit(0 if mismatch == 0 else 1)
PYEOF
