"""Tests of smadrive.sweep and `smadrive sweep`: a grid of twin runs, table, files, plot."""

from __future__ import annotations

import csv
import json

import pytest

from board_helpers import CIRCULAR, cli, needs_twin
from smadrive.errors import DependencyPendingError, ExitCode
from smadrive.sweep import Cell, check_scheduler, table_text


def test_dask_scheduler_fails_saying_the_dependency_is_pending():
    with pytest.raises(DependencyPendingError) as e:
        check_scheduler("tcp://10.0.0.1:8786")
    assert "pending approval" in e.value.line() and e.value.code == ExitCode.DEPENDENCY_PENDING
    r = cli("sweep", CIRCULAR, "--scheduler", "tcp://10.0.0.1:8786")
    assert r.exit_code == 12 and "dask" in r.output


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
