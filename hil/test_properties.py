"""Property tests against the board (issue 7 item 2), hypothesis-driven, seeded:

- random valid tables under random command sequences (run, replace, stop, stop-and-run,
  e-stop and clear, heartbeat gaps, resets, uploads of another valid table or of one with
  tight limits) never give an edge trace that breaks a coil limit, and the trace is the
  guarded reference schedule edge for edge, stretch by stretch between table changes; an
  upload is refused while running, and a table the tools' validator refuses is refused by
  the board with the same code and location before anything of it runs;
- a random table is accepted by the board exactly when the tools' validator accepts it,
  refused with the same code and location otherwise, and a refused table never runs.

Examples per test: board data `property_examples` (a fresh board per example), or
SMADRIVE_PROPERTY_EXAMPLES=N for a longer run. The counts tried go to
out/reliability/properties.json (bench/reliability.py prints them).
"""

from __future__ import annotations

import json
import os
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import support as su
import table_changes as tc
from hypothesis import HealthCheck, assume, given, seed, settings
from hypothesis import strategies as st
from smadrive import protocol as pr
from smadrive import table as tt
from smadrive.errors import BoardFaultError
from smadrive.limits import run_check_table

P = 100
ROOT = Path(__file__).resolve().parent.parent
SETTINGS = {
    "deadline": None,
    "database": None,
    "suppress_health_check": [
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.filter_too_much,
    ],
}


def python_verdict(data: bytes) -> tt.TableError | None:
    try:
        run_check_table(tt.validate(data))
    except tt.TableError as e:
        return e
    return None


@st.composite
def tables(draw, n: int, tight: bool = False) -> bytes:
    """A table of 1-4 steps and 1-2 patterns; `tight`: limits a random table often breaks."""
    duty = st.sampled_from(
        [0, 0, 0, 10, 150, 400, 700, 1000] + ([3, 1000] if tight else [])
    )
    steps = draw(
        st.lists(
            st.tuples(st.integers(1, 3), st.lists(duty, min_size=n, max_size=n)),
            min_size=1,
            max_size=4,
        )
    )
    rows = [(k * P, d) for k, d in steps] + [(draw(st.integers(1, 8)) * P, [0] * n)]

    def pick(loose, strict):
        return draw(st.sampled_from(strict if tight else loose))

    coil = pr.CoilType(
        max_duty=pick([1000], [1000, 500]),
        cool_base=pick([0, 300, 600], [0, 100, 300]),
        cooldown_pm=pick([0, 500], [0, 500, 1500]),
        max_on=pick([4_000_000_000, 2000], [4_000_000_000, 800, 250]),
        burst=pick([4_000_000, 1000], [4_000_000, 400, 150]),
        sustain=pick([1000, 700], [1000, 500, 250]),
        cool_q16=6554,
        gain=pick([0, 2000, 3500], [0, 2000, 6000]),
        limit=40_000,
        resume=20_000,
    )
    k = len(rows)
    first = draw(st.integers(0, k - 1))
    pats = [("p0", 0, k, draw(st.integers(0, 2))), ("p1", first, k - first, 0)]
    max_on = draw(st.integers(1, n)) if tight else draw(st.integers(max(1, n - 2), n))
    return su.build_table(n, P, rows, pats, coil=coil, max_on=max_on)


ops = st.lists(
    st.one_of(
        st.tuples(st.just("run"), st.integers(0, 1)),
        st.tuples(st.just("run"), st.integers(0, 1)),
        st.tuples(st.just("wait"), st.integers(0, 20)),
        st.just(("stop", 0)),
        st.tuples(st.just("restart"), st.integers(0, 1)),
        st.just(("estop", 0)),
        st.just(("gap", 0)),
        st.just(("reset", 0)),
        st.tuples(st.just("upload"), st.integers(0, 1)),
    ),
    min_size=1,
    max_size=6,
)
# Every script starts with a run: the simplest examples hypothesis tries first still play.
scripts = st.tuples(st.tuples(st.just("run"), st.integers(0, 1)), ops).map(
    lambda x: [x[0], *x[1]]
)

