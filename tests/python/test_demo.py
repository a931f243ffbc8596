"""Test of `smadrive demo`: the whole path on an emulated board, short, into a temp dir."""

from __future__ import annotations

import json

from board_helpers import cli, needs_posix, needs_twin


@needs_posix
@needs_twin
def test_demo_flashes_records_predicts_and_names_its_plots(tmp_path):
    r = cli(
        "demo", "--board", "posix://?virtual_time=1", "--run-for", "1.2s", "--duration", "1s",
        "--out-dir", tmp_path,
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    out = r.output
    assert "flashed crc 0x" in out and "verified by identify" in out
    assert "replay" in out  # says whether the recorded edges were replayed or not
    assert "predicted: BF crawls" in out
    for name in ("timing.png", "recorded.png", "trajectory.png", "edges.jsonl"):
        path = tmp_path / f"circular-BF-{name}"
        assert path.exists() and str(path) in out
    pred = json.loads((tmp_path / "circular-BF-prediction.json").read_text())
    assert pred["pattern"] == "BF" and "distance_mm" in pred
    header, *events = (tmp_path / "circular-BF-edges.jsonl").read_text().splitlines()
    assert json.loads(header)["table_crc"] in out
    assert any(json.loads(e)["kind"] == "edge" for e in events)
