"""Run the twin (`smatwin run`) on a pattern of a source or table; plots of what it predicts.

    from smadrive.simulate import simulate
    r = simulate("tools/patterns/circular.toml", "BF", step=0.2, duration=10.0)
    print(r["distance_mm"], r["jump_height_mm"])

The pattern is compiled by the tools' compiler (only that pattern, at `step` if given) to a
temporary v1 table, which the twin plays through the firmware's own scheduling code in the
scene `sim/scenes/bf-crawl.toml` (the circular robot on flat ground; another with `scene=`).
The result is the twin's JSON object (docs/model.md) plus what was asked:
`pattern`, `step_s`, `duration_s`, `source`, `scene`, `table_crc`, and `command_wall_s`, the
wall time of the whole call (compile + twin); `wall_s` is the twin's own run time.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import tempfile
import time
import tomllib
from pathlib import Path

from smadrive.boards import ROOT, TWIN_EXE
from smadrive.errors import SimulationError, SmadriveError, TableRefusedError, TargetMissingError

DEFAULT_SCENE = ROOT / "sim" / "scenes" / "bf-crawl.toml"
# A 22-channel table is the sphere's (tools/patterns/sphere.toml): its default scene.
SPHERE_SCENE = ROOT / "sim" / "scenes" / "sphere-crawl.toml"
_VARIANT = re.compile(r"^(?P<name>[A-Za-z0-9_.+-]{1,15})@T(?P<k>[1-9][0-9]*)$")


def pattern_variant(pattern: str) -> tuple[str, int | None]:
    """`"jump_a@T3"` -> `("jump_a", 3)`: the pattern with the duration of its step T3 (1-based,
    the paper's T_k) set by `step`; a plain name -> `(name, None)`. `@` is not a name
    character (spec 2.6), so the form cannot clash with a pattern's own name."""
    m = _VARIANT.match(pattern)
    if m is None:
        return pattern, None
    return m["name"], int(m["k"])


def default_scene(table: bytes) -> Path:
    """The scene for a table when none is given: the sphere's for 22 channels, else the ring's."""
    return SPHERE_SCENE if len(table) > 16 and table[16] == 22 else DEFAULT_SCENE


def twin_exe() -> Path:
    exe = Path(os.environ.get("SMATWIN", TWIN_EXE))
    if not exe.exists():
        raise TargetMissingError(
            f"the twin is not built: {exe} missing",
            "cmake --preset host && cmake --build --preset host -j2 --target smatwin",
        )
    return exe


def twin_supports(word: str) -> bool:
    """Whether the built twin's usage mentions a command or option (e.g. "replay")."""
    try:
        r = subprocess.run([str(twin_exe())], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired, SmadriveError):
        return False
    return word in (r.stdout + r.stderr)


def table_for(path: str | Path, pattern: str, step: float | None = None) -> bytes:
    """The bytes of a table holding `pattern`: a source compiled (that pattern, at `step`),
    or a .bin as it is (it must hold the pattern; `step` does not apply)."""
    from smadrive.commands.boardopts import load_table

    name, k = pattern_variant(pattern)
    if k is not None:
        return _with_step_duration(path, name, k, step)
    t = load_table(str(path), None if _is_bin(path) else [pattern], step)
    if pattern not in t.pattern_names:
        raise TableRefusedError(
            f"{path}: no pattern {pattern!r} (it has {', '.join(t.pattern_names)})",
            "pick one with --pattern NAME",
        )
    return t.data


def _with_step_duration(path: str | Path, name: str, k: int, seconds: float | None) -> bytes:
    """The table of pattern `name` with step T_k lasting `seconds`, checked again as a board
    checks it (a duration that breaks a coil limit is refused: TableRefusedError)."""
    from smadrive.table import TableError, encode, validate

    if seconds is None:
        raise TableRefusedError(
            f"{name}@T{k}: no duration given for step T{k}", "give it with --step TIME"
        )
    t = validate(table_for(path, name, None))
    p = t.pattern_index(name)
    pat = t.patterns[p]
    if k > pat.step_count:
        raise TableRefusedError(
            f"{path}: {name}@T{k}: pattern {name} has {pat.step_count} steps "
            f"(T1..T{pat.step_count})",
            "pick a step that exists",
        )
    ticks = seconds * 1e6 / t.tick_us
    periods = round(ticks / t.pwm_period_ticks)
    if periods < 1 or abs(periods * t.pwm_period_ticks - ticks) > 1e-6:
        raise TableRefusedError(
            f"{path}: {name}@T{k}: {seconds:g} s is not a whole number of PWM periods "
            f"({t.pwm_period_ticks * t.tick_us / 1e6:g} s)",
            "pick a multiple of the PWM period",
        )
    i = pat.first_step + k - 1
    t.steps[i] = (periods * t.pwm_period_ticks, t.steps[i][1])
    try:
        data = encode(t)
        validate(data)  # structure and every pattern's run check, as a board does
        return data
    except TableError as e:
        raise TableRefusedError(
            f"{path}: {name} with T{k} = {seconds:g} s: {e.message()}",
            "a board refuses a table that breaks a coil limit; pick another duration",
        ) from None


def _is_bin(path: str | Path) -> bool:
    from smadrive.commands.common import is_binary

    return is_binary(str(path))


def run_twin(
    table: bytes,
    pattern: str,
    duration: float,
    scene: str | Path | None = None,
    traj: str | Path | None = None,
    extra: list[str] | None = None,
    timeout: float = 600.0,
    ensemble: int | None = None,
) -> dict:
    """`smatwin run SCENE --table T --pattern P --duration D --json`; its JSON object.

    With `ensemble=N`: `smatwin ensemble ... --n N` (N runs from perturbed starts), whose
    distance_mm and jump_height_mm are {mean, std, min, max} objects."""
    exe = twin_exe()
    scene = Path(scene or default_scene(table))
    if not scene.exists():
        raise SimulationError(f"scene {scene} not found", "give one with --scene FILE")
    with tempfile.TemporaryDirectory(prefix="smadrive-sim-") as tmp:
        tpath = Path(tmp) / "table.bin"
        tpath.write_bytes(table)
        mode = "run" if ensemble is None else "ensemble"
        cmd = [str(exe), mode, str(scene), "--json", "--table", str(tpath)]
        if ensemble is not None:
            cmd += ["--n", str(ensemble)]
        cmd += ["--pattern", pattern, "--duration", f"{duration:g} s"]
        if traj is not None:
            cmd += ["--traj", str(traj)]
        cmd += extra or []
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise SimulationError(
                f"the twin ran longer than {timeout:g} s", "shorten --duration"
            ) from None
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or [f"exit status {r.returncode}"])[-1]
        raise SimulationError(f"the twin failed: {last}", "see docs/model.md for scene keys")
    try:
        return json.loads(r.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        raise SimulationError(f"the twin printed no JSON result: {r.stdout[:200]!r}") from None


def replay(
    table: bytes,
    pattern: str,
    edges: str | Path,
    scene: str | Path | None = None,
    timeout: float = 600.0,
) -> dict:
    """`smatwin replay`: the edges recorded from a board (`smadrive record` output or an
    sma_posix --trace) checked edge for edge against the table's schedule, and the motion they
    cause predicted. The twin's JSON object: `match`, `edges_matched`, `first_mismatch`
    (None when every edge matches), `distance_mm`, `sim_s`, ... (docs/twin-serve.md)."""
    exe = twin_exe()
    scene = Path(scene or DEFAULT_SCENE)
    with tempfile.TemporaryDirectory(prefix="smadrive-replay-") as tmp:
        tpath = Path(tmp) / "table.bin"
        tpath.write_bytes(table)
        cmd = [str(exe), "replay", "--table", str(tpath), "--pattern", pattern]
        cmd += ["--edges", str(edges), "--scene", str(scene), "--json"]
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise SimulationError(f"the replay ran longer than {timeout:g} s") from None
    if r.returncode not in (0, 3):  # 3: an edge differs, reported in the JSON
        last = (r.stderr.strip().splitlines() or [f"exit status {r.returncode}"])[-1]
        raise SimulationError(f"the twin's replay failed: {last}", "see docs/twin-serve.md")
    try:
        return json.loads(r.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        raise SimulationError(f"the replay printed no JSON result: {r.stdout[:200]!r}") from None


def simulate(
    path: str | Path,
    pattern: str,
    *,
    step: float | None = None,
    duration: float = 10.0,
    scene: str | Path | None = None,
    plot_dir: str | Path | None = None,
    plot_prefix: str | None = None,
    ensemble: int | None = None,
    sets: list[str] | None = None,
) -> dict:
    """Compile `pattern` of `path`, run the twin, return its result (plots if plot_dir).

    `ensemble=N` runs N perturbed starts (`smatwin ensemble`; for chaotic gaits such as BF at
    0.2 s a single run is not a result): distance_mm and jump_height_mm are then the means,
    their spread is in distance_stats / jump_height_stats, and there are no plots.
    `sets`: scene overrides for the twin, `["terrain.slope = \"10 deg\""]` (`smatwin --set`)."""
    extra = [a for kv in sets or [] for a in ("--set", kv)]
    if ensemble is not None:
        return _simulate_ensemble(path, pattern, step, duration, scene, ensemble, extra)
    t0 = time.monotonic()
    data = table_for(path, pattern, step)
    name, _ = pattern_variant(pattern)
    scene = scene or default_scene(data)
    if plot_dir is not None and scene_kind(scene) == "sphere":
        raise SimulationError(
            f"--plot draws the circular robot; {scene} is a sphere scene",
            "drop --plot (the JSON has the sphere's centre of mass and octants)",
        )
    traj = None
    tmp = None
    if plot_dir is not None:
        tmp = tempfile.TemporaryDirectory(prefix="smadrive-traj-")
        traj = Path(tmp.name) / "traj.npy"
    try:
        res = run_twin(data, name, duration, scene, traj, extra=extra)
        res["pattern"] = pattern
        res["step_s"] = step
        res["duration_s"] = duration
        res["source"] = str(path)
        res["table"] = str(path)  # the twin saw a temporary copy of the compiled table
        res["scene"] = str(scene)
        if plot_dir is not None:
            import numpy as np  # only for plots: the prediction itself needs no numpy

            prefix = plot_prefix or f"{Path(path).stem}-{pattern}"
            plots = plot_trajectory(
                np.load(traj), Path(plot_dir), prefix, shell_particles(res["scene"]), res
            )
            res["plots"] = {k: str(v) for k, v in plots.items()}
    finally:
        if tmp is not None:
            tmp.cleanup()
    res["command_wall_s"] = time.monotonic() - t0
    return res


def _simulate_ensemble(path, pattern, step, duration, scene, n: int, extra=None) -> dict:
    t0 = time.monotonic()
    data = table_for(path, pattern, step)
    scene = scene or default_scene(data)
    r = run_twin(data, pattern_variant(pattern)[0], duration, scene, ensemble=n, extra=extra)
    d, j = r.get("distance_mm") or {}, r.get("jump_height_mm") or {}
    warnings = [f"{r.get('invalid', 0)} of {n} runs not valid"] if r.get("invalid") else []
    return {
        "ensemble": n,
        "valid": bool(d) and r.get("invalid", 0) < n,
        "distance_mm": d.get("mean"),
        "jump_height_mm": j.get("mean"),
        "distance_stats": d or None,
        "jump_height_stats": j or None,
        "runs": r.get("runs", []),
        "sim_s": duration,
        "wall_s": r.get("wall_s"),
        "warnings": warnings,
        "table_crc": f"0x{int.from_bytes(data[-4:], 'little'):08X}",
        "pattern": pattern,
        "step_s": step,
        "duration_s": duration,
        "source": str(path),
        "table": str(path),
        "scene": str(scene),
        "command_wall_s": time.monotonic() - t0,
    }


def scene_kind(scene: str | Path) -> str:
    """The robot of a scene: "sphere" for `[robot] kind = "sphere"`, else "circular"."""
    try:
        with open(scene, "rb") as f:
            return str(tomllib.load(f).get("robot", {}).get("kind", "circular"))
    except (OSError, tomllib.TOMLDecodeError):
        return "circular"


def shell_particles(scene: str | Path) -> int:
    """Particles of the ring in the scene (the twin numbers them first)."""
    try:
        with open(scene, "rb") as f:
            return int(tomllib.load(f).get("shell", {}).get("particles", 32))
    except (OSError, tomllib.TOMLDecodeError, ValueError):
        return 32


def plot_trajectory(traj, out_dir: Path, prefix: str, ns: int, res: dict) -> dict:
    """Trajectory plot (ring centre x(t) and its path, ring outlines) and a ring animation
    (GIF with Pillow, else a PNG strip of snapshots). Returns {"trajectory": p, "ring": p}."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    t = traj[:, 0]
    xs = traj[:, 1 : 1 + 2 * ns : 2] * 1e3
    ys = traj[:, 2 : 2 + 2 * ns : 2] * 1e3
    cx, cy = xs.mean(axis=1), ys.mean(axis=1)
    title = (
        f"{res.get('pattern')}: {res.get('distance_mm', float('nan')):.1f} mm in "
        f"{res.get('sim_s', 0):g} s, jump {res.get('jump_height_mm', float('nan')):.1f} mm"
    )
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6.5), dpi=110)
    a1.plot(t, cx - cx[0], color="#2c3e50")
    a1.set_xlabel("time [s]")
    a1.set_ylabel("ring centre x [mm]")
    a1.set_title(title, fontsize=10)
    a1.grid(color="0.9")
    k = max(1, len(t) // 8)
    for i in range(0, len(t), k):
        a2.plot(np.append(xs[i], xs[i][0]), np.append(ys[i], ys[i][0]), color="0.75", lw=0.8)
    a2.plot(cx, cy, color="#c0392b", lw=1.5, label="ring centre")
    a2.axhline(0, color="k", lw=0.8)
    a2.set_aspect("equal", adjustable="box")
    a2.set_ylim(min(-2.0, float(ys.min()) - 2), float(ys.max()) + 8)
    a2.set_xlabel("x [mm]")
    a2.set_ylabel("y [mm]")
    a2.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    traj_png = out_dir / f"{prefix}-trajectory.png"
    fig.savefig(traj_png)
    plt.close(fig)
    return {"trajectory": traj_png, "ring": _ring_animation(t, xs, ys, out_dir, prefix, title)}


def _ring_animation(t, xs, ys, out_dir: Path, prefix: str, title: str) -> Path:
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib import animation

    frames = np.unique(np.linspace(0, len(t) - 1, min(len(t), 50)).astype(int))
    pad = 25.0
    x0, x1 = xs.min() - pad * 0.4, xs.max() + pad * 0.4
    y1 = ys.max() + pad * 0.4
    try:
        import PIL  # noqa: F401  (matplotlib's Pillow writer)

        have_pillow = True
    except ImportError:
        have_pillow = False
    if have_pillow:
        fig, ax = plt.subplots(figsize=(7, 2.8), dpi=80)
        (ring,) = ax.plot([], [], color="#2c3e50", lw=2)
        label = ax.text(0.01, 0.92, "", transform=ax.transAxes, fontsize=9)
        ax.axhline(0, color="k", lw=1)
        ax.set_xlim(x0, x1)
        ax.set_ylim(-3, y1)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x [mm]")

        def draw(i):
            ring.set_data(np.append(xs[i], xs[i][0]), np.append(ys[i], ys[i][0]))
            label.set_text(f"t = {t[i]:.2f} s")
            return ring, label

        anim = animation.FuncAnimation(fig, draw, frames=frames, blit=True)
        path = out_dir / f"{prefix}-ring.gif"
        anim.save(path, writer=animation.PillowWriter(fps=8))
        plt.close(fig)
        return path
    snaps = frames[:: max(1, len(frames) // 8)]
    fig, axes = plt.subplots(1, len(snaps), figsize=(2 * len(snaps), 2.2), dpi=90)
    for ax, i in zip(np.atleast_1d(axes), snaps, strict=False):
        ax.plot(np.append(xs[i], xs[i][0]), np.append(ys[i], ys[i][0]), color="#2c3e50")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_aspect("equal")
        ax.set_title(f"{t[i]:.1f} s", fontsize=8)
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    path = out_dir / f"{prefix}-ring.png"
    fig.savefig(path)
    plt.close(fig)
    return path
