"""Tests of smadrive.simulate and `smadrive simulate` against the built twin (smatwin)."""

from __future__ import annotations

import json

import pytest

from board_helpers import CIRCULAR, cli, needs_posix, needs_twin
from smadrive.errors import ExitCode

pytestmark = needs_twin


@pytest.fixture(scope="module")
def bf_json():
    r = cli("simulate", CIRCULAR, "--pattern", "BF", "--duration", "3s", "--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.output)


def test_json_has_the_interface_fields(bf_json):
    for key in ("distance_mm", "jump_height_mm", "sim_s", "wall_s", "warnings"):
        assert key in bf_json
    assert bf_json["sim_s"] == pytest.approx(3.0, abs=0.05)
    assert bf_json["pattern"] == "BF" and bf_json["valid"] is True
    assert isinstance(bf_json["warnings"], list)


def test_bf_crawls_forward(bf_json):
    assert bf_json["distance_mm"] > 10


def test_a_shorter_step_changes_the_prediction(bf_json):
    r = cli("simulate", CIRCULAR, "--pattern", "BF", "--step", "0.3s", "--duration", "3s", "--json")
    assert r.exit_code == 0
    other = json.loads(r.output)
    assert other["step_s"] == 0.3 and other["table_crc"] != bf_json["table_crc"]
    assert other["distance_mm"] != pytest.approx(bf_json["distance_mm"])


def test_plot_writes_a_trajectory_and_a_ring_animation(tmp_path):
    r = cli(
        "simulate", CIRCULAR, "--pattern", "BF", "--duration", "1s", "--plot", "--out-dir", tmp_path
    )
    assert r.exit_code == 0, r.output
    traj = tmp_path / "circular-BF-trajectory.png"
    assert traj.read_bytes()[:4] == b"\x89PNG"
    ring = next(tmp_path.glob("circular-BF-ring.*"))
    assert ring.suffix in (".gif", ".png") and ring.stat().st_size > 1000
    if ring.suffix == ".gif":
        assert ring.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_a_pattern_that_breaks_a_limit_is_refused(tmp_path):
    r = cli("simulate", CIRCULAR, "--pattern", "BG", "--step", "0.1s", "--json")
    assert r.exit_code == ExitCode.TABLE_REFUSED and "E_COOLDOWN" in r.output


def test_missing_twin_says_what_to_build(monkeypatch, tmp_path):
    monkeypatch.setenv("SMATWIN", str(tmp_path / "nope"))
    r = cli("simulate", CIRCULAR, "--pattern", "BF", "--json")
    assert r.exit_code == ExitCode.TARGET_MISSING and "twin is not built" in r.output


def test_ensemble_reports_the_mean_and_its_spread():
    r = cli(
        "simulate", CIRCULAR, "--pattern", "BF", "--duration", "2s", "--ensemble", "3", "--json"
    )
    assert r.exit_code == 0, r.output
    res = json.loads(r.output)
    st = res["distance_stats"]
    assert res["ensemble"] == 3 and len(res["runs"]) == 3
    assert res["distance_mm"] == pytest.approx(st["mean"])
    assert st["min"] <= st["mean"] <= st["max"] and st["std"] >= 0
    for key in ("jump_height_mm", "sim_s", "wall_s", "warnings"):
        assert key in res


def test_ensemble_and_plot_do_not_combine():
    r = cli("simulate", CIRCULAR, "--pattern", "BF", "--ensemble", "3", "--plot")
    assert r.exit_code == ExitCode.USAGE


@needs_posix
def test_replay_of_a_board_recording_matches_and_a_tampered_one_is_caught(tmp_path):
    from smadrive import api
    from smadrive.simulate import replay, table_for

    data = table_for(CIRCULAR, "BF")
    rec = tmp_path / "bf.jsonl"
    with api.connect("posix://?virtual_time=1") as s:
        s.flash(data)
        s.record(rec, 2.0, pattern="BF")
    r = replay(data, "BF", rec)
    assert r["match"] is True and r["first_mismatch"] is None
    assert r["edges_matched"] == r["edges_seen"] > 0
    assert r["distance_mm"] > 5  # the recorded edges crawl the ring forward
    # move one recorded edge a tick later: the replay must name it as the first difference
    lines = rec.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if json.loads(ln).get("kind") == "edge")
    ev = json.loads(lines[i])
    ev["tick"] += 1
    lines[i] = json.dumps(ev)
    bad = tmp_path / "bad.jsonl"
    bad.write_text("\n".join(lines) + "\n")
    r = replay(data, "BF", bad)
    assert r["match"] is False and r["first_mismatch"] is not None
