"""Tests of the sphere's patterns (tools/patterns/sphere.toml): geometry, design rule, limits."""

from __future__ import annotations

import math
import re
import sys
import tomllib

import numpy as np
import pytest

from smadrive import sphere as s
from smadrive.compiler import compile_source
from smadrive.limits import run_check
from smadrive.source import SourceError, load_source

from smadrive_testing import PATTERNS, ROOT

sys.path.insert(0, str(ROOT / "hil"))
import check_trace  # noqa: E402  (hil's independent reference schedule and limit checker)

SPHERE = PATTERNS / "sphere.toml"
R = s.R_MM


@pytest.fixture(scope="module")
def src() -> dict:
    with open(SPHERE, "rb") as f:
        return tomllib.load(f)


def steps_of(src: dict, name: str) -> list[list[str]]:
    return [st["on"] for st in src["patterns"][name]["steps"]]


def _flip(label: str, cross: str) -> str:
    """The octant reached from `label` over the end of `cross`: a diagonal end flips the one
    sign where the coil's label has 0, an axial end (a vertex) the two."""
    d = [int(x) for x in re.findall(r"-?1", label[1:])]
    x = s.digits(cross)
    return "S" + "".join(str(-d[i] if x[i] == 0 else d[i]) for i in range(3))


def chain(steps: list[list[str]], start: str, block: int, driven: int):
    """Split a pattern into transitions of `block` steps: [(from, to, steps)]."""
    out, cur = [], start
    for k in range(0, len(steps), block):
        tgt = _flip(cur, steps[k][0])
        out.append((cur, tgt, steps[k : k + block]))
        cur = tgt
    return out


# ---- rigid geometry ----


def test_the_eight_octant_centres_are_the_only_minima_of_the_rigid_height():
    rng = np.random.default_rng(3)
    found = set()
    for d in rng.normal(size=(60, 3)):
        d /= np.linalg.norm(d)
        step = 0.1
        while step > 1e-6:  # pattern search on the sphere of directions (h is not smooth)
            cands = [d + step * e for e in np.vstack([np.eye(3), -np.eye(3)])]
            cands = [c / np.linalg.norm(c) for c in cands]
            best = min(cands, key=s.rigid_height)
            if s.rigid_height(best) < s.rigid_height(d):
                d = best
            else:
                step /= 2
        found.add(s.octant(np.sign(d)))
        assert np.allclose(np.abs(d), 1 / math.sqrt(3), atol=1e-3), d
    assert found == set(s.octants())
    assert s.rigid_height(s.octant_down("S111")) == pytest.approx(R * math.sqrt(2 / 3))


@pytest.mark.parametrize("label", s.octants())
def test_at_rest_each_octant_stands_on_its_three_diagonal_ends(label):
    r = s.Roller(label)
    assert r.octant() == label
    assert r.contacts() == sorted(s.diagonal_contacts(label))
    # the vertices (axial ends) are R (sqrt(2/3) - sqrt(1/3)) = 10.8 mm above the ground
    for v in s.vertices(label):
        h = (r.X + r.Q @ r.body.ends[v]) @ r.normal
        assert h == pytest.approx(R * (math.sqrt(2 / 3) - math.sqrt(1 / 3)), abs=0.1)


def test_opposite_octants_at_a_vertex_cross_over_that_axial_end():
    a, b = s.octant_down("S111"), s.octant_down("S-1-11")
    path = [(a * (1 - t) + b * t) for t in np.linspace(0, 1, 201)]
    top = max(path, key=s.rigid_height)
    assert s.where(top) == "vertex A001"
    assert s.rigid_height(top) == pytest.approx(R, abs=1e-6)


def test_neighbour_octants_pivot_over_the_diagonal_end_they_share():
    a, b = s.octant_down("S111"), s.octant_down("S-111")
    path = [(a * (1 - t) + b * t) for t in np.linspace(0, 1, 201)]
    top = max(path, key=s.rigid_height)
    assert s.where(top) == "edge A011"
    assert set(s.diagonal_contacts("S111")) & set(s.diagonal_contacts("S-111")) == {"A011"}


