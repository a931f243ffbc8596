#!/usr/bin/env python3
"""Time from `smadrive simulate` to the printed prediction, for the 10 s BF crawl (median of N).

    .venv/bin/python bench/simulate_latency.py [--runs 5] [--step 0.6s]

Runs the installed command as a user would (a new process each time: interpreter start,
compile of the pattern, the twin's run, JSON out) and prints the wall time until the JSON
line arrived, the twin's own wall_s, and the prediction.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument(
        "--step", default=None, help="step interval, default the source's (0.6 s)"
    )
    args = ap.parse_args()
    exe = ROOT / ".venv" / "bin" / "smadrive"
    cmd = [
        str(exe),
        "simulate",
        str(ROOT / "tools/patterns/circular.toml"),
        "--pattern",
        "BF",
    ]
    cmd += ["--duration", "10s", "--json"] + (
        ["--step", args.step] if args.step else []
    )
    walls, twin, res = [], [], {}
    for _ in range(args.runs):
        t0 = time.monotonic()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        walls.append(time.monotonic() - t0)
        res = json.loads(out)
        twin.append(res["wall_s"])
    print(
        f"smadrive simulate circular.toml --pattern BF --duration 10s (step {args.step or '0.6s'})"
    )
    print(
        f"time to the printed prediction: median {statistics.median(walls):.3f} s "
        f"(min {min(walls):.3f}, max {max(walls):.3f}, {args.runs} runs)"
    )
    print(f"of which the twin's run: median {statistics.median(twin):.3f} s")
    print(
        f"prediction: {res['distance_mm']:.1f} mm in {res['sim_s']:g} s, jump height "
        f"{res['jump_height_mm']:.1f} mm, valid {res['valid']}, warnings {len(res['warnings'])}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
