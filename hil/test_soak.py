"""A short soak (bench/soak.py) in CI: a few board minutes of mixed patterns on a 9- and a
22-channel board with every soak check on: each corrupt-upload kind, limit-breaking tables,
e-stops, heartbeat losses, kills mid-run and mid-upload, flash power cuts, noisy uploads
(the watchdog reset is test_posix_watchdog's, and the 24 h soak's every 6th hour); and
the soak's placing of a table change on QEMU, without a board."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _soak_module():
    spec = importlib.util.spec_from_file_location("soak", ROOT / "bench" / "soak.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["soak"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.destructive
def test_a_short_soak_keeps_every_limit_every_table_and_every_telemetry_number(
    request, bdata, tmp_path, seed
):
    if bdata.kind != "posix":
        pytest.skip(
            f"{bdata.name}: the CI soak runs on posix (QEMU: bench/soak.py --board qemu)"
        )
    exe = Path(request.config.getoption("--sma-posix"))
    if not exe.exists():
        pytest.skip(
            f"posix port not built: {exe} missing (cmake --build --preset host)"
        )
    soak = _soak_module()
    s = soak.Soak("posix", 0.05, seed, tmp_path, exe, quiet=True)
    s.epochs = 2  # one on the 9-channel board, one on the 22-channel board
    s.light_per_epoch = 2  # each corrupt-upload kind once over the two epochs
    s.noise_per_epoch = 1
    s.noise_rate = (
        0.003  # the 1 % line is bench/soak.py's and test_noisy_link's; CI time
    )
    try:
        fig = s.run()
    finally:
        for b in s.boards.values():
            b.target.close()
    d = fig.as_json()
    soak.print_figures({**d, "ok": True, "error": None})
    assert d["simulated_hours"] >= 0.05
    assert d["violations"] == 0 and d["reference_mismatches"] == 0
    assert d["telemetry_gaps_clean"] == 0 and d["telemetry_lost_events"] == 0
    assert d["edges_checked"] > 1000 and d["pin_edges_compared"] > 0
    nonzero = {k: v for k, v in d["faults_injected"].items() if v}
    assert d["faults_recovered"] == nonzero
    kinds = set(d["faults_injected"])
    assert {
        "estop",
        "heartbeat_lost",
        "kill_mid_run",
        "kill_mid_upload",
        "flash_power_cut",
    } <= kinds
    refused = set(d["uploads_refused"])
    assert {"damaged", "announced-crc", "truncated", "channels"} <= refused
    # on the noisy line the host may give up (docs/reliability.md, found 2: a host bug)
    assert "damaged-noisy" in refused or d["noisy_gave_up"] > 0
    assert sum(k.startswith("limit:") for k in refused) >= 4
    assert d["noisy_corrupt_accepted"] == 0
    assert {p["board"] for p in d["processes"]} == {"posix-9", "posix-22"}
    assert all(p["fds_max"] == p["fds_first"] for p in d["processes"])


def _events(out, starts: list[tuple[int, int]], stops: list[int]) -> list:
    """Telemetry events for a reference outcome, in the board's order within a tick (a run's
    start, its holds, its edges; a stop's falls, then its run end)."""
    from smadrive import protocol as pr

    rows = [(t, 0, pr.EV_RUN, p, 1, 0) for t, p in starts]
    rows += [(t, 1, pr.EV_HOLD, c, code, on) for t, c, code, on in out.holds]
    rows += [(t, 2, pr.EV_EDGE, c, v, 0) for t, c, v in out.edges]
    rows += [(t, 3, pr.EV_RUN, 0, 0, 1) for t in stops]
    rows.sort(key=lambda r: (r[0], r[1]))
    return [pr.Event(i, t, k, c, a, b) for i, (t, _o, k, c, a, b) in enumerate(rows)]


