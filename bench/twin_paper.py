"""The paper's results against the twin: crawl distance in 10 s for BF, BG and BFG over step
intervals 0.1-1.0 s (ensembles where the crawl is chaotic), BF at 0.6 s against 260 mm under
each model reading, the Fig. 8 jump against k_bend, ABE on a 20 degree slope, and a 600 s rest.
Prints markdown (copied into docs/validation.md).

    .venv/bin/python bench/twin_paper.py [--quick]
"""

from __future__ import annotations

import argparse

from twin_common import SCENES, compile_table, need_build, run, sets

CRAWL = SCENES / "bf-crawl.toml"
JUMP = SCENES / "fig8-jump.toml"
SLOPE = SCENES / "abe-slope-20.toml"
DT = ["--dt", "5 ms"]


def crawl_sweep(quick: bool) -> None:
    steps = (
        [0.2, 0.3, 0.6, 1.0]
        if quick
        else [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    )
    n = 4 if quick else 8
    print("\n### Crawl distance in 10 s on flat ground (mm), implicit Euler 5 ms\n")
    print(
        f"Steps of 0.3 s and shorter: mean +- std [min, max] over {n} starts perturbed in ring "
        "angle (+-0.5 deg) and start time (0-20 ms). Bound: one coil pitch per step, 157/T mm.\n"
    )
    print("| step s | bound mm | BF | BG | BFG |")
    print("|---|---|---|---|---|")
    for step in steps:
        cells = []
        for pat in ("BF", "BG", "BFG"):
            try:
                table = compile_table(step, pat)
            except RuntimeError as e:
                code = (
                    e.args[0].split("[")[-1].rstrip("]")
                    if "[" in e.args[0]
                    else "refused"
                )
                cells.append(f"refused by the compiler ({code})")
                continue
            args = ["--table", str(table), "--pattern", pat, *DT]
            if step <= 0.3:
                r = run(CRAWL, *args, "--n", str(n), mode="ensemble")
                d = r["distance_mm"]
                cells.append(
                    f"{d['mean']:.0f} +- {d['std']:.0f} [{d['min']:.0f}, {d['max']:.0f}]"
                    if d
                    else "invalid"
                )
            else:
                r = run(CRAWL, *args)
                cells.append(f"{r['distance_mm']:.0f}" if r["valid"] else "invalid")
        print(f"| {step:g} | {157 / step:.0f} | " + " | ".join(cells) + " |")


def bf_readings() -> None:
    print(
        "\n### BF at 0.6 s, 10 s, against the paper's 260 mm, under each model reading\n"
    )
    print("| reading (options changed from the defaults) | distance mm | vs 260 mm |")
    print("|---|---|---|")
    cases = [
        ("defaults (docs/model.md)", []),
        (
            "F across the whole segment (coils.active = parallel)",
            ['coils.active = "parallel"'],
        ),
        (
            "literal slider B = 62.5 N, eq. (4) also for cold coils",
            ['coils.slider_limit = "62.5 N"', 'coils.cold = "hold"'],
        ),
        (
            "B = 62.5 N, cold coils recover (default cold)",
            ['coils.slider_limit = "62.5 N"'],
        ),
        (
            "cold coils slide freely, no memory (coils.cold = free)",
            ['coils.cold = "free"'],
        ),
        ("no contraction stop", ["coils.contraction_stop = false"]),
        (
            "rubber bending loss b_bend = 1e-5 N*m*s/rad",
            ['shell.b_bend = "1e-5 N*m*s/rad"'],
        ),
        ("contact onset kink (terrain.smooth = 0)", ['terrain.smooth = "0 um"']),
        ("lumped coils (fidelity)", ['options.fidelity = "lumped"']),
    ]
    for label, kv in cases:
        r = run(CRAWL, *DT, *sets(*kv))
        d = r["distance_mm"]
        cell = (
            f"{d:.1f} | {100 * (d / 260 - 1):+.1f} %" if r["valid"] else "invalid | -"
        )
        print(f"| {label} | {cell} |")


def jump_sweep(quick: bool) -> None:
    print("\n### Fig. 8 jump (A,D,E,F 4 s; +I 3 s; I 20 s; release) against k_bend\n")
    print(
        "COM rise = highest centre of mass after the pattern start minus its height at the "
        "start; clearance = highest the lowest particle gets off the ground (a jump lifts it).\n"
    )
    print("| coils | k_bend N*m/rad | reading | COM rise mm | clearance mm | valid |")
    print("|---|---|---|---|---|---|")
    rubber = [
        'coils.f_max = "150 mN"',
        'coils.d_on = "150 mN/s"',
        'coils.d_off = "150 mN/s"',
    ]
    cases = [("150 mN", 0.0015, "defaults", rubber)]
    kbs = (
        [0.0015, 0.0105, 0.0125]
        if quick
        else [0.0015, 0.005, 0.0085, 0.0105, 0.0107, 0.0125]
    )
    for kb in kbs:
        cases.append(("600 mN", kb, "defaults", []))
    for kb in [0.0105] if quick else [0.005, 0.0105, 0.0125]:
        cases.append(
            ("600 mN", kb, "coils.active = parallel", ['coils.active = "parallel"'])
        )
        cases.append(
            (
                "600 mN",
                kb,
                "literal slider (62.5 N, hold)",
                ['coils.slider_limit = "62.5 N"', 'coils.cold = "hold"'],
            )
        )
    for coils, kb, label, kv in cases:
        r = run(JUMP, *DT, *sets(f'shell.k_bend = "{kb} N*m/rad"', *kv))
        if r["valid"]:
            print(
                f"| {coils} | {kb} | {label} | {r['jump_height_mm']:.2f} | "
                f"{r['clearance_mm']:.2f} | yes |"
            )
        else:
            print(f"| {coils} | {kb} | {label} | - | - | no: {r['warnings'][0][:50]} |")


def slope(quick: bool) -> None:
    print("\n### ABE on the 20 degree slope (climb along the slope, mm; + is uphill)\n")
    print("| step s | duration s | climb mm | valid | note |")
    print("|---|---|---|---|---|")
    for step in [0.6] if quick else [0.4, 0.6, 1.0]:
        try:
            table = compile_table(step, "ABE")
        except RuntimeError as e:
            print(f"| {step:g} | - | - | - | refused: {e} |")
            continue
        for dur in ("2 s", "10 s"):
            r = run(SLOPE, "--table", str(table), "--pattern", "ABE", "--duration", dur)
            note = next((w[:70] for w in r["warnings"] if "blow-up" in w), "")
            climb = f"{r['climb_mm']:.0f}" if r["valid"] else "-"
            print(f"| {step:g} | {dur} | {climb} | {r['valid']} | {note} |")
    print(
        "\n### How steep a slope the twin climbs: ABE and BF at 0.6 s, 10 s (climb, mm)\n"
    )
    print("| slope deg | ABE | BF |")
    print("|---|---|---|")
    for deg in (0, 1, 2, 3, 4, 5, 10):
        cells = []
        for pat in ("ABE", "BF"):
            r = run(SLOPE, "--pattern", pat, *sets(f'terrain.slope = "{deg} deg"'))
            cells.append(f"{r['climb_mm']:.0f}" if r["valid"] else "invalid")
        print(f"| {deg} | " + " | ".join(cells) + " |")


def terrain() -> None:
    print("\n### BF at 0.6 s over a step 30 mm ahead and over rough ground (10 s)\n")
    print("| terrain | distance mm | COM rise mm | valid |")
    print("|---|---|---|---|")
    for h in ("1 mm", "2 mm", "2.5 mm", "3 mm", "4 mm"):
        r = run(SCENES / "bf-step.toml", *sets(f'terrain.step_height = "{h}"'))
        print(
            f"| step {h} | {r['distance_mm']:.1f} | {r['rise_mm']:.2f} | {r['valid']} |"
        )
    r = run(SCENES / "bf-rough.toml")
    print(
        f"| rough (bf-rough.toml, up to 1.5 mm every 5 mm) | {r['distance_mm']:.1f} | "
        f"{r['rise_mm']:.2f} | {r['valid']} |"
    )


def long_rest() -> None:
    print("\n### 600 s at rest (no coil driven), implicit Euler 10 ms\n")
    r10 = run(
        CRAWL,
        "--dt",
        "10 ms",
        "--duration",
        "10 s",
        "--pattern",
        "BF",
        *sets('drive.settle = "10 s"', 'coils.f_max = "0 N"'),
    )
    r = run(
        CRAWL,
        "--dt",
        "10 ms",
        "--duration",
        "600 s",
        "--pattern",
        "BF",
        *sets('drive.settle = "10 s"', 'coils.f_max = "0 N"'),
    )
    e = r["energy"]["total_mJ"]
    dx = r["com_end_mm"][0] - r10["com_end_mm"][0]
    dy = r["com_end_mm"][1] - r10["com_end_mm"][1]
    print("| quantity | value |\n|---|---|")
    print(
        f"| COM drift from t = 10 s to 600 s | {1e3 * (dx * dx + dy * dy) ** 0.5:.4f} um |"
    )
    print(
        f"| total energy: first, max, last sample | {e[0]:.6f}, {max(e):.6f}, {e[-1]:.6f} mJ |"
    )
    print(
        f"| wall time | {r['wall_s']:.2f} s for {r['sim_s']:.0f} s ({r['sim_s'] / r['wall_s']:.0f}x real time) |"
    )
    print(f"| warnings | {r['warnings']} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="fewer points and ensemble members"
    )
    a = ap.parse_args()
    need_build()
    crawl_sweep(a.quick)
    bf_readings()
    jump_sweep(a.quick)
    slope(a.quick)
    terrain()
    long_rest()


if __name__ == "__main__":
    main()
