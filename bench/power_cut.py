#!/usr/bin/env python3
"""Power cuts during uploads: runs the power-cut tests and records how many cuts were tried
and survived (out/reliability/power_cut.json, printed by bench/reliability.py).

    .venv/bin/python bench/power_cut.py                 # posix (default), seed 1
    .venv/bin/python bench/power_cut.py --board qemu --seed 3

What runs: hil/test_power_cut.py (a reset at seeded random host bytes of an upload; on
posix also random and every flash byte operation) and hil/test_posix_power_cut.py (fixed
phases, SIGKILL after a block) on the board, through pytest; and the cmocka store test
(firmware/tests/test_store.c: a cut at every byte operation of an upload in RAM) from the
host build if it is there. Counts are parsed from what the tests print; a test that failed
counts its cuts as tried, not survived.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "out" / "reliability" / "power_cut.json"

# what each test prints (hil/test_power_cut.py, test_posix_power_cut.py)
PATTERNS = {
    "host_bytes": re.compile(
        r"reset after upload byte \[([^\]]*)\] of (\d+): old table each time"
    ),
    "flash_random": re.compile(
        r"flash cuts at \[([^\]]*)\] of (\d+) operations: (\d+) survived"
    ),
    "flash_every": re.compile(r"flash cuts: (\d+) tried, (\d+) survived"),
}


def run_pytest(board: str, seed: int, sma_posix: str | None) -> tuple[dict, str, int]:
    cmd = [str(ROOT / ".venv" / "bin" / "python"), "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider",
           "hil/test_power_cut.py", "hil/test_posix_power_cut.py", "--board", board, "--seed", str(seed)]  # fmt: skip
    if sma_posix:
        cmd += ["--sma-posix", sma_posix]
    r = subprocess.run(cmd, check=False, cwd=ROOT, capture_output=True, text=True)
    out = r.stdout + r.stderr
    kinds: dict[str, dict] = {}
    m = PATTERNS["host_bytes"].search(out)
    if m:
        n = len([x for x in m.group(1).split(",") if x.strip()])
        kinds["reset at random host bytes of an upload"] = {"tried": n, "survived": n}
    m = PATTERNS["flash_random"].search(out)
    if m:
        n = len([x for x in m.group(1).split(",") if x.strip()])
        kinds["cut at random flash operations"] = {
            "tried": n,
            "survived": int(m.group(3)),
        }
    m = PATTERNS["flash_every"].search(out)
    if m:
        kinds["cut at every flash write of an upload"] = {
            "tried": int(m.group(1)),
            "survived": int(m.group(2)),
        }
    # test_posix_power_cut: 5 fixed phases and a SIGKILL, one cut each (posix only)
    if board == "posix":
        failed = re.findall(r"FAILED hil/test_posix_power_cut.py::(\S+)", out)
        kinds["cut at fixed phases and SIGKILL (posix)"] = {
            "tried": 6,
            "survived": 6 - len(failed),
        }
    return kinds, out, r.returncode


def run_store_test() -> dict | None:
    exe = ROOT / "build" / "host" / "firmware" / "tests" / "test_store"
    if not exe.exists():
        return None
    r = subprocess.run([str(exe)], check=False, capture_output=True, text=True)
    ok = r.returncode == 0
    return {
        "what": "cmocka store test: a cut at every byte operation of an upload, one and two "
        "tables stored (firmware/tests/test_store.c; it does not print its count)",
        "passed": ok,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", default="posix", help="posix (default) or qemu")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sma-posix", default=None, help="another sma_posix binary")
    args = ap.parse_args()
    t0 = time.monotonic()
    kinds, out, rc = run_pytest(args.board, args.seed, args.sma_posix)
    if not kinds:
        print(out[-3000:])
        print(f"no power-cut counts in the test output (pytest exit {rc})")
        return 1
    d = {
        "board": args.board,
        "seed": args.seed,
        "pytest_exit": rc,
        "kinds": kinds,
        "tried": sum(k["tried"] for k in kinds.values()),
        "survived": sum(k["survived"] for k in kinds.values()),
        "store_test": run_store_test(),
        "wall_s": round(time.monotonic() - t0, 1),
    }
    try:
        allruns = json.loads(OUT.read_text())
    except (OSError, ValueError):
        allruns = {}
    allruns[args.board] = d
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(allruns, indent=1) + "\n")
    for name, k in kinds.items():
        print(f"{args.board}: {name}: {k['tried']} tried, {k['survived']} survived")
    st = d["store_test"]
    if st is not None:
        print(
            f"store test (cmocka, every byte): {'passed' if st['passed'] else 'FAILED'}"
        )
    print(f"total {d['tried']} tried, {d['survived']} survived ({d['wall_s']} s); "
          f"written to {OUT}")  # fmt: skip
    return 0 if rc == 0 and d["tried"] == d["survived"] else 1


if __name__ == "__main__":
    sys.exit(main())
