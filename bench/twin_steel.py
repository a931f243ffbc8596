"""The spring-steel ring (paper section 4.3) on the twin: its parameters derived from the strip's
material and size, the Fig. 8 and Fig. 19 jumps beside the hardware's 160 mm and 300 mm, their
sensitivity to every estimated parameter, and the work-precision of the stretch treatments
(options.stretch = spring | constraint) per integrator and step. Prints markdown (copied into
docs/validation-steel.md).

    .venv/bin/python bench/twin_steel.py [--quick] [--only params|paper|sens|ei|ens|wp] [--slow]

--slow adds the explicit integrators with the stiff steel spring (dt about 2 us: minutes).
"""

from __future__ import annotations

import argparse
import math
import resource
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from twin_common import SCENES, need_build, run, sets

FIG8 = SCENES / "steel-fig8.toml"
FIG19 = SCENES / "steel-fig19.toml"
# Hardware results of the paper (section 4.3) and when coil I is switched off (pattern time):
# Fig. 8 steps 4, 3, 20 s; Fig. 19 steps 4, 3, 15, 3 s, then C and G held 1 s more.
SCENE_INFO = {
    "fig8": (FIG8, 160.0, 27.0, "jump_fig8"),
    "fig19": (FIG19, 300.0, 25.0, "jump_fig19"),
}
AIRBORNE = (
    1e-4  # m: the lowest shell particle this far above the ground counts as airborne
)
TMP = Path(tempfile.gettempdir()) / "twin_steel"


@dataclass(frozen=True)
class Steel:
    """The ring as built: strip, coils, masses (docs/model-steel.md). SI units."""

    E: float = 200e9  # Pa, spring steel (carbon or 301 stainless: 193-210 GPa)
    rho: float = 7850.0  # kg/m^3
    t: float = 0.1e-3  # m, strip thickness
    w: float = 8e-3  # m, strip width
    R: float = 0.045  # m, ring radius (90 mm diameter)
    n: int = 32  # shell particles (the paper's discretisation)
    loss: float = 1e-3  # loss factor of the strip's axial vibration (b_stretch)
    ends: float = (
        0.37e-3  # kg on the shell besides the strip: crimps, coil ends, coil I
    )
    wire: float = (
        0.086e-3  # kg, wire of one 45 mm BMX200 coil (2/3 on its 2 inner particles)
    )
    centre: float = 0.33e-3  # kg: hub, 8 crimps, 8 coil ends
    coil_scale: float = (
        (0.2 / 0.1) ** 2 * 20.0 / 45.0
    )  # BMX100 -> BMX200 passive k, b, c
    slider: float = 0.25  # N: 62.5 mN scaled with the force (x4)

    @property
    def seg(self) -> float:  # m, chord between neighbouring shell particles
        return 2 * self.R * math.sin(math.pi / self.n)

    @property
    def strip_mass(self) -> float:
        return self.rho * self.t * self.w * 2 * math.pi * self.R

    @property
    def EI(self) -> float:
        return self.E * self.w * self.t**3 / 12

    @property
    def k_bend(self) -> float:  # N*m/rad per joint: E I / l
        return self.EI / self.seg

    @property
    def k_stretch(self) -> float:  # N/m per edge: E A / l
        return self.E * self.w * self.t / self.seg

    @property
    def b_stretch(
        self,
    ) -> float:  # N*s/m: loss * k / omega, omega the edge's axial frequency
        m = (self.strip_mass + self.ends) / self.n
        return self.loss * self.k_stretch / math.sqrt(2 * self.k_stretch / m)

    @property
    def inner(self) -> float:
        return self.wire / 3

    @property
    def total_mass(self) -> float:  # 16 spoke + 2 chord inner particles
        return self.strip_mass + self.ends + 18 * self.inner + self.centre

    def overrides(self) -> list[str]:
        k = 50.0 * self.coil_scale
        return sets(
            f"shell.particles = {self.n}",
            f'shell.radius = "{1e3 * self.R:.6g} mm"',
            f'shell.mass = "{1e3 * (self.strip_mass + self.ends):.6g} g"',
            f'shell.k_stretch = "{self.k_stretch:.6g} N/m"',
            f'shell.b_stretch = "{self.b_stretch:.6g} N*s/m"',
            f'shell.k_bend = "{self.k_bend:.6g} N*m/rad"',
            f'coils.inner_mass = "{1e3 * self.inner:.6g} g"',
            f'coils.centre_mass = "{1e3 * self.centre:.6g} g"',
            f'coils.k = "{k:.6g} N/m"',
            f'coils.k_memory = "{k:.6g} N/m"',
            f'coils.b = "{0.1 * self.coil_scale:.6g} N*s/m"',
            f'coils.c = "{10.0 * self.coil_scale:.6g} N*s/m"',
            f'coils.slider_limit = "{1e3 * self.slider:.6g} mN"',
        )


