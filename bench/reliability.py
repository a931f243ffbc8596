#!/usr/bin/env python3
"""Every reliability figure of issue 7, from out/reliability/*.json; says which are missing
and the command that produces each.

    .venv/bin/python bench/reliability.py          # print
    .venv/bin/python bench/reliability.py --json   # the same as one JSON object

Sources (each written by the command named in MISSING below): fuzz.json (bench/fuzz.sh),
soak-posix.json and soak-qemu.json (bench/soak.py), properties.json (the hil property
tests), power_cut.json (bench/power_cut.py), noisy_link.json (bench/noisy_link.py),
store_cuts.json (the cmocka store test, firmware/tests/test_store.c, when
SMA_STORE_CUTS_OUT names the file).
Nothing here computes a figure: it reads what those runs computed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DIR = ROOT / "out" / "reliability"

COMMANDS = {
    "fuzz.json": "bench/fuzz.sh 600",
    "soak-posix.json": "nice -n 10 .venv/bin/python bench/soak.py --board posix --hours 24",
    "soak-qemu.json": "nice -n 10 .venv/bin/python bench/soak.py --board qemu --channels 9 "
    "--hours 0.1",
    "soak-qemu-22.json": "nice -n 10 .venv/bin/python bench/soak.py --board qemu --channels 22 "
    "--hours 0.05 --out out/reliability/soak-qemu-22.json",
    "properties.json": ".venv/bin/pytest hil/test_properties.py --board posix -s "
    "(longer: SMADRIVE_PROPERTY_EXAMPLES=500)",
    "power_cut.json": ".venv/bin/python bench/power_cut.py [--board qemu]",
    "noisy_link.json": ".venv/bin/python bench/noisy_link.py",
    "store_cuts.json": "SMA_STORE_CUTS_OUT=out/reliability/store_cuts.json "
    "build/host/firmware/tests/test_store",
}


def load(name: str) -> dict | None:
    """A run's figures; a soak still running (or stopped early) has only its figures after
    the last whole epoch, NAME.partial.json, shown as partial."""
    for path in (DIR / name, DIR / name.replace(".json", ".partial.json")):
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            continue
    return None


def fuzz_lines(d: dict) -> list[str]:
    out = []
    for t in d.get("targets", []):
        out.append(f"  {t['name']:<10} {t['execs']:>12,} execs  {t['crashes']} crashes  "
                   f"{t['seconds']:>8.0f} s  corpus {t['corpus']}")  # fmt: skip
    crashes = sum(t["crashes"] for t in d.get("targets", []))
    out.append(f"  crashes in all: {crashes}")
    return out


def soak_lines(d: dict) -> list[str]:
    status = "PASS" if d.get("ok") else f"FAIL: {d.get('error')}"
    if d.get("partial"):
        status = f"PARTIAL (figures after the last whole epoch; target {d['hours_target']:g} h)"
    lives = d.get("processes", [])
    longest = max(lives, key=lambda x: x["ticks"]) if lives else None
    out = [f"  {status}"]
    out.append(f"  board time {d['simulated_hours']:.2f} h in {d['wall_s'] / 60:.1f} min wall "
               f"(seed {d['seed']}, {d['boots']} boots)")  # fmt: skip
    out.append(f"  runs {d['runs']} ({d['replacements']} replaced mid-run), "
               f"{len(d['patterns_played'])} patterns")  # fmt: skip
    refused = ", ".join(f"{k} {v}" for k, v in sorted(d["uploads_refused"].items()))
    out.append(
        f"  uploads ok {d['uploads_ok']}, refused {d['uploads_refused_total']}: {refused}"
    )
    faults = ", ".join(f"{k} {v}/{d['faults_recovered'].get(k, 0)}"
                       for k, v in sorted(d["faults_injected"].items()))  # fmt: skip
    out.append(f"  faults injected/recovered: {faults}")
    out.append(f"  telemetry {d['telemetry_frames']} frames, {d['telemetry_events']} events, "
               f"{d['telemetry_gaps_clean']} gaps on the clean line, "
               f"{d['telemetry_lost_events']} lost")  # fmt: skip
    out.append(f"  edges checked {d['edges_checked']} over {d['periods_checked']} periods "
               f"(pins compared {d['pin_edges_compared']}), guard holds {d['holds_seen']}")  # fmt: skip
    out.append(
        f"  violations {d['violations']}, reference mismatches {d['reference_mismatches']}"
    )
    out.append(f"  commands {d['commands']}, slowest {d['max_command_s']:.3f} s (clean line), "
               f"{d['max_command_noisy_s']:.3f} s (noisy)")  # fmt: skip
    out.append(f"  noisy line {d['noisy_bytes']} bytes, {d['noisy_damaged']} damaged, "
               f"{d['noisy_uploads_ok']} uploads ok, {d['noisy_corrupt_accepted']} corrupt "
               f"accepted, host gave up {d.get('noisy_gave_up', 0)}")  # fmt: skip
    if d.get("board") == "qemu" and "end_ticks_max" in d:
        out.append(f"  table changes placed from their END windows {d['rtt_pinned_splits']} "
                   f"(longest END {d['end_ticks_max']} ticks), tried over several grid ticks "
                   f"{d['tried_splits']} (at most {d['placements_max']} coil states), "
                   f"approximate {d['approx_table_splits']}, grid moves {d['grid_moves']}")  # fmt: skip
    if longest:
        out.append(f"  leak: {len(lives)} process lives, longest {longest['ticks'] / 36e6:.2f} h:"
                   f" RSS {longest['rss_first_kb']} -> {longest['rss_max_kb']} kB max, fds "
                   f"{longest['fds_first']} -> {longest['fds_max']}")  # fmt: skip
    if d.get("channels"):
        out.append(f"  boards: {d['channels']} channels")
    if d.get("skipped_tables"):
        out.append(f"  left out: {', '.join(d['skipped_tables'])}")
    return out


def properties_lines(d: dict) -> list[str]:
    out = []
    for name, r in sorted(d.items()):
        if name.startswith("random_tables_and_commands"):
            out.append(f"  {name}: {r['tables']} random tables x {r['command sequences']} "
                       f"command sequences ({r['commands']} commands: "
                       + ", ".join(f"{k} {r.get(k, 0)}" for k in
                                   ("run", "stop", "restart", "estop", "gap", "reset", "upload"))
                       + f"), {r['edges checked']} edges checked, {r.get('uploads refused', 0)} "
                       f"tables refused before running")  # fmt: skip
        else:
            out.append(f"  {name}: {r['tables']} random tables: {r['accepted']} accepted, "
                       f"{r['refused']} refused, each as the tools' validator says")  # fmt: skip
    return out


def power_cut_lines(d: dict) -> list[str]:
    out = []
    for board, r in sorted(d.items()):
        for k, v in r["kinds"].items():
            out.append(f"  {board}: {k}: {v['tried']} tried, {v['survived']} survived")
        st = r.get("store_test")
        if st is not None:
            out.append(f"  {board}: store test (cmocka, a cut at every byte operation): "
                       f"{'passed' if st['passed'] else 'FAILED'}")  # fmt: skip
    return out


def store_cut_lines(d: dict) -> list[str]:
    out = []
    for r in d["runs"]:
        out.append(f"  {r['what']}: {r['tried']} cut points tried (every one of "
                   f"{r['byte_operations']} byte operations, and after the last), "
                   f"{r['survived']} survived")  # fmt: skip
    out.append(f"  in all: {d['tried']} tried, {d['survived']} survived, "
               f"{'PASS' if d['failed_tests'] == 0 else str(d['failed_tests']) + ' tests FAILED'}")  # fmt: skip
    return out


def noisy_lines(d: dict) -> list[str]:
    out = [
        "  byte error rate  uploads completed  corrupt tables refused/accepted/gave up"
    ]
    for r in d["rates"]:
        out.append(f"  {r['measured_error_rate']:>15.4f}  {r['uploads_completed']:>3}/"
                   f"{r['uploads_tried']:<3} ({r['gave_up']} gave up)   "
                   f"{r['corrupt_refused']}/{r['corrupt_accepted']}/{r['corrupt_gave_up']}")  # fmt: skip
    out.append(f"  corrupt tables accepted: {d['corrupt_accepted']} (target 0)")
    return out


SECTIONS = [
    ("Fuzzing", "fuzz.json", fuzz_lines),
    ("Soak, posix (virtual time)", "soak-posix.json", soak_lines),
    ("Soak, QEMU (mps2-an386, -icount)", "soak-qemu.json", soak_lines),
    ("Soak, QEMU, 22 channels", "soak-qemu-22.json", soak_lines),
    ("Property tests", "properties.json", properties_lines),
    ("Power cuts", "power_cut.json", power_cut_lines),
    ("Power cuts, the store (cmocka)", "store_cuts.json", store_cut_lines),
    ("Noisy line", "noisy_link.json", noisy_lines),
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object instead")
    args = ap.parse_args()
    missing = []
    everything = {}
    for title, name, _fmt in SECTIONS:
        d = load(name)
        everything[name] = d
        if d is None:
            missing.append(name)
    if args.json:
        print(json.dumps({"figures": everything, "missing": {m: COMMANDS[m] for m in missing}},
                         indent=1))  # fmt: skip
        return 0 if not missing else 1
    for title, name, fmt in SECTIONS:
        d = everything[name]
        print(f"{title} ({DIR.relative_to(ROOT) / name})")
        if d is None:
            print(f"  missing: run {COMMANDS[name]}")
        else:
            try:
                for line in fmt(d):
                    print(line)
            except (KeyError, TypeError) as e:
                print(f"  unreadable ({e!r}): run {COMMANDS[name]} again")
                missing.append(name)
        print()
    if missing:
        print("missing: " + "; ".join(f"{m} ({COMMANDS[m]})" for m in missing))
    return 0 if not missing else 1


if __name__ == "__main__":
    sys.exit(main())
