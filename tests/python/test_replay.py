"""Tests of `smatwin replay`: recorded edges (posix trace, smadrive record) checked edge for
edge against the table's schedule and fed to the twin."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from board_helpers import CIRCULAR, needs_posix, needs_qemu, needs_twin
from smadrive import api, boards

pytestmark = needs_twin


@pytest.fixture(scope="module")
def bf(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "bf.bin"
    subprocess.run(
        [sys.executable, "-m", "smadrive", "compile", str(CIRCULAR), "--pattern", "BF", "-o", out],
        check=True,
        capture_output=True,
    )
    return out


@pytest.fixture(scope="module")
def posix_trace(bf, tmp_path_factory):
    """5 s of BF from the real firmware on the posix port, virtual time, as its PWM trace (the
    run starts at tick 1; the port's exit at tick 50001 drops every output)."""
    if not boards.POSIX_EXE.exists():
        pytest.skip("posix port not built")
    d = tmp_path_factory.mktemp("trace")
    trace = d / "trace.txt"
    subprocess.run(
        [
            str(boards.POSIX_EXE),
            "--flash", str(d / "flash.bin"),
            "--virtual-time",
            "--install", str(bf),
            "--run", "0",
            "--trace", str(trace),
            "--exit-after-ticks", "50001",
        ],
        check=True,
        capture_output=True,
    )  # fmt: skip
    return trace


def replay(table, edges, *extra):
    r = subprocess.run(
        [str(boards.TWIN_EXE), "replay", "--table", str(table), "--pattern", "BF"]
        + ["--edges", str(edges), "--json", *map(str, extra)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    return r, (json.loads(r.stdout) if r.stdout.strip() else None)


@needs_posix
def test_a_posix_trace_matches_the_schedule_and_predicts_forward_motion(bf, posix_trace):
    r, out = replay(bf, posix_trace)
    assert r.returncode == 0, r.stderr
    assert out["match"] is True and out["first_mismatch"] is None
    assert out["format"] == "trace" and out["start_tick"] == 1 and out["end_tick"] == 50001
    assert out["edges_seen"] == out["edges_expected"] == out["edges_matched"] > 20
    assert out["valid"] is True and out["distance_mm"] > 50.0
    assert abs(out["sim_s"] - 5.0) < 1e-9
    for key in ("jump_height_mm", "wall_s", "com_start_mm", "com_end_mm", "warnings"):
        assert key in out


@needs_posix
def test_the_boards_edges_predict_exactly_what_smatwin_run_predicts_from_the_table(bf, posix_trace):
    r, out = replay(bf, posix_trace)
    run = subprocess.run(
        [str(boards.TWIN_EXE), "run", str(boards.ROOT / "sim" / "scenes" / "bf-crawl.toml")]
        + ["--table", str(bf), "--pattern", "BF", "--duration", "5 s", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    want = json.loads(run.stdout)
    assert out["distance_mm"] == pytest.approx(want["distance_mm"], abs=1e-6)
    assert out["com_end_mm"] == pytest.approx(want["com_end_mm"], abs=1e-6)


@needs_posix
def test_a_corrupted_trace_reports_its_first_differing_edge(bf, posix_trace, tmp_path):
    lines = posix_trace.read_text().splitlines()
    tick, ch, level = (int(x) for x in lines[7].split())
    lines[7] = f"{tick + 3} {ch} {level}"  # one edge three ticks late
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(lines) + "\n")
    r, out = replay(bf, bad)
    assert r.returncode == 3
    assert out["match"] is False
    mm = out["first_mismatch"]
    assert mm["index"] == 7
    assert mm["expected"] == {"tick": tick, "channel": ch, "level": level}
    assert mm["seen"]["tick"] != tick or mm["seen"]["channel"] != ch
    assert f"expected tick {tick} channel {ch} level {level}" in r.stderr


@needs_posix
def test_a_dropped_edge_is_reported_as_missing(bf, posix_trace, tmp_path):
    lines = posix_trace.read_text().splitlines()
    bad = tmp_path / "dropped.txt"
    bad.write_text("\n".join(lines[:4] + lines[5:]) + "\n")
    r, out = replay(bf, bad)
    assert r.returncode == 3 and out["first_mismatch"]["index"] == 4
    want = dict(zip(("tick", "channel", "level"), map(int, lines[4].split()), strict=True))
    assert out["first_mismatch"]["expected"] == want


@pytest.mark.parametrize("fmt", ["jsonl", "csv"])
def test_a_recording_from_the_twin_board_replays_edge_for_edge(bf, tmp_path, fmt):
    rec = tmp_path / f"bf.{fmt}"
    with api.connect("twin://") as s:
        s.flash(bf.read_bytes())
        res = s.record(rec, duration=2.0, pattern="BF")
    assert res.edges > 4 and res.lost == 0 and res.gaps == 0
    r, out = replay(bf, rec)
    assert r.returncode == 0, r.stderr
    assert out["match"] is True and out["format"] == fmt
    assert out["start_from"] == "run event" and out["end"] == "cut"  # record stops the run
    assert out["board"] == "smatwin-9"
    assert out["distance_mm"] > 10.0


@needs_qemu
def test_a_recording_from_the_m4_firmware_in_qemu_replays_edge_for_edge(bf, tmp_path):
    rec = tmp_path / "qemu.jsonl"
    with api.connect("qemu://?channels=9") as s:
        s.flash(bf.read_bytes())
        res = s.record(rec, duration=2.0, pattern="BF")
    assert res.edges > 4 and res.lost == 0
    r, out = replay(bf, rec)
    assert r.returncode == 0, r.stderr
    assert out["match"] is True and out["board"] == "smadrive-9"
    assert out["edges_matched"] == out["edges_seen"] == res.edges


def test_a_recording_of_another_table_is_refused(bf, tmp_path):
    rec = tmp_path / "other.jsonl"
    rec.write_text(
        json.dumps({"type": "header", "format": "smadrive-telemetry", "table_crc": "0x00000001"})
        + "\n"
    )
    r, out = replay(bf, rec)
    assert r.returncode == 1 and out is None
    assert "recorded with table 0x00000001" in r.stderr


def test_replay_needs_table_pattern_and_edges():
    r = subprocess.run([str(boards.TWIN_EXE), "replay"], capture_output=True, text=True)
    assert r.returncode == 2 and "--edges" in r.stderr