NOMINAL = Steel()


def masses(p: Steel, particles: int) -> np.ndarray:
    """Per-particle masses in the trajectory's order: shell, centre, inner coil particles."""
    m = np.full(particles, p.inner)
    m[: p.n] = (p.strip_mass + p.ends) / p.n
    m[p.n] = p.centre
    return m


def jump_metrics(traj: Path, p: Steel, settle: float, release: float) -> dict:
    """From the trajectory: the jump after coil I's release and the largest hop of the run."""
    a = np.load(traj)
    t = a[:, 0] - settle
    xy = a[:, 1:].reshape(len(a), -1, 2)
    m = masses(p, xy.shape[1])
    com = (xy * m[None, :, None]).sum(1) / m.sum()
    low = xy[:, : p.n, 1].min(1)  # flat ground at y = 0
    rest_y = com[-1, 1]  # round again and at rest at the end
    win = t >= release - 1e-9
    air = low > AIRBORNE

    def flights(mask: np.ndarray) -> list[tuple[int, int]]:
        out, k = [], 0
        idx = np.flatnonzero(mask)
        while k < len(idx):
            j = k
            while j + 1 < len(idx) and idx[j + 1] == idx[j] + 1:
                j += 1
            out.append((idx[k], idx[j]))
            k = j + 1
        return out

    def longest(mask: np.ndarray) -> float:
        best = 0.0
        for i0, i1 in flights(mask):
            best = max(
                best, abs(com[min(i1 + 1, len(t) - 1), 0] - com[max(i0 - 1, 0), 0])
            )
        return 1e3 * best

    return {
        "rel_clear": 1e3 * max(0.0, low[win].max()),
        "rel_apex": 1e3 * max(0.0, com[win, 1].max() - rest_y),
        "rel_flight": longest(air & win),
        "run_clear": 1e3 * max(0.0, low[t >= 0].max()),
        "run_apex": 1e3 * max(0.0, com[t >= 0, 1].max() - rest_y),
        "run_flight": longest(air & (t >= 0)),
        "apex_t": float(t[t >= 0][np.argmax(com[t >= 0, 1])]),
        "travel": 1e3 * abs(com[-1, 0] - com[np.searchsorted(t, 0.0), 0]),
    }


def simulate(
    name: str, p: Steel, *extra: str, tag: str = "", settle: float = 1.0
) -> tuple[dict, dict]:
    scene, _, release, _ = SCENE_INFO[name]
    TMP.mkdir(parents=True, exist_ok=True)
    traj = TMP / f"{name}-{abs(hash((p, extra, tag)))}.npy"
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = run(
        scene,
        *p.overrides(),
        *sets('options.traj_interval = "2 ms"'),
        *extra,
        "--traj",
        str(traj),
    )
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    r["cpu_s"] = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    try:
        return r, (jump_metrics(traj, p, settle, release) if r["valid"] else {})
    finally:
        traj.unlink(missing_ok=True)


