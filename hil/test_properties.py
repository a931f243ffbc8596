"""Property tests against the board (issue 7 item 2), hypothesis-driven, seeded:

- random valid tables under random command sequences (run, replace, stop, stop-and-run,
  e-stop and clear, heartbeat gaps, resets) never give an edge trace that breaks a coil limit, and the trace
  is the guarded reference schedule edge for edge;
- a random table is accepted by the board exactly when the tools' validator accepts it,
  refused with the same code and location otherwise, and a refused table never runs.

Examples per test: board data `property_examples` (a fresh board per example).
"""

from __future__ import annotations

import check_trace as ct
import pytest
import support as su
from hypothesis import HealthCheck, assume, given, seed, settings
from hypothesis import strategies as st
from smadrive import protocol as pr
from smadrive import table as tt
from smadrive.errors import BoardFaultError
from smadrive.limits import run_check_table

P = 100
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
    ),
    min_size=1,
    max_size=6,
)
# Every script starts with a run: the simplest examples hypothesis tries first still play.
scripts = st.tuples(st.tuples(st.just("run"), st.integers(0, 1)), ops).map(
    lambda x: [x[0], *x[1]]
)


def play(target, table: bytes, script) -> list[list]:
    """Run `script` on the board; returns the telemetry of each boot (a reset starts one)."""
    boots = [[]]
    link = target.link()
    link.upload(table)
    link.telemetry(pr.EDGES | pr.EVENTS)
    for op, arg in script:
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
            link.heartbeat(20)
            if link.status()["state"] == "running":
                link.collect(lambda evs: su.kind(evs, pr.EV_FAULT), timeout=5)
            link.heartbeat(0)
            link.clear_fault()
        elif op == "reset" and target.data.can_kill:
            link.stop()
            link.poll(0.01)
            boots[-1] = list(link.events)
            target.kill()
            target.boot()
            boots.append([])
            link = target.link()
            link.telemetry(pr.EDGES | pr.EVENTS)
    link.stop()
    link.poll(0.03)
    boots[-1] = list(link.events)
    return boots


def check_boot(table: bytes, evs: list) -> None:
    assert not su.kind(evs, pr.EV_LOST) and su.dense(evs), (
        "telemetry lost: no exact check"
    )
    starts = su.run_started(evs)
    if not starts:
        assert not su.edges(evs)
        return
    edges = su.edges(evs)
    end = max(e.tick for e in evs) + 1
    cuts = su.cut_channels(table, evs)
    bad = ct.check_limits(table, edges, starts[0].tick, end, cuts=cuts)
    assert bad == [], f"the board's trace breaks a limit: {bad[0]}"
    want = su.reference_of(table, evs)
    su.assert_same_edges(edges, want.edges)
    got_faults = [(e.tick, e.a) for e in su.kind(evs, pr.EV_FAULT) if e.a < 96]
    assert got_faults == [(t, c) for t, c, _ in want.faults]


def test_random_tables_and_commands_never_break_a_limit(target):
    if target.kind == "serial" or not target.virtual_time:
        pytest.skip("needs a fresh emulated board per example, in virtual time")
    n = target.channels
    stats = {"examples": 0, "edges": 0, "holds": 0, "resets": 0}

    @seed(20261215)
    @settings(max_examples=target.data.property_examples, **SETTINGS)
    @given(table=tables(n), script=scripts)
    def prop(table, script):
        assume(python_verdict(table) is None)
        target.fresh()
        boots = play(target, table, script)
        for evs in boots:
            check_boot(table, evs)
            stats["edges"] += len(su.edges(evs))
            stats["holds"] += len(su.kind(evs, pr.EV_HOLD))
        stats["examples"] += 1
        stats["resets"] += len(boots) - 1

    prop()
    print(f"random tables x command sequences: {stats}")
    assert stats["examples"] >= 1


def test_a_random_table_is_accepted_exactly_when_it_is_within_every_limit(target):
    n = target.channels
    old = su.walk_table(n, salt=13)
    link = target.link()
    link.upload(old)
    counts = {"accepted": 0, "refused": 0}
    state = {"active": su.crc_of(old)}

    @seed(20261216)
    @settings(max_examples=4 * target.data.property_examples, **SETTINGS)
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
    assert counts["refused"] > 0 and counts["accepted"] > 0
