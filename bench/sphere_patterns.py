"""Prints docs/sphere-patterns.md's twin table: every shipped sphere pattern on its scenes,
each row one `smadrive simulate tools/patterns/sphere.toml ... --json` run (the user's path).

Usage: SMATWIN=build/host/sim/smatwin .venv/bin/python bench/sphere_patterns.py [--only P]
Takes about 2 minutes of one core (the 80 s crawls on 6 and 10 degrees are the longest rows)."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from twin_common import ROOT, SCENES, SMADRIVE, SMATWIN, need_build

SOURCE = ROOT / "tools" / "patterns" / "sphere.toml"
YAW = 'robot.start_yaw = "-150 deg"'


def slope(deg: int) -> list[str]:
    return ['terrain.kind = "slope"', f'terrain.slope = "{deg} deg"']


# (pattern, scene, sim seconds, --set lines): the rows of docs/sphere-patterns.md section 4.
ROWS: list[tuple[str, str, int, list[str]]] = [
    ("S111_to_S-1-11", "sphere-transition.toml", 24, [YAW]),
    ("S111_to_S-1-11", "sphere-transition.toml", 24, [YAW, *slope(6)]),
    ("S111_to_S-1-11", "sphere-transition.toml", 24, [YAW, *slope(10)]),
    ("crawl_x", "sphere-crawl.toml", 40, []),
    ("crawl_x", "sphere-crawl.toml", 80, slope(6)),
    ("crawl_x", "sphere-crawl.toml", 80, slope(10)),
    ("climb_x", "sphere-crawl.toml", 96, []),
    ("climb_x", "sphere-slope-6.toml", 96, []),
    ("climb_x", "sphere-slope-10.toml", 96, []),
    ("climb_x", "sphere-slope-10.toml", 48, []),
    ("jump_a", "sphere-jump-a.toml", 30, []),
    ("jump_b", "sphere-jump-b.toml", 30, []),
]


def simulate(pattern: str, scene: str, seconds: int, sets: list[str]) -> dict:
    cmd = [str(SMADRIVE), "simulate", str(SOURCE), "--pattern", pattern]
    cmd += ["--scene", str(SCENES / scene), "--duration", f"{seconds}s", "--json"]
    for s in sets:
        cmd += ["--set", s]
    env = dict(os.environ, SMATWIN=str(SMATWIN))
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    # Exit 11: the twin's run is not valid; its JSON still says why (warnings).
    if proc.returncode not in (0, 11):
        raise RuntimeError(f"{' '.join(cmd)}: {(proc.stderr or proc.stdout).strip()}")
    r = json.loads(proc.stdout)
    r["bench_wall_s"] = wall
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="only the rows of this pattern")
    args = ap.parse_args()
    need_build()
    rows = [r for r in ROWS if args.only in (None, r[0])]
    if not rows:
        sys.exit(
            f"--only {args.only}: no such pattern (one of {sorted({r[0] for r in ROWS})})"
        )
    print(
        "| pattern | scene, set | sim s | octant start → end | 3 points at end | "
        "distance_mm (+x) | climb_mm | rise_mm | jump_height_mm | CPU s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for pattern, scene, seconds, sets in rows:
        r = simulate(pattern, scene, seconds, sets)
        where = "; ".join([scene, *sets]).replace('"', "")
        if not r["valid"]:
            why = next(
                (w for w in r["warnings"] if "blow" in w or "NaN" in w), "invalid"
            )
            print(f"| `{pattern}` | {where} | {seconds} | — | — | {why} | | | | |")
            continue
        print(
            f"| `{pattern}` | {where} | {seconds} | {r['octant_start']} → {r['octant_end']} | "
            f"{r['three_point_end']} | {r['distance_mm']:.1f} | {r['climb_mm']:.1f} | "
            f"{r['rise_mm']:.1f} | {r['jump_height_mm']:.1f} | {r['cpu_s']:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
