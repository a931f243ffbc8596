#!/usr/bin/env python3
"""Long campaign of the compiler's source-parser property: tests/python/test_source_fuzz.py's
mutated sources and its oracle (compiles to a table the decoder accepts, or SourceError naming
the file), run through hypothesis's fuzz_one_input on random buffers instead of its test engine
(whose per-example bookkeeping grows without bound over millions of examples).

Usage: bench/fuzz_source.py [--examples N] [--seconds S] [--seed K] | --replay FILE
Prints a progress line a minute and ends with `source fuzz: N examples (C compiled, R refused)`
(bench/fuzz.sh reads it). A failing example stops the run: its buffer is kept in
out/fuzz/artifacts/source/ and `--replay FILE` runs it again with the traceback."""

from __future__ import annotations

import argparse
import hashlib
import os
import random
import signal
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "python"))

import test_source_fuzz as fuzz
from hypothesis import HealthCheck, given, settings
from smadrive_testing import GOOD, SHIPPED

ARTIFACTS = ROOT / "out" / "fuzz" / "artifacts" / "source"
BUFFER = 2048  # bytes per example: the strategy's draws use a few hundred at most
# The campaign's sources: the small test source four times in six, the two circular robots'
# once each. The sphere's source (13.7 KB) stays in the pytest property only: it parses in
# 9 ms, 16 times the test source's 0.55 ms, and would take most of the campaign's time.
TEXTS = [GOOD] * 4 + [p.read_text() for p in SHIPPED if p.name.startswith("circular")]


@settings(database=None, deadline=None, suppress_health_check=list(HealthCheck))
@given(fuzz.mutated_source(TEXTS))
def campaign_case(text):
    fuzz.outcome(text)


def run(examples: int, seconds: float, seed: int) -> int:
    rng = random.Random(seed)
    one = campaign_case.hypothesis.fuzz_one_input
    t0 = time.monotonic()
    limit = f", at most {seconds:g} s" if seconds else ""
    print(f"source fuzz campaign: seed {seed}, up to {examples} examples{limit}")
    # SIGINT or SIGTERM ends the run with its report (bench/fuzz.sh starts it in the
    # background, where SIGINT is ignored unless set again; docs/fuzzing.md: stop with SIGINT).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        return _loop(rng, one, examples, seconds, t0)
    except KeyboardInterrupt:
        c = fuzz.counts
        # The interrupted example did not finish: count only those with an outcome.
        c["examples"] = c["compiled"] + c["refused"]
        print("source fuzz: stopped by a signal")
        report()
        return 0


def _loop(rng: random.Random, one, examples: int, seconds: float, t0: float) -> int:
    last = t0
    while fuzz.counts["examples"] < examples:
        now = time.monotonic()
        if seconds and now - t0 >= seconds:
            break
        if now - last >= 60:
            last = now
            n = fuzz.counts["examples"]
            print(
                f"  {n} examples in {now - t0:.0f} s ({n / (now - t0):.0f}/s)",
                flush=True,
            )
        buf = rng.randbytes(BUFFER)
        try:
            one(buf)
        except Exception:  # noqa: BLE001 (the oracle: any exception but SourceError fails)
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            path = ARTIFACTS / f"crash-{hashlib.sha1(buf).hexdigest()}.bin"
            path.write_bytes(buf)
            traceback.print_exc()
            print(
                f"source fuzz: FAILED on an example; buffer kept in {path} (--replay it)"
            )
            report()
            return 1
    report()
    return 0


def report() -> None:
    c = fuzz.counts
    print(
        f"source fuzz: {c['examples']} examples ({c['compiled']} compiled, {c['refused']} refused)"
    )


def replay(path: Path) -> int:
    try:
        campaign_case.hypothesis.fuzz_one_input(path.read_bytes())
    except Exception:  # noqa: BLE001 (shows whatever the example raises)
        traceback.print_exc()
        return 1
    print(
        f"{path}: passes (compiled {fuzz.counts['compiled']}, refused {fuzz.counts['refused']})"
    )
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--examples", type=int, default=1_000_000, help="stop after N examples"
    )
    ap.add_argument(
        "--seconds", type=float, default=0, help="stop after S seconds (0: no limit)"
    )
    ap.add_argument(
        "--seed", type=int, default=None, help="random seed (default: from the OS)"
    )
    ap.add_argument("--replay", type=Path, help="run one kept buffer again")
    a = ap.parse_args()
    if a.replay:
        return replay(a.replay)
    seed = a.seed if a.seed is not None else int.from_bytes(os.urandom(4), "little")
    return run(a.examples, a.seconds, seed)


if __name__ == "__main__":
    sys.exit(main())