def params() -> None:
    p = NOMINAL
    print("\n### Parameters from the strip (docs/model-steel.md)\n")
    print("| quantity | value |")
    print("|---|---|")
    rows = [
        (
            "strip",
            f"{1e3 * p.t:g} mm x {1e3 * p.w:g} mm, E {p.E / 1e9:g} GPa, rho {p.rho:g} kg/m^3",
        ),
        ("joint spacing l (chord, 32 joints on R 45 mm)", f"{1e3 * p.seg:.4f} mm"),
        ("strip mass", f"{1e3 * p.strip_mass:.3f} g"),
        ("E I", f"{p.EI:.4g} N*m^2"),
        ("k_bend = E I / l", f"{p.k_bend:.5g} N*m/rad"),
        ("k_stretch = E A / l", f"{p.k_stretch:.4g} N/m"),
        ("b_stretch (loss 1e-3)", f"{p.b_stretch:.3g} N*s/m"),
        (
            "shell mass in the model (strip + ends)",
            f"{1e3 * (p.strip_mass + p.ends):.3f} g",
        ),
        ("inner coil particle", f"{1e3 * p.inner:.4f} g"),
        ("whole robot in the model", f"{1e3 * p.total_mass:.3f} g (paper: 3 g)"),
        (
            f"coil k, b, c (x{p.coil_scale:.3f} of BMX100)",
            f"{50 * p.coil_scale:.1f} N/m, {0.1 * p.coil_scale:.3f} N*s/m, {10 * p.coil_scale:.1f} N*s/m",
        ),
    ]
    for a, b in rows:
        print(f"| {a} | {b} |")
    # Static check: how far 600 mN deforms the ring (linear theory for a diametral pair:
    # change of diameter 0.149 P R^3 / EI) against the coils' 45 mm length.
    d = 0.149 * 0.6 * p.R**3 / p.EI
    print(
        f"\nA 600 mN diametral pair would shorten the diameter by {1e3 * d:.1f} mm in linear "
        f"theory (0.149 P R^3 / E I), {100 * d / (2 * p.R):.0f} % of it."
    )
    for name in ("fig8", "fig19"):
        r = run(SCENE_INFO[name][0], "--duration", "0.001 s")
        print(
            f"\n`{SCENE_INFO[name][0].name}`: {r['particles']} particles, {r['coils']} coils; "
            "its [shell]/[coils] numbers are the rounded values of this table."
        )


def fmt_metrics(j: dict) -> str:
    if not j:
        return "invalid | | | | | |"
    return (
        f"{j['rel_clear']:.1f} | {j['rel_apex']:.1f} | {j['rel_flight']:.1f} | "
        f"{j['run_clear']:.1f} | {j['run_apex']:.1f} at {j['apex_t']:.1f} s | {j['travel']:.1f}"
    )


HEAD = (
    "| case | after I's release: clearance mm | apex mm | flight mm | whole run: clearance mm "
    "| apex mm (pattern time) | COM travel mm | CPU s |\n|---|---|---|---|---|---|---|---|"
)