def _qemu_board(soak, table: bytes):
    """A soak Board without a board: only its checker (QEMU rules), on `table`, at rest."""
    import check_trace as ct

    b = soak.Board.__new__(soak.Board)
    b.soak = type("S", (), {"kind": "qemu", "fig": soak.Figures("qemu", 1, 0)})()
    b.fig, b.n, b.boot_no, b.active = b.soak.fig, 9, 1, table
    b.events, b.alts, b.pending_split = [], None, None
    b.grid_free, b.ref_ok = False, True
    b.table_now, b.grid = table, 1
    b.state, b.ref_state = ct.rest(ct.parse(table)), ct.rest(ct.parse(table))
    return b


@pytest.mark.parametrize("host", ["prompt", "late"])
def test_a_qemu_table_change_counts_no_period_during_upload_end(host):
    """The mps2-an386 board's guard counts no PWM period while it handles UPLOAD_END (its
    run check takes guest ticks on QEMU): the soak's checker passes a trace made that way,
    and flags one whose guard had counted idle periods through END (the mismatch bench/
    soak.py once reported, docs/reliability.md found 4). `late`: the host's STATUS after END
    came late, so the window holds many grid ticks and each placement is tried."""
    import copy

    import check_trace as ct
    import support as su
    from smadrive import protocol as pr

    soak = _soak_module()
    z, on8 = [0] * 9, [0] * 8 + [1000]
    table = pr.build_table(9, 100, [(2000 * 100, on8), (1100 * 100, z)], [("x", 0, 2, 0)],
                           coil=pr.CoilType(cool_base=100_000))  # fmt: skip
    t = ct.parse(table)
    # before the upload: channel 8 on from tick 1 to a stop at 3050 (10 s of cooldown due)
    first = ct.reference(table, [(1, "run", 0), (3050, "stop", 0)], 3100)
    evs1 = _events(first, [(1, 0)], [3050])
    ref_after = copy.deepcopy(first.state)  # the guard's state at the boundary 3001
    # the change: STATUS before END at 3150, the run check to 4300, STATUS after at t_b
    t_a, v, run = 3150, 4300, 4401
    t_b = 4310 if host == "prompt" else 4460
    fig = {}
    for model in ("board", "through END"):
        st = copy.deepcopy(ref_after)
        # old grid: boundaries 3101 (<= t_a); the board's new grid: 4301 (= v + 1)
        idle = 1 + 1 if model == "board" else (v + 1 - 3101) // 100 + 1
        su.advance_idle(t, st, idle)
        second = ct.reference(table, [(run, "run", 0), (run + 115_000, "stop", 0)],
                              run + 115_100, state=st)  # fmt: skip
        rises = [x for x in second.edges if x[1] == 8 and x[2] == 1]
        assert rises, "the test is moot: channel 8 never rises after its cooldown"
        b = _qemu_board(soak, table)
        b.events = list(evs1)
        b.check_chunk(3060)  # the idle point before the upload (drained)
        win = {"t_a": t_a, "slack_a": 20, "exact_a": True, "t_b": t_b, "slack_b": 20}
        b._table_changed(t_a, t_b, table, 1, win=win)
        b.events += [
            pr.Event(e.seq + 1000, e.tick, e.kind, e.channel, e.a, e.b)
            for e in _events(second, [(run, 0)], [run + 115_000])
        ]
        b.resolve_split(run)
        try:
            b.check_chunk(run + 115_050)
            fig[model] = "passed"
        except soak.SoakError as e:
            fig[model] = str(e)
        fig[model + " tried"] = b.fig.tried_splits
    assert fig["board"] == "passed"
    if host == "prompt":
        # the rise 12 periods early breaks the cooldown the board still counted
        assert "cooldown" in fig["through END"], fig["through END"]
        assert fig["board tried"] == 0
    else:
        # a late STATUS leaves a window in which END may have ended early (a quick run
        # check): counting through END is one of the placements it allows, and passes
        assert fig["through END"] == "passed" and fig["board tried"] == 1
