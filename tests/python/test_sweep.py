"""Tests of smadrive.sweep and `smadrive sweep`: a grid of twin runs, table, files, plot."""

from __future__ import annotations

import csv
import json
import os
import socket
import sys

import pytest

from board_helpers import CIRCULAR, cli, needs_twin
from smadrive.errors import DependencyMissingError, ExitCode
from smadrive.sweep import Cell, check_scheduler, sweep, table_text


def test_scheduler_without_dask_installed_fails_with_exit_12_saying_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if not installed
    with pytest.raises(DependencyMissingError) as e:
        check_scheduler("tcp://10.0.0.1:8786")
    assert "tools[cluster]" in e.value.line() and e.value.code == ExitCode.DEPENDENCY_MISSING
    r = cli("sweep", CIRCULAR, "--scheduler", "tcp://10.0.0.1:8786")
    assert r.exit_code == 12 and "dask.distributed" in r.output


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_fails_with_exit_13_naming_the_address():
    addr = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    r = cli("sweep", CIRCULAR, "--scheduler", addr, "--connect-timeout", "1", "--no-progress")
    assert r.exit_code == ExitCode.CLUSTER, r.output
    assert f"--scheduler {addr}: cannot reach the Dask scheduler" in r.output
    assert "dask scheduler" in r.output  # says what to do


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    distributed = pytest.importorskip("distributed")
    here = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("workers"))  # workers elsewhere, as on another machine
    try:
        c = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
    finally:
        os.chdir(here)
    with c:
        yield c


@needs_twin
def test_cluster_sweep_computes_the_same_cells_as_local_processes(cluster, tmp_path):
    pats, steps = ["BF", "BG"], [0.1, 0.4]
    local = sweep(CIRCULAR, pats, steps, duration=2.0, workers=1)
    seen = []
    remote = sweep(
        os.path.relpath(CIRCULAR), pats, steps, duration=2.0, scheduler=cluster.scheduler_address,
        progress=seen.append,
    )  # fmt: skip
    assert [(c.pattern, c.step_s) for c in remote] == [(p, s) for p in pats for s in steps]
    assert len(seen) == 4  # progress once per cell, as each finishes
    for a, b in zip(local, remote, strict=True):
        assert (a.refused, a.valid, a.error is None) == (b.refused, b.valid, b.error is None)
        assert a.distance_mm == b.distance_mm  # the twin is deterministic: same cell, same run
    assert remote[2].refused  # BG at 0.1 s breaks the cooldown limit on the cluster too
    r = cli(
        "sweep", CIRCULAR, "--patterns", "BF", "--steps", "0.4", "--duration", "2s",
        "--scheduler", cluster.scheduler_address, "--out-dir", tmp_path, "--no-progress",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "sweep.json").read_text())[0]["distance_mm"] == pytest.approx(
        local[1].distance_mm
    )


def test_table_text_marks_refused_and_invalid_cells_and_names_the_best():
    cells = [
        Cell("BF", 0.2, 700.0, 1.0, True),
        Cell("BF", 0.6, 250.0, 1.0, False, warnings=["Newton"]),
        Cell("BG", 0.2, None, error="E_COOLDOWN", refused=True),
        Cell("BG", 0.6, 240.0, 1.0, True),
    ]
    text = table_text(cells)
    lines = text.splitlines()
    assert lines[0].split()[-2:] == ["0.2s", "0.6s"]
    assert "700.0" in lines[1] and "250.0*" in lines[1]
    assert "refused" in lines[2] and "240.0" in lines[2]
    assert "best: BF at 0.2 s: 700.0 mm" in text


@needs_twin
def test_small_grid_on_two_processes_writes_table_csv_json_and_plot(tmp_path):
    r = cli(
        "sweep", CIRCULAR, "--patterns", "BF,BG", "--steps", "0.1,0.4", "--duration", "2s",
        "--workers", "2", "--out-dir", tmp_path, "--no-progress",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "refused" in r.output  # BG at 0.1 s breaks the cooldown limit
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert [(x["pattern"], float(x["step_s"])) for x in rows] == [
        ("BF", 0.1), ("BF", 0.4), ("BG", 0.1), ("BG", 0.4),
    ]  # fmt: skip
    bf = {float(x["step_s"]): x for x in rows if x["pattern"] == "BF"}
    assert float(bf[0.4]["distance_mm"]) > 0
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert data[2]["refused"] is True and "E_COOLDOWN" in data[2]["error"]
    assert (tmp_path / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def test_steps_range_syntax():
    from smadrive.commands.sweep import _steps

    assert _steps("0.1..1.0/0.1") == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert _steps("0.2s,0.6s") == [0.2, 0.6]
