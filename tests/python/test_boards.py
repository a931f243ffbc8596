"""Tests of smadrive.boards: the posix://, qemu://, twin:// and plain addresses, and clean-up."""

from __future__ import annotations

import os
import socket
import stat
import sys
import time
from pathlib import Path

import pytest

from board_helpers import needs_posix, needs_qemu, small_table
from smadrive import api, boards
from smadrive.errors import ExitCode, NoBoardError, SmadriveError, TargetMissingError


@needs_posix
@pytest.mark.parametrize("channels", [9, 22])
def test_posix_address_starts_a_board_of_the_asked_channel_count(channels):
    with api.connect(f"posix://?channels={channels}&virtual_time=1") as s:
        info = s.info()
        assert info.channels == channels and info.board == f"smadrive-{channels}"
        assert info.crc is None  # a fresh temporary flash
        proc, tmp = s.board.proc, Path(s.board.tmpdir.name)
        assert proc.poll() is None and tmp.exists()
    assert proc.poll() is not None, "the spawned sma_posix must be stopped on close"
    assert not tmp.exists(), "the temporary flash and pty must be removed"


@needs_posix
def test_posix_flash_option_keeps_the_table_across_boards(tmp_path):
    flash = tmp_path / "flash.bin"
    table = small_table()
    with api.connect(f"posix://?virtual_time=1&flash={flash}") as s:
        crc = s.flash(table).crc
    with api.connect(f"posix://?flash={flash}") as s:
        assert s.info().crc == crc


def test_bad_channel_count_in_an_address_is_refused_before_spawning():
    with pytest.raises(NoBoardError, match="no emulated board with 7 channels"):
        boards.open_board("posix://?channels=7")


def test_a_missing_emulator_binary_names_what_to_build(tmp_path):
    with pytest.raises(TargetMissingError) as e:
        boards.open_board(f"posix://?exe={tmp_path / 'nope'}")
    assert "posix port not built" in e.value.line() and "cmake" in e.value.line()
    assert e.value.code == ExitCode.TARGET_MISSING


def test_an_address_nobody_can_open_is_no_board():
    with pytest.raises(NoBoardError) as e:
        boards.open_board("/dev/ttyDOES_NOT_EXIST")
    assert e.value.code == ExitCode.NO_BOARD and "cannot open" in e.value.message


def test_a_port_that_opens_but_never_answers_is_no_board():
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    try:
        t0 = time.monotonic()
        with pytest.raises(NoBoardError, match="no board answers"):
            api.connect(f"socket://127.0.0.1:{srv.getsockname()[1]}", timeout=0.05, retries=2)
        assert time.monotonic() - t0 < 5
    finally:
        srv.close()


def _fake_twin(tmp_path: Path, serve: bool) -> Path:
    """A stand-in smatwin: prints its usage (with or without `serve`); `serve --tcp PORT`
    records its arguments and listens on PORT."""
    exe = tmp_path / "smatwin"
    usage = "usage: smatwin run SCENE.toml" + ("\n       smatwin serve --tcp PORT" if serve else "")
    exe.write_text(
        f"#!{sys.executable}\n"
        "import socket, sys, time\n"
        f"if len(sys.argv) < 3:\n    print({usage!r}, file=sys.stderr); sys.exit(2)\n"
        f"open({str(tmp_path / 'argv')!r}, 'w').write(' '.join(sys.argv[1:]))\n"
        "s = socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)\n"
        "s.bind(('127.0.0.1', int(sys.argv[3]))); s.listen(1); c, _ = s.accept()\n"
        "time.sleep(60)\n"
    )
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


def test_twin_address_without_a_serve_command_fails_clearly(tmp_path):
    exe = _fake_twin(tmp_path, serve=False)
    with pytest.raises(TargetMissingError) as e:
        boards.open_board(f"twin://?exe={exe}")
    assert e.value.line().startswith("twin virtual board not built: ")
    assert "serve" in e.value.line()


def test_twin_address_with_tcp_starts_smatwin_serve_on_a_tcp_port_and_stops_it(tmp_path):
    exe = _fake_twin(tmp_path, serve=True)
    b = boards.open_board(f"twin://?exe={exe}&channels=9&tcp=1")
    try:
        assert b.serial_url.startswith("socket://127.0.0.1:")
        argv = (tmp_path / "argv").read_text().split()
        assert argv[:2] == ["serve", "--tcp"] and argv[2] == b.serial_url.rsplit(":", 1)[1]
        proc = b.proc
    finally:
        b.close()
    assert proc.poll() is not None


@needs_qemu
def test_qemu_board_flashes_runs_and_records_tick_exact_edges(tmp_path):
    from smadrive.protocol import expected_edges

    table = small_table()
    with api.connect("qemu://?channels=9") as s:
        info = s.info()
        assert info.board == "smadrive-9" and info.max_table == 13292
        assert s.flash(table).crc == s.info().crc
        rec = s.record(tmp_path / "q.jsonl", 0.1, pattern="P0")
        proc = s.board.proc
    assert proc.poll() is not None, "QEMU must be stopped on close"
    _, events = api.read_record(rec.path)
    start = next(e for e in events if e["kind"] == "run" and e["a"] == 1)
    got = [(e["tick"], e["channel"], e["a"]) for e in events if e["kind"] == "edge"]
    end = start["tick"] + 9 * 100  # 3 cycles of steps of 1 + 2 periods of 100 ticks
    want = [e for e in expected_edges(table, 0, start["tick"], 9) if e[0] < end]
    assert len(want) > 10 and [e for e in got if e[0] < end] == want


def test_every_board_error_is_a_smadrive_error_with_a_distinct_code():
    codes = [c.value for c in ExitCode]
    assert len(codes) == len(set(codes))
    assert issubclass(NoBoardError, SmadriveError)
    assert os.EX_OK == ExitCode.OK


@needs_posix
def test_board_command_keeps_a_board_for_other_commands_and_stops_it_on_sigterm(tmp_path):
    import signal
    import subprocess

    from board_helpers import cli

    exe = Path(sys.executable).parent / "smadrive"
    p = subprocess.Popen(
        [str(exe), "board", "posix://?virtual_time=1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        assert p.stdout.readline().startswith("posix board (9 channels")
        url = p.stdout.readline().strip()
        r = cli("info", "--port", url)
        assert r.exit_code == 0 and "smadrive-9" in r.output
        table = tmp_path / "t.bin"
        table.write_bytes(small_table())
        assert cli("flash", table, "--port", url, "--no-progress").exit_code == 0
        assert "crc 0x" in cli("info", "--port", url).output
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=10)
    assert p.returncode == 0
    assert not Path(url).exists(), "the board's pty and flash must be gone"
