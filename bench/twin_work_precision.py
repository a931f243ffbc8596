"""Work-precision of the twin: error against a converged reference and wall time, for every
integrator and step size and for every fidelity level, on the 10 s BF crawl (bf-crawl.toml)
and the Fig. 8 jump scene. Prints markdown tables (copied into docs/validation.md); --plot FILE.png also draws the
crawl's error against wall time.

    .venv/bin/python bench/twin_work_precision.py [--quick] [--plot FILE.png]
"""

from __future__ import annotations

import argparse

from twin_common import SCENES, best_of, compile_table, need_build, run, sets


def row(label: str, r: dict, ref: float, key: str) -> str:
    if not r["valid"] or r[key] is None:
        why = next(
            (w for w in r["warnings"] if "blow-up" in w or "NaN" in w), "invalid"
        )
        return f"| {label} | - | - | {r['wall_s']:.3f} | {r['steps']} | {why[:60]} |"
    err = 100.0 * (r[key] - ref) / abs(ref)
    rt = r["sim_s"] / r["wall_s"] if r["wall_s"] > 0 else float("inf")
    note = "; ".join(w[:50] for w in r["warnings"] if "Newton" not in w) or ""
    return (
        f"| {label} | {r[key]:.2f} | {err:+.3f} | {r['wall_s']:.3f} ({rt:.0f}x) | "
        f"{r['steps']} | {note} |"
    )


POINTS: list[
    tuple[str, str, float, float]
] = []  # (integrator, dt, relative error, wall s)


