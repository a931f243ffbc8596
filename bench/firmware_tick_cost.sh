#!/usr/bin/env bash
# Firmware figures: callgrind instructions per scheduling tick (22 channels active, posix port,
# virtual time) and flash/RAM of the core for a Cortex-M4 22-channel build. Prints figures only.
# usage: bench/firmware_tick_cost.sh [TICKS]   (needs a host build: cmake --build --preset host)
set -euo pipefail
cd "$(dirname "$0")/.."
TICKS=${1:-20000}
EXE=build/host/firmware/ports/posix/sma_posix
PY=.venv/bin/python; [ -x "$PY" ] || PY=python3
[ -x "$EXE" ] || { echo "bench: $EXE missing: cmake --preset host && cmake --build --preset host" >&2; exit 1; }
command -v valgrind >/dev/null || { echo "bench: valgrind missing (scripts/setup)" >&2; exit 1; }
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

# A 22-channel table: all 22 channels on with distinct duties (44 edges per period) for 10
# periods, then one period all off (a channel on forever never validates: E_NOT_STEADY);
# PWM period 100 ticks (10 ms), repeat forever; limits out of reach so nothing is held.
"$PY" - "$work/t22.bin" <<'PYEOF'
import sys
sys.path.insert(0, "hil")
import smaproto
steps = [(1000, [100 + 37 * c for c in range(22)]), (100, [0] * 22)]
open(sys.argv[1], "wb").write(smaproto.build_table(22, 100, steps))
PYEOF

run() { # $1 = ticks
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.$1" --toggle-collect=sma_fw_tick \
    "$EXE" --flash "$work/flash.$1" --channels 22 --virtual-time --install "$work/t22.bin" \
    --run 0 --exit-after-ticks "$1" >/dev/null 2>"$work/vg.$1"
  grep -q "installed" "$work/vg.$1" || { cat "$work/vg.$1" >&2; exit 1; }
  callgrind_annotate "$work/cg.$1" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",","",$1); print $1}'
}
ir=$(run "$TICKS")
periods=$((TICKS / 100))
incl() { callgrind_annotate --inclusive=yes "$work/cg.$TICKS" 2>/dev/null |
  awk -v f="$1" '!done && $0 ~ ":"f" " {gsub(",","",$1); print $1; done = 1}'; }
guard=$(incl sma_guard_period); player=$(incl sma_player_next_period)
echo "tick cost (callgrind, posix port, 22 channels active, P=100 ticks, $TICKS ticks):"
echo "  instructions/tick: $((ir / TICKS))  (sma_fw_tick inclusive: player, guard, pins, edge telemetry)"
echo "  instructions/period: $((ir / periods))  (all 100 ticks of one PWM period)"
echo "  at a boundary: guard $((guard / periods)) + player $((player / periods)) instructions"

# Core size for the M4 (what every port links): text = flash; data+bss = static RAM.
if command -v arm-none-eabi-gcc >/dev/null; then
  flags=(-mcpu=cortex-m4 -mthumb -mfloat-abi=soft -Os -ffunction-sections -fdata-sections
         -std=c99 -Ifirmware/core/include -Ifirmware/hal -fstack-usage)
  for f in firmware/core/*.c; do
    arm-none-eabi-gcc "${flags[@]}" -c "$f" -o "$work/$(basename "$f" .c).o"
    mv "$(basename "$f" .c).su" "$work/" 2>/dev/null || true
  done
  [ -f "$work/firmware.su" ] || mv "$work"/*.su "$work/" 2>/dev/null || true
  echo "core for Cortex-M4 (-Os), 22 channels (SMA_MAX_CHANNELS):"
  arm-none-eabi-size -t "$work"/*.o | awk 'END {printf "  flash (text+data): %d bytes (budget 16384)\n  static RAM (data+bss): %d bytes\n", $1 + $2, $2 + $3}'
  printf '#include "sma/firmware.h"\nunsigned sma_fw_size = sizeof(sma_fw);\n' >"$work/sz.c"
  arm-none-eabi-gcc "${flags[@]}" -S "$work/sz.c" -o "$work/sz.s"
  ctx=$(awk '/sma_fw_size:/ {getline; print $2}' "$work/sz.s")
  # Deepest call chains, summed from -fstack-usage (functions inlined away count 0).
  chain() { local t=0 f v; for f in "$@"; do
      v=$(awk -F'\t' -v f="$f" '{n=$1; sub(/.*:/, "", n)} n == f {print $2}' "$work"/*.su | head -1)
      t=$((t + ${v:-0})); done; echo $t; }
  main=$(chain sma_fw_poll sma_cmd_handle execute sma_store_end sma_table_validate run_check \
    sma_limits_step sma_limits_check)
  tick=$(chain sma_fw_tick sma_guard_period sma_limits_step sma_limits_check)
  echo "  firmware context sizeof(sma_fw): $ctx bytes (all core state; budget 4096)"
  echo "  deepest main-loop stack (UPLOAD_END validation): $main bytes; tick interrupt chain: $tick bytes"
  echo "  context + deepest stack: $((ctx + main)) bytes"
fi
