"""Tests of the sphere's user paths: simulate/sweep variants (NAME@Tk), default scene, boards."""

from __future__ import annotations

import json
import subprocess
import tempfile
from pathlib import Path

import pytest

from board_helpers import SPHERE, cli, needs_posix
from smadrive import boards
from smadrive.errors import ExitCode, TableRefusedError
from smadrive.simulate import (
    DEFAULT_SCENE,
    SPHERE_SCENE,
    default_scene,
    pattern_variant,
    scene_kind,
    table_for,
)
from smadrive.table import validate


def _twin_runs_sphere() -> bool:
    """This twin build runs sphere scenes (a 10 ms run of the sphere's table succeeds)."""
    if not (boards.TWIN_EXE.exists() and SPHERE_SCENE.exists()):
        return False
    with tempfile.TemporaryDirectory() as tmp:
        table = Path(tmp) / "sphere.bin"
        table.write_bytes(table_for(SPHERE, "channel_test"))
        cmd = [str(boards.TWIN_EXE), "run", str(SPHERE_SCENE), "--table", str(table)]
        cmd += ["--pattern", "channel_test", "--duration", "0.01 s", "--json"]
        return subprocess.run(cmd, capture_output=True, timeout=60).returncode == 0


needs_sphere_twin = pytest.mark.skipif(
    not _twin_runs_sphere(),
    reason=f"{boards.TWIN_EXE} does not run sphere scenes ({SPHERE_SCENE}) yet: rebuild it",
)


def test_a_variant_names_a_step_of_a_pattern_and_plain_names_stay_plain():
    assert pattern_variant("jump_a@T3") == ("jump_a", 3)
    assert pattern_variant("S111_to_S-1-11@T1") == ("S111_to_S-1-11", 1)
    assert pattern_variant("crawl_x") == ("crawl_x", None)
    assert pattern_variant("jump_a@T0") == ("jump_a@T0", None)  # no such step: not a variant


def test_a_variant_sets_that_steps_duration_and_the_table_passes_the_boards_check():
    t = validate(table_for(SPHERE, "jump_a@T3", 15.0))
    assert [p.name for p in t.patterns] == ["jump_a"]
    durations = [d for d, _ in t.pattern_steps(0)]
    assert durations == [40_000, 30_000, 150_000, 250_000]  # 4, 3, 15 (was 20), 25 s in ticks


def test_a_variant_that_breaks_a_limit_is_refused_naming_the_limit():
    with pytest.raises(TableRefusedError, match="jump_a with T3 = 29 s.*E_ON_TIME"):
        table_for(SPHERE, "jump_a@T3", 29.0)  # B coils on 3 + 29 s > max_on 30 s
    with pytest.raises(TableRefusedError, match="has 4 steps"):
        table_for(SPHERE, "jump_a@T5", 1.0)
    with pytest.raises(TableRefusedError, match="whole number of PWM periods"):
        table_for(SPHERE, "jump_a@T3", 15.005)


def test_a_22_channel_table_defaults_to_the_sphere_scene():
    assert default_scene(table_for(SPHERE, "crawl_x")) == SPHERE_SCENE
    assert default_scene(b"SMAT" + bytes(12) + bytes([9]) + bytes(20)) == DEFAULT_SCENE
    if SPHERE_SCENE.exists():
        assert scene_kind(SPHERE_SCENE) == "sphere"
    assert scene_kind(DEFAULT_SCENE) == "circular"


@needs_sphere_twin
def test_simulate_on_a_sphere_scene_reports_distance_and_octants():
    r = cli("simulate", SPHERE, "--pattern", "crawl_x", "--duration", "4s", "--json")
    assert r.exit_code == 0, r.output
    j = json.loads(r.output)
    for key in ("distance_mm", "jump_height_mm", "sim_s", "wall_s", "warnings"):
        assert key in j
    assert j["scene"] == str(SPHERE_SCENE) and j["octant_start"] == "S111"
    assert j["octant_end"] != "S111"  # the first pivot is done by 3 s
    assert j["distance_mm"] > 10


@needs_sphere_twin
def test_sweep_over_a_sphere_step_duration_runs_one_cell_per_value(tmp_path):
    r = cli(
        "sweep", SPHERE, "--patterns", "S111_to_S-1-11@T1", "--steps", "1,2",
        "--duration", "3s", "--workers", "1", "--no-progress", "--out-dir", tmp_path,
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    cells = json.loads((tmp_path / "sweep.json").read_text())
    assert [(c["pattern"], c["step_s"]) for c in cells] == [
        ("S111_to_S-1-11@T1", 1.0), ("S111_to_S-1-11@T1", 2.0),
    ]  # fmt: skip
    assert all(c["valid"] and c["error"] is None for c in cells)


@needs_sphere_twin
def test_plot_of_a_sphere_scene_is_refused_clearly():
    r = cli("simulate", SPHERE, "--pattern", "crawl_x", "--duration", "1s", "--plot")
    assert r.exit_code == ExitCode.SIMULATION and "sphere scene" in r.output


@needs_posix
def test_the_sphere_table_flashes_and_runs_on_a_22_channel_posix_board():
    from smadrive import api

    data = table_for(SPHERE, "S111_to_S-1-11")
    with api.connect("posix://?channels=22&virtual_time=1") as b:
        assert b.info().channels == 22
        r = b.flash(data)
        assert not r.skipped and b.info().crc == r.crc
        b.run("S111_to_S-1-11")
        assert b.status()["state"] == "running"
        b.stop()
    with api.connect("posix://?channels=9&virtual_time=1") as b:  # the 9-channel board refuses
        with pytest.raises(Exception, match="22-channel table does not fit"):
            b.flash(data)