def plot(path: str) -> None:
    """Work-precision plot of the crawl: relative distance error against wall time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for integ in sorted({p[0] for p in POINTS}):
        pts = [p for p in POINTS if p[0] == integ]
        ax.loglog(
            [p[3] for p in pts], [max(p[2], 1e-6) for p in pts], "o-", label=integ
        )
        for p in pts:
            ax.annotate(p[1], (p[3], max(p[2], 1e-6)), fontsize=7)
    ax.axhline(0.01, color="grey", lw=0.5)
    ax.axvline(0.1, color="grey", lw=0.5)
    ax.set_xlabel("wall time of the 10 s BF crawl, s")
    ax.set_ylabel("relative distance error")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"\n(plot written to {path})")


def header(metric: str) -> list[str]:
    return [
        f"| integrator, dt | {metric} | error % | wall s (x real time) | steps | notes |",
        "|---|---|---|---|---|---|",
    ]


def crawl(quick: bool) -> None:
    scene = SCENES / "bf-crawl.toml"
    ref = run(scene, "--dt", "0.25 ms", *sets('options.newton_tol = "1e-10 m"'))
    d0 = ref["distance_mm"]
    print(
        f"\n### BF crawl, 0.6 s steps, 10 s (reference: implicit Euler, dt 0.25 ms: {d0:.3f} mm)\n"
    )
    lines = header("distance mm")
    cases = [
        ("implicit_euler", dt)
        for dt in ("0.5 ms", "1 ms", "2 ms", "5 ms", "10 ms", "20 ms")
    ]
    cases += [
        ("rk4", dt) for dt in (("50 us",) if quick else ("20 us", "50 us", "75 us"))
    ]
    cases += [
        ("symplectic_euler", dt)
        for dt in (("50 us",) if quick else ("20 us", "50 us", "100 us"))
    ]
    for integ, dt in cases:
        r = best_of(
            1 if quick or integ != "implicit_euler" else 3,
            scene,
            "--integrator",
            integ,
            "--dt",
            dt,
        )
        lines.append(row(f"{integ} {dt}", r, d0, "distance_mm"))
        if r["valid"]:
            POINTS.append((integ, dt, abs(r["distance_mm"] - d0) / d0, r["wall_s"]))
    print("\n".join(lines))

    print("\n### Fidelity levels on the same crawl (implicit Euler, dt 5 ms)\n")
    lines = [
        "| fidelity | particles | distance mm | vs full % | wall s | speed-up |",
        "|---|---|---|---|---|---|",
    ]
    full = best_of(3, scene, "--dt", "5 ms")
    for fid in ("full", "pwm_average", "lumped"):
        r = (
            full
            if fid == "full"
            else best_of(3, scene, "--dt", "5 ms", "--fidelity", fid)
        )
        lines.append(
            f"| {fid} | {r['particles']} | {r['distance_mm']:.2f} | "
            f"{100 * (r['distance_mm'] / full['distance_mm'] - 1):+.3f} | {r['wall_s']:.3f} | "
            f"{full['wall_s'] / r['wall_s']:.2f} |"
        )
    print("\n".join(lines))


def pwm(quick: bool) -> None:
    """PWM averaging only matters with partial duty: BF at 70 % duty (compiled for the bench)."""
    import re
    import tempfile
    from pathlib import Path

    from twin_common import ROOT

    src = (ROOT / "tools" / "patterns" / "circular.toml").read_text()
    src = re.sub(r'duty = "100 %"', 'duty = "70 %"', src)
    tmp = Path(tempfile.gettempdir()) / "circular-duty70.toml"
    tmp.write_text(src)
    try:
        table = compile_table(0.6, "BF", tmp)
    except RuntimeError as e:
        print(f"\n(PWM averaging bench skipped: the compiler refused 70 % duty: {e})")
        return
    scene = SCENES / "bf-crawl.toml"
    print("\n### PWM averaging, BF at 70 % duty (10 ms PWM period), implicit Euler\n")
    lines = [
        "| fidelity, dt | distance mm | vs full at 1 ms % | wall s | steps |",
        "|---|---|---|---|---|",
    ]
    ref = best_of(1, scene, "--table", str(table), "--dt", "1 ms")
    for fid, dt in (
        ("full", "1 ms"),
        ("full", "5 ms"),
        ("pwm_average", "5 ms"),
        ("pwm_average", "10 ms"),
    ):
        r = best_of(
            1 if quick else 3,
            scene,
            "--table",
            str(table),
            "--dt",
            dt,
            "--fidelity",
            fid,
        )
        lines.append(
            f"| {fid} {dt} | {r['distance_mm']:.2f} | "
            f"{100 * (r['distance_mm'] / ref['distance_mm'] - 1):+.3f} | {r['wall_s']:.3f} | {r['steps']} |"
        )
    print("\n".join(lines))


def jump(quick: bool) -> None:
    """The Fig. 8 scene at k_bend 0.0015 with 600 mN coils, where the twin does jump."""
    scene = SCENES / "fig8-jump.toml"
    kb = sets('shell.k_bend = "0.0015 N*m/rad"')
    ref = run(scene, "--dt", "0.5 ms", *kb)
    for key, name in (("clearance_mm", "clearance"), ("jump_height_mm", "COM rise")):
        h0 = ref[key]
        print(
            f"\n### Fig. 8 jump, 600 mN, k_bend 0.0015 (where the twin jumps), metric: {name} "
            f"(reference implicit Euler 0.5 ms: {h0:.3f} mm)\n"
        )
        lines = header(f"{name} mm")
        for dt in ("1 ms", "2 ms", "5 ms", "10 ms"):
            r = best_of(1, scene, "--dt", dt, *kb)
            lines.append(row(f"implicit_euler {dt}", r, h0, key))
        if not quick and key == "clearance_mm":
            for integ in ("rk4", "symplectic_euler"):
                r = best_of(1, scene, "--integrator", integ, "--dt", "50 us", *kb)
                lines.append(row(f"{integ} 50 us", r, h0, key))
        print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="fewer explicit runs, no repeats"
    )
    ap.add_argument("--plot", metavar="FILE.png", help="also write the crawl's plot")
    a = ap.parse_args()
    need_build()
    crawl(a.quick)
    if a.plot:
        plot(a.plot)
    pwm(a.quick)
    jump(a.quick)


if __name__ == "__main__":
    main()
