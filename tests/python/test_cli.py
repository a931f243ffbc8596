"""Tests of the smadrive command line: exit codes, one-line messages, all-or-nothing output."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from smadrive import __version__
from smadrive.cli import main
from smadrive.table import canonical_text, decode

from smadrive_testing import GOOD, SHIPPED, VECTORS


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_version_prints_the_package_version():
    r = run("--version")
    assert r.exit_code == 0 and __version__ in r.output


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_files_check_compile_and_show(path, tmp_path):
    assert run("check", path).exit_code == 0
    out = tmp_path / "t.bin"
    r = run("compile", path, "-o", out)
    assert r.exit_code == 0, r.output
    assert run("check", out).exit_code == 0
    shown = run("show", out)
    assert shown.exit_code == 0
    assert shown.output.startswith(canonical_text(decode(out.read_bytes())))
    assert "# pattern 0" in shown.output and " %" in shown.output


def test_check_reports_each_file_and_fails_if_any_fails():
    good = VECTORS / "valid" / "minimal" / "table.bin"
    bad = VECTORS / "invalid" / "bad_crc" / "table.bin"
    r = run("check", good, bad)
    assert r.exit_code == 1
    assert "ok   " in r.output and "E_CRC offset=162" in r.output
    assert "1 of 2 files failed" in r.output


def test_check_explains_run_check_failures_of_binaries():
    r = run("check", VECTORS / "invalid" / "on_time_wrap" / "table.bin")
    assert r.exit_code == 1
    assert "coil X would exceed its maximum on-time (10 s)" in r.output


def test_show_canonical_is_exactly_the_spec_text():
    for d in sorted((VECTORS / "valid").iterdir()):
        r = run("show", "--canonical", d / "table.bin")
        assert r.exit_code == 0
        assert r.output == (d / "expected.txt").read_text()


def test_show_of_a_source_compiles_it(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(GOOD)
    r = run("show", p, "--pattern", "roll", "--step", "2s")
    assert r.exit_code == 0, r.output
    assert "step 0 duration=20000 duty=500,0,0" in r.output
    assert "2 s  X 50 %" in r.output


def test_compile_writes_the_table(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(GOOD)
    out = tmp_path / "t.bin"
    r = run("compile", p, "-o", out, "--pattern", "walk")
    assert r.exit_code == 0, r.output
    t = decode(out.read_bytes())
    assert [x.name for x in t.patterns] == ["walk"]
    assert list(tmp_path.iterdir()) == sorted([p, out]) or set(tmp_path.iterdir()) == {p, out}


def test_failed_compile_leaves_existing_output_untouched(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(GOOD.replace('{ on = ["Y", "Z"]', '{ on = ["Y", "Q"]'))
    out = tmp_path / "t.bin"
    out.write_bytes(b"previous")
    r = run("compile", p, "-o", out)
    assert r.exit_code == 1
    assert r.output.count("\n") == 1
    assert 'bad.toml:31: patterns.walk.steps[1].on[1]: coil "Q" is not on this robot' in r.output
    assert out.read_bytes() == b"previous"
    assert set(tmp_path.iterdir()) == {p, out}  # no temporary file left behind


def test_failed_run_check_writes_nothing(tmp_path):
    p = tmp_path / "hot.toml"
    p.write_text(GOOD.replace('duration = "3 s"', 'duration = "0.5 s"'))
    out = tmp_path / "t.bin"
    r = run("compile", p, "-o", out)
    assert r.exit_code == 1 and "E_COOLDOWN" in r.output
    assert not out.exists() and set(tmp_path.iterdir()) == {p}


def test_bad_step_option_is_a_usage_error(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(GOOD)
    r = run("compile", p, "-o", tmp_path / "t.bin", "--step", "0.2")
    assert r.exit_code == 2 and "has no unit" in r.output


@pytest.mark.parametrize(
    "args,flag",
    [
        (["simulate", "{p}", "--pattern", "walk", "--duration", "-5s"], "--duration"),
        (["sweep", "{p}", "--duration", "0s"], "--duration"),
        (["plot", "{p}", "--pattern", "walk", "-o", "{p}.png", "--duration", "5"], "--duration"),
        (["demo", "--run-for", "-1s"], "--run-for"),
        (["demo", "--duration", "0s"], "--duration"),
        (["run", "walk", "-p", "posix://", "--for", "x s"], "--for"),
        (["record", "-p", "posix://", "-o", "{p}.jsonl", "--duration", "0s"], "--duration"),
    ],
)
def test_a_bad_time_option_is_a_usage_error_naming_that_option(tmp_path, args, flag):
    p = tmp_path / "t.toml"
    p.write_text(GOOD)
    r = run(*[a.format(p=p) for a in args])
    assert r.exit_code == 2 and f"Invalid value for {flag}:" in r.output, r.output
    assert set(tmp_path.iterdir()) == {p}  # nothing written, nothing started


def test_compile_refuses_a_binary_input(tmp_path):
    r = run("compile", VECTORS / "valid" / "minimal" / "table.bin", "-o", tmp_path / "x.bin")
    assert r.exit_code == 1 and "already a table" in r.output


def test_missing_file_fails_in_one_line(tmp_path):
    r = run("show", tmp_path / "nope.toml")
    assert r.exit_code == 1 and "cannot read" in r.output and r.output.count("\n") == 1


def test_show_of_a_refused_binary_prints_it_then_fails():
    r = run("show", VECTORS / "invalid" / "cooldown_rerun" / "table.bin")
    assert r.exit_code == 1
    assert r.output.startswith("table v1 crc=0x")
    assert "a board would refuse this table" in r.output and "E_COOLDOWN" in r.output


def test_show_of_a_corrupt_binary_fails_in_one_line():
    r = run("show", VECTORS / "invalid" / "bad_crc" / "table.bin")
    assert r.exit_code == 1 and r.output.count("\n") == 1 and "E_CRC" in r.output


def test_every_registered_command_is_on_the_group():
    from smadrive.commands import COMMAND_MODULES

    assert {"check", "compile", "show"} <= set(COMMAND_MODULES)
    assert set(COMMAND_MODULES) <= set(main.commands)
    r = run("--help")
    assert r.exit_code == 0 and all(name in r.output for name in ("check", "compile", "show"))


def test_python_dash_m_runs_the_cli():
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "smadrive", "--version"], capture_output=True, text=True, check=False
    )
    assert r.returncode == 0 and "smadrive, version" in r.stdout
