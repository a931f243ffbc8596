"""Shared helpers of the twin benches: find smatwin, compile tables with smadrive, run scenes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build" / "host"
SMATWIN = Path(os.environ.get("SMATWIN", BUILD / "sim" / "smatwin"))
SMADRIVE = Path(os.environ.get("SMADRIVE", ROOT / ".venv" / "bin" / "smadrive"))
TABLES = BUILD / "sim" / "tables"
BENCH_TABLES = TABLES / "bench"
SCENES = ROOT / "sim" / "scenes"


def need_build() -> None:
    if not SMATWIN.is_file():
        sys.exit(
            f"{SMATWIN} missing: cmake --preset host && cmake --build --preset host -j2"
        )


def compile_table(
    step: float, pattern: str | None = None, source: Path | None = None
) -> Path:
    """Compile tools/patterns/circular.toml (or `source`) at a step interval; returns the path,
    or raises RuntimeError with the compiler's message when the limits refuse it."""
    BENCH_TABLES.mkdir(parents=True, exist_ok=True)
    src = source or ROOT / "tools" / "patterns" / "circular.toml"
    name = f"{src.stem}-{pattern or 'all'}-{step:g}s.bin"
    out = BENCH_TABLES / name
    if out.is_file() and out.stat().st_mtime > src.stat().st_mtime:
        return out
    cmd = [str(SMADRIVE), "compile", str(src), "-o", str(out), "--step", f"{step:g}s"]
    if pattern:
        cmd += ["--pattern", pattern]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError((proc.stderr or proc.stdout).strip().splitlines()[-1])
    return out


def run(scene: Path, *args: str, mode: str = "run") -> dict:
    cmd = [str(SMATWIN), mode, str(scene), *args]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr.strip())
    return json.loads(proc.stdout)


def best_of(n: int, scene: Path, *args: str) -> dict:
    """Run n times and keep the fastest wall time (the machine is shared)."""
    best = None
    for _ in range(n):
        r = run(scene, *args)
        if best is None or r["wall_s"] < best["wall_s"]:
            best = r
    return best


def sets(*kv: str) -> list[str]:
    out = []
    for s in kv:
        out += ["--set", s]
    return out
