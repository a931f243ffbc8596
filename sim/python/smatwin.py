"""Python access to the twin: runs the smatwin executable and returns its JSON (subprocess API).

    import smatwin
    r = smatwin.run("sim/scenes/bf-crawl.toml", dt="5 ms", pattern="BF")
    r["distance_mm"], r["warnings"]
    r = smatwin.run("sim/scenes/fig8-jump.toml", traj=True)   # r["trajectory"]: numpy array

The executable is found from $SMATWIN, else build/host/sim/smatwin under the repository root.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


class TwinError(RuntimeError):
    """smatwin refused the input (bad scene, missing table) or failed; the message is its own."""


def executable() -> Path:
    env = os.environ.get("SMATWIN")
    exe = Path(env) if env else ROOT / "build" / "host" / "sim" / "smatwin"
    if not exe.is_file():
        raise TwinError(
            f"smatwin not found at {exe}: build it (cmake --preset host && "
            "cmake --build --preset host --target smatwin sim_tables) or set $SMATWIN"
        )
    return exe


def _args(
    scene,
    pattern=None,
    table=None,
    duration=None,
    dt=None,
    integrator=None,
    fidelity=None,
    sets=(),
):
    args = [str(scene)]
    for flag, value in (
        ("--pattern", pattern),
        ("--table", table),
        ("--duration", duration),
        ("--dt", dt),
        ("--integrator", integrator),
        ("--fidelity", fidelity),
    ):
        if value is not None:
            args += [flag, str(value)]
    for s in sets:
        args += ["--set", s]
    return args


def _call(cmd: list[str], timeout: float) -> dict:
    proc = subprocess.run(
        cmd, check=False, capture_output=True, text=True, timeout=timeout
    )
    if proc.returncode != 0:
        raise TwinError(proc.stderr.strip() or f"smatwin exited with {proc.returncode}")
    return json.loads(proc.stdout)


def compile_table(step: str, source=None, out_dir=None) -> Path:
    """Compile a pattern source (default tools/patterns/circular.toml) at another step interval
    with the tools' compiler (`smadrive compile --step`); returns the .bin path."""
    src = Path(source) if source else ROOT / "tools" / "patterns" / "circular.toml"
    smadrive = Path(os.environ.get("SMADRIVE", ROOT / ".venv" / "bin" / "smadrive"))
    out = (
        Path(out_dir or tempfile.mkdtemp(prefix="smatwin-"))
        / f"{src.stem}-{step.replace(' ', '')}.bin"
    )
    cmd = [
        str(smadrive),
        "compile",
        str(src),
        "-o",
        str(out),
        "--step",
        step.replace(" ", ""),
    ]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        raise TwinError((proc.stderr or proc.stdout).strip())
    return out


def run(scene, *, traj: bool = False, step=None, timeout: float = 600.0, **kw) -> dict:
    """Run one scene; keyword arguments as in the CLI (pattern, table, duration="10 s", dt,
    integrator, fidelity, sets=["coils.slider_limit = \\"62.5 N\\""]). step="0.3 s" compiles
    the crawl patterns at that step interval first (compile_table). With traj=True the result
    holds "trajectory": a (frames, 1 + 2 * particles) float64 array (t, x0, y0, ...; s and m)."""
    if step is not None and kw.get("table") is None:
        kw["table"] = compile_table(step)
    cmd = [str(executable()), "run"] + _args(scene, **kw) + ["--json"]
    if not traj:
        return _call(cmd, timeout)
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "traj.npy"
        out = _call(cmd + ["--traj", str(path)], timeout)
        out["trajectory"] = np.load(path)
    return out


def ensemble(
    scene,
    *,
    n: int = 8,
    spread_angle="0.5 deg",
    spread_start="20 ms",
    timeout=1800.0,
    **kw,
) -> dict:
    """Run n perturbed starts (ring angle and start time) and return the spread of the metrics."""
    cmd = [str(executable()), "ensemble"] + _args(scene, **kw)
    cmd += [
        "--n",
        str(n),
        "--spread-angle",
        spread_angle,
        "--spread-start",
        spread_start,
    ]
    return _call(cmd, timeout)
