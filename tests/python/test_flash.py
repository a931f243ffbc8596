"""Tests of flashing and the board commands against the real posix port: skip-if-same,
verify, refusals before anything is sent, link loss and Ctrl-C mid-upload, exit codes."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

import board_helpers
from board_helpers import (
    CIRCULAR,
    SPHERE,
    cli,
    limit_breaking_table,
    max_table,
    needs_posix,
    small_table,
)
from smadrive import api
from smadrive.errors import ExitCode, Interrupted, LinkLostError
from smadrive.protocol import BLOCK_MAX

pytestmark = needs_posix


@pytest.fixture
def posix_board():
    yield from board_helpers.posix_board_gen()


def connect(board) -> api.Session:
    return api.connect(board.serial_url)


def crc(data: bytes) -> int:
    return int.from_bytes(data[-4:], "little")


def test_flash_uploads_verifies_and_then_skips_the_same_table(posix_board, tmp_path):
    t = tmp_path / "t.bin"
    t.write_bytes(small_table())
    r = cli("flash", t, "--port", posix_board.serial_url, "--no-progress")
    assert r.exit_code == 0, r.output
    assert f"flashed crc 0x{crc(t.read_bytes()):08X}" in r.output and "verified" in r.output
    r = cli("flash", t, "--port", posix_board.serial_url)
    assert r.exit_code == 0 and "already holds" in r.output and "nothing sent" in r.output
    r = cli("flash", t, "--port", posix_board.serial_url, "--force", "--no-progress")
    assert r.exit_code == 0 and "flashed" in r.output
    with connect(posix_board) as s:
        info = s.info()
        assert info.crc == crc(t.read_bytes()) and info.slots[info.active_slot]["valid"]


def test_flash_compiles_a_source_on_the_fly(posix_board):
    r = cli("flash", CIRCULAR, "--pattern", "BF", "--port", posix_board.serial_url, "--no-progress")
    assert r.exit_code == 0, r.output
    r = cli("info", "--port", posix_board.serial_url, "--json")
    assert r.exit_code == 0 and json.loads(r.output)["patterns"] == 1


def test_the_largest_table_uploads_and_verifies():
    data = max_table(22)
    with api.connect("posix://?channels=22&virtual_time=1") as s:
        r = s.flash(data)
        assert not r.skipped and r.length == 13292 and s.info().crc == crc(data)
        assert r.wire_bytes >= 13292


def test_a_22_channel_table_on_a_9_channel_board_is_refused_before_sending(posix_board):
    with connect(posix_board) as s:
        s.flash(small_table())
    r = cli("flash", SPHERE, "--port", posix_board.serial_url)
    assert r.exit_code == ExitCode.BOARD_MISMATCH == 4
    assert "22-channel table does not fit smadrive-9 (9 channels)" in r.output
    assert len(r.output.strip().splitlines()[-1]) < 300  # one line
    with connect(posix_board) as s:
        assert s.info().crc == crc(small_table())  # old table kept


def test_a_table_that_breaks_a_limit_is_refused_and_nothing_is_sent(posix_board, tmp_path):
    bad = tmp_path / "hot.bin"
    bad.write_bytes(limit_breaking_table())
    r = cli("flash", bad, "--port", posix_board.serial_url)
    assert r.exit_code == ExitCode.TABLE_REFUSED == 5
    assert "E_ON_TIME" in r.output and "smadrive check" in r.output
    r = cli(
        "flash", CIRCULAR, "--pattern", "BG", "--step", "0.1s", "--port", posix_board.serial_url
    )
    assert r.exit_code == ExitCode.TABLE_REFUSED, r.output
    assert "patterns.BG" in r.output and "E_COOLDOWN" in r.output
    with connect(posix_board) as s:
        assert s.info().crc is None


def test_run_on_a_board_in_fault_says_so_and_how_to_clear(posix_board, tmp_path):
    t = tmp_path / "t.bin"
    t.write_bytes(small_table())
    port = posix_board.serial_url
    assert cli("flash", t, "--port", port, "--no-progress").exit_code == 0
    assert cli("stop", "--port", port, "--estop").exit_code == 0
    r = cli("run", "P0", "--port", port)
    assert r.exit_code == ExitCode.BOARD_FAULT == 6
    assert "fault latched" in r.output and "smadrive clear" in r.output
    r = cli("flash", t, "--port", port, "--force", "--no-progress")  # allowed, fault stays
    assert r.exit_code == 0 and "fault ESTOP is still latched" in r.output
    assert cli("run", "P0", "--port", port).exit_code == ExitCode.BOARD_FAULT
    r = cli("clear", "--port", port)
    assert r.exit_code == 0 and "ESTOP cleared" in r.output
    r = cli("run", "P0", "--port", port, "--for", "0.2s")
    assert r.exit_code == 0 and "stopped" in r.output


def test_run_of_an_unknown_pattern_names_the_table(posix_board):
    with connect(posix_board) as s:
        s.flash(small_table())
    r = cli("run", "nope", "--port", posix_board.serial_url)
    assert r.exit_code == ExitCode.TABLE_REFUSED and "no such pattern" in r.output


def test_link_lost_mid_upload_leaves_the_old_table(tmp_path):
    flash = tmp_path / "flash.bin"
    old, new = small_table(name="old"), max_table(9)
    with api.connect(f"posix://?virtual_time=1&flash={flash}") as s:
        s.flash(old)

        def cut(done, total):
            if done >= 4 * BLOCK_MAX:
                s.board.kill()  # power cut of the emulated board in the middle of the upload

        with pytest.raises(LinkLostError) as e:
            s.flash(new, progress=cut)
        assert e.value.code == ExitCode.LINK_LOST == 7
        assert "link lost during upload" in e.value.line() and "flash again" in e.value.line()
    with api.connect(f"posix://?flash={flash}") as s:
        assert s.info().crc == crc(old)


def test_ctrl_c_mid_upload_reports_and_leaves_the_old_table(posix_board):
    old, new = small_table(name="old"), max_table(9)
    with connect(posix_board) as s:
        s.flash(old)

        def interrupt(done, total):
            if done >= 3 * BLOCK_MAX:
                raise KeyboardInterrupt

        with pytest.raises(Interrupted) as e:
            s.flash(new, progress=interrupt)
        assert e.value.code == ExitCode.INTERRUPTED == 130
        assert f"keeps its old table 0x{crc(old):08X} (checked by identify)" in e.value.line()
    with connect(posix_board) as s:
        assert s.info().crc == crc(old)
        s.flash(new)  # the next flash starts over cleanly
        assert s.info().crc == crc(new)


def test_ctrl_c_of_the_flash_command_exits_130_with_one_line(posix_board, tmp_path):
    """A real SIGINT to a `smadrive flash` process while it uploads a large table."""
    import signal
    import sys
    import time

    t = tmp_path / "big.bin"
    t.write_bytes(max_table(9))
    # A shell starts background jobs with SIGINT ignored, and Python then installs no
    # KeyboardInterrupt handler: the child restores the terminal's default, as a user at a
    # terminal has it, so the test does not depend on how the suite was started.
    code = (  # a slow link, so that the upload is surely in progress at the signal
        "import signal, sys, time\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "from smadrive.protocol import Link\n"
        "orig = Link.send\n"
        "def slow(self, wire):\n"
        "    time.sleep(0.1)\n"
        "    orig(self, wire)\n"
        "Link.send = slow\n"
        "from smadrive.cli import main\n"
        "main()\n"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code, "flash", str(t), "--port", posix_board.serial_url],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    first = p.stdout.readline()  # printed after identify, just before the upload starts
    assert "smadrive-9" in first
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=20)
    assert p.returncode == ExitCode.INTERRUPTED, out + err
    last = err.strip().splitlines()[-1]
    assert last.startswith("Error: flash interrupted by Ctrl-C") and "old table" in last


def test_record_writes_json_lines_and_csv_that_read_back(posix_board, tmp_path):
    port = posix_board.serial_url
    with connect(posix_board) as s:
        s.flash(small_table())
    for name in ("rec.jsonl", "rec.csv"):
        out = tmp_path / name
        r = cli("record", "--port", port, "--run", "P0", "--duration", "0.2s", "-o", out)
        assert r.exit_code == 0, r.output
        header, events = api.read_record(out)
        assert str(header["channels"]) == "9" and str(header["tick_us"]) == "100"
        assert events[0]["kind"] == "run" and events[0]["a"] == 1
        edges = [e for e in events if e["kind"] == "edge"]
        assert len(edges) >= 4 and all(e["level"] in (0, 1) for e in edges)
        assert [e["seq"] for e in events] == list(
            range(events[0]["seq"], events[0]["seq"] + len(events))
        )


def test_info_prints_the_identify_reply(posix_board):
    r = cli("info", "--port", posix_board.serial_url)
    assert r.exit_code == 0
    assert "smadrive-9, 9 channels" in r.output and "table      none" in r.output
    d = json.loads(cli("info", "--port", posix_board.serial_url, "--json").output)
    assert d["channels"] == 9 and d["crc"] is None and d["status"]["state"] == "idle"


class NoisyPort:
    """A real port behind a line that drops, flips and duplicates 1 % of the bytes (a third
    each), both ways."""

    def __init__(self, port, seed: int):
        import random

        self.port = port
        self.rng = random.Random(seed)

    def _noise(self, data: bytes) -> bytes:
        out = bytearray()
        for b in data:
            r = self.rng.random()
            if r < 0.0033:
                continue
            if r < 0.0067:
                b ^= 1 << self.rng.randrange(8)
            out.append(b)
            if r > 0.9967:
                out.append(b)
        return bytes(out)

    @property
    def in_waiting(self) -> int:
        return self.port.in_waiting

    def read(self, n: int) -> bytes:
        return self._noise(self.port.read(n))

    def write(self, data: bytes) -> int:
        return self.port.write(self._noise(data))

    def close(self) -> None:
        self.port.close()


@pytest.mark.parametrize("seed", [1, 2])
def test_upload_through_a_noisy_line_completes_and_is_exactly_the_table(posix_board, seed):
    import serial

    from smadrive import protocol as pr

    data = small_table(steps=120)  # 2.9 kB: a dozen blocks
    port = NoisyPort(serial.serial_for_url(posix_board.serial_url, timeout=0.01), seed)
    link = pr.Link(port, timeout=0.1, retries=20)
    for _ in range(20):
        try:
            link.connect()
            break
        except pr.LinkTimeout:
            continue
    res = link.upload(data)
    assert res["crc"] == crc(data)
    port.close()
    with connect(posix_board) as s:  # a clean line: the board holds exactly that table
        info = s.info()
        assert info.crc == crc(data) and info.slots[info.active_slot]["length"] == len(data)


def test_record_until_end_stops_when_a_finite_pattern_ends(posix_board, tmp_path):
    from smadrive.protocol import build_table

    table = build_table(9, 100, [(200, [1000] + [0] * 8), (100, [0] * 9)], [("twice", 0, 2, 2)])
    with connect(posix_board) as s:
        s.flash(table)
        r = s.record(tmp_path / "r.jsonl", pattern="twice", until_end=True)
    assert r.run_ended and r.edges == 4  # channel 0 up and down, twice
    _, events = api.read_record(r.path)
    end = [e for e in events if e["kind"] == "run" and e["a"] == 0]
    assert len(end) == 1 and end[0]["b"] == 0  # ended by itself ("done")
    assert end[0]["tick"] - events[0]["tick"] == 600


def test_a_board_that_dies_while_recording_is_a_lost_link(tmp_path):
    with api.connect("posix://?virtual_time=1") as s:
        s.flash(small_table())
        s.run("P0")
        s.board.kill()
        with pytest.raises(LinkLostError) as e:
            s.record(tmp_path / "r.jsonl", 1.0)
        assert e.value.code == ExitCode.LINK_LOST


def test_flash_stops_a_running_pattern_first(posix_board):
    with connect(posix_board) as s:
        s.flash(small_table(name="old"))
        s.run("old")
        assert s.status()["state"] == "running"
        r = s.flash(small_table(name="new"))
        assert r.stopped_run and not r.skipped
        assert s.status()["state"] == "idle" and s.info().crc == crc(small_table(name="new"))