def paper() -> None:
    print(
        "\n### The jumps beside the hardware (implicit Euler 1 ms, stretch = spring)\n\n"
        "clearance: highest the lowest shell point gets off the ground; apex: highest centre of "
        "mass above the round ring's rest height; flight: horizontal COM travel while airborne "
        f"(lowest point > {1e3 * AIRBORNE:g} mm); COM travel: start to end of the run.\n"
    )
    print(
        "| scene | paper (hardware) | after I's release: clearance mm | apex mm | flight mm "
        "| whole run: clearance mm | apex mm (pattern time) | COM travel mm |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, (_, hw, _, pat) in SCENE_INFO.items():
        _, j = simulate(name, NOMINAL)
        print(f"| {pat} | {hw:.0f} mm | " + fmt_metrics(j) + " |")


def sensitivity(quick: bool) -> None:
    p = NOMINAL
    cases: list[tuple[str, Steel, list[str]]] = [
        ("nominal (0.1 x 8 mm)", p, []),
        ("t 0.08 mm (-20 %)", replace(p, t=0.08e-3), []),
        ("t 0.12 mm (+20 %)", replace(p, t=0.12e-3), []),
        ("t 0.05 mm x 16 mm (same mass)", replace(p, t=0.05e-3, w=16e-3), []),
        ("t 0.15 mm x 5.3 mm (same mass)", replace(p, t=0.15e-3, w=5.33e-3), []),
        ("t 0.2 mm x 4 mm (same mass)", replace(p, t=0.2e-3, w=4e-3), []),
        ("w 6 mm", replace(p, w=6e-3), []),
        ("w 10 mm", replace(p, w=10e-3), []),
        ("E 193 GPa (301 stainless)", replace(p, E=193e9), []),
        ("coil wire mass x0.5", replace(p, wire=0.043e-3), []),
        ("coil wire mass x2", replace(p, wire=0.172e-3), []),
        ("centre mass x0.5", replace(p, centre=0.165e-3), []),
        ("centre mass x2", replace(p, centre=0.66e-3), []),
        ("coil k, b, c unscaled (BMX100 values)", replace(p, coil_scale=1.0), []),
        ("slider 62.5 mN (rubber reading)", replace(p, slider=0.0625), []),
        (
            "slider 62.5 N (literal), cold = hold",
            replace(p, slider=62.5),
            sets('coils.cold = "hold"'),
        ),
        (
            "F across the whole segment (coils.active = parallel)",
            p,
            sets('coils.active = "parallel"'),
        ),
        (
            "bending loss b_bend 1e-5 N*m*s/rad",
            p,
            sets('shell.b_bend = "1e-5 N*m*s/rad"'),
        ),
        (
            "64 shell particles (k_bend, k_stretch per joint recomputed)",
            replace(p, n=64),
            [],
        ),
        ("stretch = constraint", p, sets('options.stretch = "constraint"')),
    ]
    if quick:
        cases = cases[:3] + cases[-2:]
    for name, (_, hw, _, pat) in SCENE_INFO.items():
        print(f"\n### Sensitivity, {pat} (hardware {hw:.0f} mm), implicit Euler 1 ms\n")
        print(HEAD)
        for label, q, extra in cases:
            r, j = simulate(name, q, *extra)
            print(f"| {label} | " + fmt_metrics(j) + f" | {r['cpu_s']:.2f} |")


def stiffness_sweep(quick: bool) -> None:
    """Jump against the strip's bending stiffness E I (E scaled, mass unchanged)."""
    factors = (
        [0.8, 0.9, 0.95, 1.0, 1.05, 1.1]
        if quick
        else [
            0.5,
            0.6,
            0.7,
            0.8,
            0.85,
            0.9,
            0.93,
            0.95,
            0.97,
            1.0,
            1.03,
            1.05,
            1.1,
            1.2,
            1.3,
            1.5,
        ]
    )
    for name, (_, hw, _, pat) in SCENE_INFO.items():
        print(
            f"\n### {pat} against E I (E scaled from 200 GPa, mass unchanged; nominal E I = "
            f"{NOMINAL.EI:.3g} N*m^2, k_bend {NOMINAL.k_bend:.4f} N*m/rad), implicit Euler 1 ms\n"
        )
        print(HEAD.replace("| case |", "| E I factor (k_bend N*m/rad) |"))
        for f in factors:
            q = replace(NOMINAL, E=NOMINAL.E * f)
            r, j = simulate(name, q)
            print(
                f"| {f:g} ({q.k_bend:.4f}) | "
                + fmt_metrics(j)
                + f" | {r['cpu_s']:.2f} |"
            )


def ensembles(quick: bool) -> None:
    """Perturbed starts (ring angle +-0.5 deg, settle 1.00-1.02 s) near the stiffness cliff."""
    n = 4 if quick else 6
    for name, (_, hw, _, pat) in SCENE_INFO.items():
        print(
            f"\n### {pat}: {n} perturbed starts per stiffness (ring angle +-0.5 deg, settle "
            "1.00-1.02 s), implicit Euler 1 ms, spring\n"
        )
        print(
            "| E I factor | jumps after I's release (clearance > 20 mm) | clearance after release mm "
            "(min / median / max) | whole-run clearance mm (min / median / max) | when (pattern s) |"
        )
        print("|---|---|---|---|---|")
        for f in (0.9, 0.95, 1.0, 1.05):
            q = replace(NOMINAL, E=NOMINAL.E * f)
            rel, run_, when = [], [], []
            for k in range(n):
                u = 2.0 * k / (n - 1) - 1.0
                w = 2.0 * ((k * 7) % n) / (n - 1) - 1.0
                settle = 1.0 + 0.5 * (w + 1.0) * 0.02
                _, j = simulate(
                    name,
                    q,
                    *sets(
                        f'init.angle = "{0.5 * u:.6g} deg"',
                        f'drive.settle = "{settle:.6g} s"',
                    ),
                    settle=settle,
                )
                if j:
                    rel.append(j["rel_clear"])
                    run_.append(j["run_clear"])
                    when.append(j["apex_t"])
            njump = sum(c > 20.0 for c in rel)

            def mmm(v: list[float]) -> str:
                return (
                    f"{min(v):.0f} / {float(np.median(v)):.0f} / {max(v):.0f}"
                    if v
                    else "-"
                )

            print(
                f"| {f:g} | {njump} of {len(rel)} | {mmm(rel)} | {mmm(run_)} | "
                f"{min(when):.1f}-{max(when):.1f} |"
            )


def work_precision(quick: bool, slow: bool) -> None:
    """Error of the jump metrics against a converged reference, per integrator, stretch, dt.
    Cost is the twin's CPU time (the machine is shared: wall times swing with its load)."""
    cases: list[tuple[str, str, str]] = []
    for st in ("spring", "constraint"):
        for dt in ("0.25 ms", "0.5 ms", "1 ms", "2 ms", "5 ms"):
            cases.append(("implicit_euler", st, dt))
    for dt in ("20 us", "40 us"):
        cases.append(("symplectic_euler", "constraint", dt))
    cases.append(("rk4", "constraint", "40 us"))
    cases.append(("symplectic_euler", "spring", "20 us"))  # beyond its stability limit
    if slow:
        cases.append(("symplectic_euler", "spring", "2 us"))
    if quick:
        cases = [c for c in cases if c[2] in ("1 ms", "20 us")]
    scenes = [
        (
            "steel-fig8, nominal: the hop as A, D, E, F let go (whole run)",
            "fig8",
            NOMINAL,
            "run",
        ),
        (
            "steel-fig8, E 193 GPa: the jump after I's release",
            "fig8",
            replace(NOMINAL, E=193e9),
            "rel",
        ),
    ]
    if quick:
        scenes = scenes[1:]
    for title, name, p, win in scenes:
        ka, kc = f"{win}_apex", f"{win}_clear"
        ref_r, ref = simulate(
            name, p, "--dt", "0.1 ms", *sets('options.newton_tol = "1e-9 m"'), tag="ref"
        )
        stretch = sets('options.stretch = "constraint"')
        x_r, x = simulate(
            name,
            p,
            "--integrator",
            "symplectic_euler",
            "--dt",
            "10 us",
            *stretch,
            tag="x",
        )
        print(
            f"\n### Work-precision, {title}\n\nReference: implicit Euler, spring, 0.1 ms, Newton "
            f"tolerance 1 nm: apex {ref[ka]:.3f} mm, clearance {ref[kc]:.3f} mm "
            f"({ref_r['cpu_s']:.1f} s CPU). The last row (symplectic Euler + constraint, 10 us) "
            "is the independent cross-check.\n"
        )
        print(
            "| integrator | stretch | dt | apex mm | apex error % | clearance mm | clearance error % "
            "| CPU s | wall s | steps | Newton iters | notes |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for integ, st, dt in [*cases, ("symplectic_euler", "constraint", "10 us")]:
            if dt == "10 us":
                r, j = x_r, x
            else:
                r, j = simulate(
                    name,
                    p,
                    "--integrator",
                    integ,
                    "--dt",
                    dt,
                    *sets(f'options.stretch = "{st}"'),
                )
            note = "; ".join(w[:70] for w in r["warnings"] if "Newton" not in w)
            cost = f"{r['cpu_s']:.2f} | {r['wall_s']:.2f} | {r['steps']} | {r['newton_iters']}"
            if not j:
                print(f"| {integ} | {st} | {dt} | - | - | - | - | {cost} | {note} |")
                continue
            ea = 100 * (j[ka] - ref[ka]) / ref[ka]
            ec = 100 * (j[kc] - ref[kc]) / ref[kc]
            print(
                f"| {integ} | {st} | {dt} | {j[ka]:.3f} | {ea:+.2f} | {j[kc]:.3f} | {ec:+.2f} "
                f"| {cost} | {note} |"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer cases")
    ap.add_argument("--only", choices=("params", "paper", "sens", "ei", "ens", "wp"))
    ap.add_argument(
        "--slow", action="store_true", help="explicit + stiff spring at 2 us too"
    )
    a = ap.parse_args()
    need_build()
    if a.only in (None, "params"):
        params()
    if a.only in (None, "paper"):
        paper()
    if a.only in (None, "sens"):
        sensitivity(a.quick)
    if a.only in (None, "ei"):
        stiffness_sweep(a.quick)
    if a.only in (None, "ens"):
        ensembles(a.quick)
    if a.only in (None, "wp"):
        work_precision(a.quick, a.slow)


if __name__ == "__main__":
    main()
