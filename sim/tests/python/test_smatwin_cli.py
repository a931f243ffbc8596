"""The smatwin CLI contract: one JSON object with the agreed keys, a numpy-readable trajectory,
errors that name the key, warnings for numerical trouble (run through sim/python/smatwin.py)."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "sim" / "python"))
import smatwin

TABLES = Path(
    os.environ.get("SMATWIN_TEST_TABLES", ROOT / "build/host/sim/tests/tables")
)
SCENE = ROOT / "sim" / "scenes" / "bf-crawl.toml"
CRAWL = str(TABLES / "test-crawl-0.6.bin")


@pytest.fixture(scope="module", autouse=True)
def built():
    try:
        smatwin.executable()
    except smatwin.TwinError as e:
        pytest.skip(str(e))
    if not (TABLES / "test-crawl-0.6.bin").is_file():
        pytest.skip(f"test tables missing in {TABLES}")


def test_run_prints_one_json_object_with_the_agreed_keys():
    r = smatwin.run(SCENE, table=CRAWL, duration="2 s", dt="5 ms")
    for key in (
        "distance_mm",
        "jump_height_mm",
        "clearance_mm",
        "sim_s",
        "wall_s",
        "steps",
    ):
        assert isinstance(r[key], (int, float)), key
    assert isinstance(r["warnings"], list)
    assert r["valid"] is True
    assert r["sim_s"] == pytest.approx(2.0)
    e = r["energy"]
    assert len(e["t_s"]) == len(e["total_mJ"]) >= 2
    assert r["distance_mm"] > 0


def test_trajectory_is_a_numpy_array_of_particles_over_time():
    r = smatwin.run(SCENE, table=CRAWL, duration="1 s", dt="5 ms", traj=True)
    a = r["trajectory"]
    assert a.dtype == np.float64
    assert a.shape[1] == 1 + 2 * r["particles"]
    assert np.all(np.diff(a[:, 0]) > 0)
    xy = a[-1, 1:].reshape(-1, 2)
    radius = np.linalg.norm(xy[:32] - xy[:32].mean(axis=0), axis=1)
    assert np.all(
        (radius > 0.010) & (radius < 0.030)
    )  # a ring of radius 20 mm, sagging


def test_bad_scene_key_is_an_error_naming_it():
    with pytest.raises(smatwin.TwinError, match=r"options\.dtt: unknown key"):
        smatwin.run(SCENE, table=CRAWL, sets=['options.dtt = "1 ms"'])


def test_explicit_step_far_too_large_is_reported_not_returned():
    r = smatwin.run(SCENE, table=CRAWL, duration="1 s", dt="2 ms", integrator="rk4")
    assert r["valid"] is False
    assert r["distance_mm"] is None
    assert any("explicit stability" in w for w in r["warnings"])


def test_ensemble_reports_a_spread():
    r = smatwin.ensemble(SCENE, table=CRAWL, duration="2 s", dt="10 ms", n=3)
    assert r["n"] == 3 and len(r["runs"]) == 3
    assert (
        r["distance_mm"]["min"] <= r["distance_mm"]["mean"] <= r["distance_mm"]["max"]
    )