def test_labels_are_checked():
    with pytest.raises(ValueError, match="A1-20"):
        s.digits("A1-20")
    with pytest.raises(ValueError, match="in no octant"):
        s.octant([0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="not neighbours"):
        s.transition_steps("S111", "S-1-1-1")
    with pytest.raises(ValueError, match="not between"):
        s.vertex_steps("S111", "S-1-11", middle="S11-1")


# ---- the design rule, and the patterns are exactly it ----


def test_the_vertex_transition_is_two_pivots_around_a001(src):
    st = steps_of(src, "S111_to_S-1-11")
    assert st[:5] == s.vertex_steps("S111", "S-1-11")
    assert st[5] == []  # the rest
    assert s.vertex_of("S111", "S-1-11") == "A001"
    # over the ends of A011 (to S-111) then A-101: both edges meet at A001, a vertex of all three
    assert st[0] == ["A011", "A0-1-1"] and st[3][:2] == ["A-101", "A10-1"]
    for label in ("S111", "S-111", "S-1-11"):
        assert "A001" in s.vertices(label)
    # the second pivot's squash is already held by the first pivot's step 3
    assert set(st[3][:2]) <= set(st[2])


def test_crawl_x_is_eight_pivots_that_return_to_s111(src):
    ch = chain(steps_of(src, "crawl_x"), "S111", 3, 3)
    assert len(ch) == 8 and ch[-1][1] == "S111"
    for (cur, tgt, block), nxt in zip(ch, ch[1:] + ch[:1], strict=True):
        assert block == s.pivot_steps(cur, tgt), (cur, tgt)
        assert s.digits(block[0][0]).count(0) == 1  # over a diagonal end
        assert nxt[1] != cur  # never straight back
        # the next pivot's squash is held on from this block's last step (the hand-over)
        assert set(nxt[2][0]) <= set(block[2])


def test_climb_x_is_the_crawl_chain_in_four_vertex_transitions(src):
    st = steps_of(src, "climb_x")
    crawl = [t for _, t, _ in chain(steps_of(src, "crawl_x"), "S111", 3, 3)]
    assert len(st) == 24
    cur, seen = "S111", []
    for k in range(0, 24, 6):
        middle = _flip(cur, st[k][0])
        tgt = _flip(middle, st[k + 3][0])
        assert st[k : k + 5] == s.vertex_steps(cur, tgt, middle), (cur, middle, tgt)
        assert st[k + 5] == []
        seen += [middle, tgt]
        cur = tgt
    assert seen == crawl  # the same octants as crawl_x, two pivots per transition


def test_the_jumps_squash_on_the_bottom_pole_and_hold_with_the_b_square(src):
    for name in ("jump_a", "jump_b"):
        st = steps_of(src, name)
        assert {"A001", "A00-1"} <= set(st[0]) and {"A001", "A00-1"} <= set(st[1])
        assert set(s.JUMP) <= set(st[1]) and set(st[2]) == set(s.JUMP)
        assert st[-1] == []
    # every jump coil is an edge of the square of the lower diagonal ends around A00-1
    for e1, e2 in s.JUMP_ENDS.values():
        assert np.linalg.norm(s.direction(e1) - s.direction(e2)) * R == pytest.approx(R)
        assert s.direction(e1)[2] < 0 and s.direction(e2)[2] < 0
    b = steps_of(src, "jump_b")
    assert set(b[3]) == set(s.JUMP) | {"A100", "A-100"} and b[4] == ["A100", "A-100"]


# ---- the quasi-static model (first order: the twin has the dynamics) ----


@pytest.mark.parametrize("slope", [0.0, 10.0])
def test_the_vertex_transition_ends_in_s_1_11_in_the_quasi_static_model(src, slope):
    out = s.play(steps_of(src, "S111_to_S-1-11"), "S111", 12.0, yaw_deg=-150, slope_deg=slope)
    assert out[3]["octant"] == "S-111"  # the first pivot, over the end of A011
    assert out[-1]["octant"] == "S-1-11"
    assert out[-1]["contacts"] == sorted(s.diagonal_contacts("S-1-11"))
    assert out[-1]["com_mm"][0] > 60  # uphill (world +x at yaw -150 degrees)


def test_crawl_x_advances_along_x_in_the_quasi_static_model(src):
    out = s.play(steps_of(src, "crawl_x"), "S111", 12.0)
    x, y, _ = out[-1]["com_mm"]
    assert out[-1]["octant"] == "S111"
    assert x > 200 and abs(math.degrees(math.atan2(y, x))) < 3
    # every third step ends in the next octant of the chain
    ch = chain(steps_of(src, "crawl_x"), "S111", 3, 3)
    assert [out[3 * (k + 1)]["octant"] for k in range(8)] == [t for _, t, _ in ch]


def test_climb_x_climbs_10_degrees_in_the_quasi_static_model(src):
    out = s.play(steps_of(src, "climb_x"), "S111", 12.0, slope_deg=10.0)
    assert out[-1]["octant"] == "S111"
    assert out[-1]["com_mm"][0] > 200  # one cycle: 8 pivots uphill
    assert out[-1]["com_mm"][2] - out[0]["com_mm"][2] > 200 * math.sin(math.radians(10)) * 0.9


def test_the_jump_squash_stands_the_robot_on_its_bottom_pole_in_the_quasi_static_model(src):
    out = s.play(steps_of(src, "jump_a")[:1], "S11-1", 12.0, relax=False)
    assert out[-1]["where"] == "vertex A00-1"
    corners = {e for ends in s.JUMP_ENDS.values() for e in ends}
    assert corners <= set(out[-1]["contacts"])  # the B square's corners touch the ground


# ---- limits: compile, run check, back-to-back reruns ----


def test_every_sphere_pattern_compiles_and_passes_the_run_check():
    res = compile_source(load_source(SPHERE))
    t = res.table
    assert [p.name for p in t.patterns] == [
        "S111_to_S-1-11", "crawl_x", "climb_x", "jump_a", "jump_b", "channel_test",
    ]  # fmt: skip
    for p in range(len(t.patterns)):
        assert run_check(t, p) is None
    assert max(sum(d > 0 for d in duty) for _, duty in t.steps) == t.max_channels_on == 6


def _periods_of(t, p) -> int:
    return sum(dur for dur, _ in t.pattern_steps(p)) // t.pwm_period_ticks


@pytest.mark.parametrize("name", ["S111_to_S-1-11", "jump_a", "jump_b", "crawl_x", "climb_x"])
def test_back_to_back_reruns_need_no_guard_hold_and_break_no_limit(name):
    res = compile_source(load_source(SPHERE), patterns=[name])
    t = res.table
    length = _periods_of(t, 0) * t.pwm_period_ticks
    if t.patterns[0].repeat:  # a finite pattern started again the moment it ends, twice
        plan, until = [(k * length, "run", 0) for k in range(3)], 3 * length
    else:  # a forever pattern: one cycle and the wrap into the next one's first transition
        plan, until = [(0, "run", 0)], length + length // 8
    out = check_trace.reference(res.data, plan, until)
    assert out.edges and out.holds == [] and out.faults == []
    assert check_trace.check_limits(res.data, out.edges, 0, until) == []


def test_a_jump_without_its_rest_is_refused(tmp_path):
    text = SPHERE.read_text()
    jump = text[text.index("[patterns.jump_a]") :]
    cut = jump.replace('{ on = [], duration = "25 s" },', '{ on = [], duration = "5 s" },', 1)
    bad = tmp_path / "sphere.toml"
    bad.write_text(text.replace(jump, cut))
    with pytest.raises(SourceError, match="jump_a.*E_(COOLDOWN|BUDGET)"):
        compile_source(load_source(bad), patterns=["jump_a"])


def test_seven_coils_at_once_are_refused(tmp_path):
    text = SPHERE.read_text()
    seven = '["A001", "A00-1", "A101", "A-101", "A011", "A0-11", "A100"]'
    bad = tmp_path / "sphere.toml"
    bad.write_text(text.replace('["A001", "A00-1", "A101", "A-101", "A011", "A0-11"]', seven, 1))
    with pytest.raises(SourceError, match="7 coils|max_channels_on|6"):
        compile_source(load_source(bad))
