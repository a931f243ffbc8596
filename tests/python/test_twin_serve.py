"""Tests of `smatwin serve`: the twin as a virtual board, spoken to like a board (pty and TCP)."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
import serial

from board_helpers import CIRCULAR, needs_twin
from smadrive import api, boards
from smadrive import protocol as pr

pytestmark = needs_twin


@pytest.fixture(scope="module")
def bf_table(tmp_path_factory) -> bytes:
    out = tmp_path_factory.mktemp("twin") / "bf.bin"
    subprocess.run(
        [sys.executable, "-m", "smadrive", "compile", str(CIRCULAR), "--pattern", "BF", "-o", out],
        check=True,
        capture_output=True,
    )
    return out.read_bytes()


def _run_bf(s: api.Session, table: bytes, board_s: float) -> pr.Link:
    """Flash, turn telemetry on, run BF for `board_s` seconds of board time, stop."""
    s.flash(table)
    link = s.link
    link.events.clear()
    link.motion.clear()
    link.telemetry(pr.EDGES | pr.EVENTS)
    s.run("BF")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        link._poll_frames()
        if link.motion and link.motion[-1].tick - link.motion[0].tick >= board_s * 1e4:
            break
    s.stop()
    link.telemetry(0)
    return link


def test_identify_tells_the_twin_from_a_board_by_its_name_only():
    with api.connect("twin://?channels=9") as s:
        info = s.info()
        assert info.board == "smatwin-9"
        assert info.channels == 9 and info.tick_us == 100
        assert info.crc is None  # a fresh in-memory flash


def test_the_22_channel_twin_is_smatwin_22():
    with api.connect("twin://?channels=22") as s:
        assert s.info().board == "smatwin-22" and s.info().channels == 22


def test_bf_over_tcp_sends_scheduled_edges_and_motion_that_moves_forward(bf_table):
    with api.connect("twin://?channels=9") as s:
        link = _run_bf(s, bf_table, 3.0)
        assert s.info().crc == api.crc_of(bf_table)
    edges = [e for e in link.events if e.kind == pr.EV_EDGE]
    runs = [e for e in link.events if e.kind == pr.EV_RUN]
    assert runs and runs[0].a == 1
    start = runs[0].tick
    # BF's first step drives coils B and F (channels 1 and 5) from the run's first boundary.
    assert {(e.channel, e.a) for e in edges if e.tick == start} == {(1, 1), (5, 1)}
    m = link.motion
    assert len(m) >= 300
    steps = {b.tick - a.tick for a, b in zip(m, m[1:], strict=False)}
    assert steps == {100}, "a motion frame every 10 ms of board time"
    assert m[-1].com_x_mm - m[0].com_x_mm > 20.0, "BF crawls forward (+x)"
    assert 10.0 < m[-1].com_y_mm < 25.0, "the ring stays on the ground"
    assert all(x.contacts > 0 for x in m)
    assert max(x.force_mN[1] for x in m) > 10.0, "coil B pulls"
    first_step = [x for x in m if x.tick < start + 6000]  # BF's first 0.6 s step: B and F
    assert first_step and max(x.force_mN[0] for x in first_step) == 0.0, "coil A is not driven"


def test_serve_on_a_pty_with_a_flash_file_keeps_the_table(tmp_path, bf_table):
    pty, flash = tmp_path / "twin.pty", tmp_path / "flash.bin"
    cmd = [str(boards.TWIN_EXE), "serve", "--pty", str(pty), "--flash", str(flash)]
    for boot in range(2):
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert p.stdout.readline().strip() == "READY"
            port = serial.serial_for_url(str(pty), timeout=0.05)
            link = pr.Link(port, timeout=0.5)
            link.connect()
            if boot == 0:
                link.upload(bf_table)
            ident = link.identify()
            assert ident["board"] == "smatwin-9"
            assert ident["crc"] == api.crc_of(bf_table)
            port.close()
        finally:
            p.terminate()
            p.wait(timeout=5)


def test_serve_refuses_bad_options_with_a_message():
    r = subprocess.run(
        [str(boards.TWIN_EXE), "serve", "--tcp", "x"], capture_output=True, text=True
    )
    assert r.returncode != 0 and "--tcp" in r.stderr
    r = subprocess.run([str(boards.TWIN_EXE), "serve"], capture_output=True, text=True)
    assert r.returncode == 2 and "--pty PATH" in r.stderr
    r = subprocess.run(
        [str(boards.TWIN_EXE), "serve", "--tcp", "1", "--channels", "7"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and "9- or 22-channel" in r.stderr


def test_motion_frames_need_telemetry_on(bf_table):
    """Motion frames follow TELEMETRY_CFG: a host that never turns telemetry on gets none."""
    with api.connect("twin://") as s:
        s.flash(bf_table)
        s.link.motion.clear()
        s.run("BF")
        t0 = s.status()["tick"]
        deadline = time.monotonic() + 20
        while s.status()["tick"] - t0 < 5000 and time.monotonic() < deadline:
            pass
        assert s.status()["tick"] - t0 >= 5000, "board time runs while a pattern runs"
        s.stop()
        assert s.link.motion == []


def test_twin_flash_option_keeps_the_table_across_twins(tmp_path, bf_table):
    flash = tmp_path / "flash.bin"
    with api.connect(f"twin://?flash={flash}") as s:
        crc = s.flash(bf_table).crc
    with api.connect(f"twin://?flash={flash}") as s:
        assert s.info().crc == crc and s.info().board == "smatwin-9"


def test_speed_paces_board_time_by_the_wall_clock(tmp_path, bf_table):
    """--speed 1: board time never runs ahead of the wall clock (unpaced it runs ~50x)."""
    pty = tmp_path / "twin.pty"
    p = subprocess.Popen(
        [str(boards.TWIN_EXE), "serve", "--pty", str(pty), "--speed", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert p.stdout.readline().strip() == "READY"
        port = serial.serial_for_url(str(pty), timeout=0.05)
        link = pr.Link(port, timeout=1.0)
        link.connect()
        link.upload(bf_table)
        link.request(pr.RUN, b"\x00")
        t0, w0 = link.status()["tick"], time.monotonic()
        time.sleep(0.5)
        t1, w1 = link.status()["tick"], time.monotonic()
        assert 0 < (t1 - t0) * 1e-4 <= (w1 - w0) + 0.05
        port.close()
    finally:
        p.terminate()
        p.wait(timeout=5)


def test_twin_speed_option_reaches_serve(bf_table):
    with api.connect("twin://?speed=1") as s:
        assert "--speed" in s.board.proc.args and "1" in s.board.proc.args
        s.flash(bf_table)
        s.run("BF")
        t0, w0 = s.status()["tick"], time.monotonic()
        time.sleep(0.3)
        t1, w1 = s.status()["tick"], time.monotonic()
        assert (t1 - t0) * 1e-4 <= (w1 - w0) + 0.05