# Examples per property test: the board data's, or SMADRIVE_PROPERTY_EXAMPLES for a longer
# run (e.g. 500: about ten minutes on posix).
LONG = int(os.environ.get("SMADRIVE_PROPERTY_EXAMPLES", "0"))
RECORD = ROOT / "out" / "reliability" / "properties.json"


def examples(target, factor: int = 1) -> int:
    return LONG or factor * target.data.property_examples


def record(name: str, target, stats: dict) -> None:
    """Add this run's counts to out/reliability/properties.json (bench/reliability.py)."""
    RECORD.parent.mkdir(parents=True, exist_ok=True)
    try:
        d = json.loads(RECORD.read_text())
    except (OSError, ValueError):
        d = {}
    d[f"{name}[{target.data.name}-{target.channels}]"] = {
        **stats,
        "board": target.data.name,
        "channels": target.channels,
        "max_examples": examples(target, 4 if "accepted" in name else 1),
        "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    RECORD.write_text(json.dumps(d, indent=1, sort_keys=True) + "\n")


@dataclass
class Boot:
    """What one boot of the board did: the table active at its start, its telemetry, and
    every UPLOAD_END it handled (table_changes.Change: STATUS ticks before and after, the
    table active after, QEMU's END window): the board restarts its PWM grid there, accepted
    or refused."""

    table: bytes
    events: list = field(default_factory=list)
    changes: list = field(default_factory=list)


def play(
    target, table: bytes, script, others: tuple[bytes, bytes], stats: Counter
) -> list:
    """Run `script` on the board; returns the Boots (a reset starts one). `others`: the
    tables an upload op sends (a valid one, one with tight limits that may break one)."""
    boots = [Boot(table)]
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    watch = end_watch(target, link)
    active = table
    for op, arg in script:
        stats[op] += 1
        if op == "run":
            try:
                link.run(arg)
            except BoardFaultError:
                link.clear_fault()
                link.run(arg)
            link.poll(0.005)  # let it play a little
        elif op == "wait":
            link.poll(arg / 1000)
        elif op == "stop":
            link.stop()
        elif (
            op == "restart"
        ):  # stop and run again at once: coils that were on must cool
            link.stop()
            link.run(arg)
            link.poll(0.005)
        elif op == "estop":
            link.estop()
            link.poll(0.005)
            link.clear_fault()
        elif op == "gap":  # a dead-man of 20 ms, then silence until it bites
            faults = len(su.kind(link.events, pr.EV_FAULT))
            link.heartbeat(20)
            if link.status()["state"] == "running":
                link.collect(
                    lambda evs, f=faults: len(su.kind(evs, pr.EV_FAULT)) > f, timeout=5
                )
            link.heartbeat(0)
            link.clear_fault()
        elif op == "reset" and target.data.can_kill:
            link.stop()
            link.poll(0.01)
            boots[-1].events = list(link.events)
            target.kill()
            target.boot()
            boots.append(Boot(active))
            link = target.link()
            link.telemetry(pr.EDGES | pr.EVENTS)
            watch = end_watch(target, link)
        elif op == "upload":
            active = upload_op(link, watch, others[arg], active, boots[-1], stats)
            # what runs now is the active table; its boundary pins the grid: waited for, so
            # that a stop cannot come before it (QEMU: the grid would be unknown)
            runs = len(su.run_started(link.events))
            link.run(arg)
            su.wait_for(link, lambda evs, k=runs: len(su.run_started(evs)) > k, 5)
            link.poll(0.005)
    link.stop()
    link.poll(0.03)
    boots[-1].events = list(link.events)
    return boots


def end_watch(target, link) -> tc.EndWatch | None:
    """QEMU: a STATUS before and two after every UPLOAD_END on `link` (table_changes)."""
    return tc.EndWatch(link, P) if target.kind == "qemu" else None


def upload_op(
    link, watch, cand: bytes, active: bytes, boot: Boot, stats: Counter
) -> bytes:
    """Upload `cand` mid-script: refused while running (BUSY); then, stopped, accepted
    exactly when the tools' validator accepts it, refused with its code and location
    otherwise, before anything of it runs. Returns the table active afterwards. `watch`
    (QEMU): records the END window of the change."""
    if link.status()["state"] == "running":
        with pytest.raises(pr.ProtocolError) as busy:
            link.upload(cand)
        assert busy.value.status == 70, f"upload while running: {busy.value.name}"
        link.stop()
    verdict = python_verdict(cand)
    ends = len(watch.windows) if watch else 0
    t0 = link.status()["tick"]
    try:
        link.upload(cand)
    except pr.ProtocolError as e:
        assert verdict is not None, f"the board refused a valid table: {e}"
        assert e.status == int(verdict.code) and e.detail == verdict.location
        stats["uploads refused"] += 1
    else:
        assert verdict is None, (
            f"the board accepted a table the tools refuse: {verdict}"
        )
        active = cand
        stats["uploads accepted"] += 1
    t1 = link.status()["tick"]
    assert link.identify()["crc"] == su.crc_of(active)
    win = None
    if watch:
        assert len(watch.windows) == ends + 1, "the upload ended without one UPLOAD_END"
        win = watch.windows[-1]
        stats["END windows"] += 1
        stats["END waits"] += win.waits
    boot.changes.append(tc.Change(t0, t1, active, win))
    return active


def test_random_tables_and_commands_never_break_a_limit(target):
    if target.kind == "serial" or not target.virtual_time:
        pytest.skip("needs a fresh emulated board per example, in virtual time")
    n = target.channels
    stats: Counter = Counter()

    @seed(20261215)
    @settings(max_examples=examples(target), **SETTINGS)
    @given(
        table=tables(n), script=scripts, valid=tables(n), tight=tables(n, tight=True)
    )
    def prop(table, script, valid, tight):
        assume(python_verdict(table) is None)
        if python_verdict(valid) is not None:
            valid = table  # the upload op then sends the same table again
        target.fresh()
        boots = play(target, table, script, (valid, tight), stats)
        for b in boots:
            # QEMU: each table change placed from its END window (table_changes)
            stats["edges checked"] += tc.check_boot(b.table, b.events, b.changes, stats)
            stats["holds"] += len(su.kind(b.events, pr.EV_HOLD))
        stats["tables"] += 1
        stats["command sequences"] += 1
        stats["commands"] += len(script)
        stats["resets"] += len(boots) - 1

    prop()
    print(f"random tables x command sequences: {dict(stats)}")
    record("random_tables_and_commands", target, dict(stats))
    assert stats["command sequences"] >= 1


def test_a_random_table_is_accepted_exactly_when_it_is_within_every_limit(target):
    n = target.channels
    old = su.walk_table(n, salt=13)
    link = target.link()
    link.upload(old)
    counts = {"accepted": 0, "refused": 0}
    state = {"active": su.crc_of(old)}

    @seed(20261216)
    @settings(max_examples=examples(target, 4), **SETTINGS)
    @given(table=tables(n, tight=True))
    def prop(table):
        verdict = python_verdict(table)
        try:
            link.upload(table)
        except pr.ProtocolError as e:
            assert verdict is not None, f"the board refused a valid table: {e}"
            assert e.status == int(verdict.code) and e.detail == verdict.location
            counts["refused"] += 1
        else:
            assert verdict is None, (
                f"the board accepted a table the tools refuse: {verdict}"
            )
            state["active"] = su.crc_of(table)
            counts["accepted"] += 1
        info = link.identify()
        assert info["crc"] == state["active"]  # a refused table is never the active one
        if verdict is not None:
            link.run(0)  # what runs is the previous table
            assert link.status()["pattern"] == 0
            link.stop()

    prop()
    print(f"random tables against the board's validator: {counts}")
    record(
        "accepted_exactly_when_valid",
        target,
        {"tables": sum(counts.values()), **counts},
    )
    assert counts["refused"] > 0 and counts["accepted"] > 0
