"""Tests of smadrive.plot and `smadrive plot`: timing diagrams to PNG and SVG."""

from __future__ import annotations

import struct

import pytest

from board_helpers import CIRCULAR, cli
from smadrive.commands.common import load_any
from smadrive.plot import recorded_levels, schedule, timing_diagram


@pytest.fixture(scope="module")
def circular():
    return load_any(str(CIRCULAR)).table


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_schedule_lays_the_steps_end_to_end(circular):
    p = circular.pattern_index("BF")
    steps = schedule(circular, p, 2)
    assert len(steps) == 2 * len(circular.pattern_steps(p))
    for (t0, d0, _), (t1, _, _) in zip(steps, steps[1:], strict=False):
        assert t1 == pytest.approx(t0 + d0)
    # BF: B (1) and F (5) first, then shifted by one coil along the ring
    assert [c for c, v in enumerate(steps[0][2]) if v] == [1, 5]
    assert [c for c, v in enumerate(steps[1][2]) if v] == [2, 6]


def test_png_and_svg_are_written_with_one_row_per_coil(circular, tmp_path):
    png = timing_diagram(circular, "BF", tmp_path / "bf.png", repetitions=2)
    w, h = png_size(png)
    assert w > 600 and h > 200
    svg = timing_diagram(circular, "jump_fig8", tmp_path / "j.svg")
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    assert "jump_fig8" in text


def test_recorded_edges_become_on_intervals_from_the_run_start():
    ev = [
        {"kind": "run", "a": 1, "t_s": 1.0, "channel": 0},
        {"kind": "edge", "a": 1, "t_s": 1.0, "channel": 2},
        {"kind": "edge", "a": 0, "t_s": 1.5, "channel": 2},
        {"kind": "edge", "a": 1, "t_s": 1.7, "channel": 0},
        {"kind": "hold", "a": 24, "t_s": 1.8, "channel": 0},
    ]
    lv = recorded_levels(ev, 3)
    assert lv[2] == [(0.0, 0.5)]
    assert lv[0] == [(pytest.approx(0.7), pytest.approx(0.8))]  # still on at the end
    assert lv[1] == []


def test_unknown_pattern_names_the_ones_there_are(circular, tmp_path):
    with pytest.raises(KeyError, match="BF"):
        timing_diagram(circular, "nope", tmp_path / "x.png")
    r = cli("plot", CIRCULAR, "--pattern", "nope", "-o", tmp_path / "x.png")
    assert r.exit_code == 1 and "no pattern 'nope'" in r.output
    assert not (tmp_path / "x.png").exists()


def test_plot_command_writes_the_file(tmp_path):
    out = tmp_path / "sub" / "bf.svg"
    r = cli("plot", CIRCULAR, "--pattern", "BF", "--step", "0.2s", "--duration", "3s", "-o", out)
    assert r.exit_code == 0, r.output
    assert out.exists() and "<svg" in out.read_text()
