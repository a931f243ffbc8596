#!/usr/bin/env bash
# Flash and RAM of each Cortex-M image (arm-none-eabi-size) and the portable core's share of
# them, against the budget: core within 16 KiB flash and 4 KiB RAM for a 22-channel build.
# Usage: bench/firmware_size.sh [--no-build] [BUILD_DIR]   (default build/arm, preset "arm")
set -euo pipefail
cd "$(dirname "$0")/.."
build=1
if [ "${1:-}" = "--no-build" ]; then build=0; shift; fi
dir=${1:-build/arm}
if [ $build = 1 ]; then
  cmake --preset arm >/dev/null
  cmake --build --preset arm -j2 --target smadrive-mps2-an386 smadrive-stm32f4 >/dev/null
fi
images=()
for elf in "$dir"/firmware/ports/mps2-an386/smadrive-mps2-an386.elf \
           "$dir"/firmware/ports/stm32f4/smadrive-stm32f4.elf; do
  [ -f "$elf" ] && images+=("$elf")
done
[ ${#images[@]} -gt 0 ] || { echo "no images under $dir (build the arm preset)" >&2; exit 1; }

echo "== arm-none-eabi-size (berkeley: flash = text + data, RAM = data + bss incl. stack)"
arm-none-eabi-size "${images[@]}"
echo
python3 - "${images[@]}" <<'PY'
"""Per image: flash/RAM totals, and the core's share from the link map (input sections of
libsma_core_m4.a) plus the firmware context (sma_fw, a static of the port) that the core owns."""
import re
import subprocess
import sys
from pathlib import Path

FLASH_BUDGET, RAM_BUDGET = 16 * 1024, 4 * 1024


def sections(elf):
    out = subprocess.run(["arm-none-eabi-size", "-A", "-d", elf], capture_output=True, text=True,
                         check=True).stdout
    sec = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].startswith("."):
            sec[parts[0]] = int(parts[1])
    return sec


def core_share(mapfile):
    """Bytes of core input sections per output section, from the GNU ld map."""
    share = {}
    out = None
    for line in Path(mapfile).read_text().splitlines():
        m = re.match(r"^(\.[\w.]+)\s+0x[0-9a-f]+\s+0x[0-9a-f]+", line)
        if m:
            out = m.group(1)
            continue
        # input section: " .text.f  0xADDR 0xSIZE file", or the name alone on the line before
        m = re.match(r"^\s+(?:\.[\w.]+\s+)?0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)", line)
        if m and out is not None:
            size, src = int(m.group(2), 16), m.group(3)
            if "libsma_core_m4.a" in src:
                share[out] = share.get(out, 0) + size
    return share


def symbol_size(elf, name):
    out = subprocess.run(["arm-none-eabi-nm", "-S", elf], capture_output=True, text=True,
                         check=True).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3] == name:
            return int(parts[1], 16)
    return 0


ok = True
for elf in sys.argv[1:]:
    name = Path(elf).stem
    sec = sections(elf)
    flash = sum(v for k, v in sec.items() if k in (".boot", ".text", ".ARM.exidx", ".data"))
    ram = sum(v for k, v in sec.items() if k in (".data", ".bss", ".noinit", ".stack"))
    stack = sec.get(".stack", 0)
    core = core_share(Path(elf).with_suffix(".map"))  # written by the link (cortexm.cmake)
    core_flash = sum(v for k, v in core.items() if k in (".boot", ".text", ".ARM.exidx", ".data"))
    core_static = sum(v for k, v in core.items() if k in (".data", ".bss"))
    ctx = symbol_size(elf, "fw")
    core_ram = core_static + ctx
    print(f"{name}:")
    print(f"  image  flash {flash:6d} B   RAM {ram:6d} B (of which stack {stack} B)")
    print(f"  core   flash {core_flash:6d} B   RAM {core_ram:6d} B "
          f"(core statics {core_static} B + sma_fw context {ctx} B)")
    fb = "within" if core_flash <= FLASH_BUDGET else "OVER"
    rb = "within" if core_ram <= RAM_BUDGET else "OVER"
    print(f"  budget core flash {core_flash}/{FLASH_BUDGET} B {fb}, "
          f"core RAM {core_ram}/{RAM_BUDGET} B {rb}")
    ok = ok and fb == "within" and rb == "within"
print("budget:", "met" if ok else "NOT met")
PY
