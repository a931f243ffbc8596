"""The spherical robot on the twin: work-precision of the 24 s S111 -> S-1-11 transition
(orientation and displacement error against a fine reference, per dt), and the paper's sphere
figures (climbs 6 and 10 degrees, jumps 70 and 180 mm) beside the twin's, with their
sensitivity to the estimated parameters (strip thickness, masses, stretch penalty). Prints
markdown tables (docs/validation-sphere.md).

    .venv/bin/python bench/twin_sphere.py [--quick] [--only wp|paper|slopes|jumps]
"""

from __future__ import annotations

import argparse
import math

from twin_common import SCENES, best_of, need_build, run, sets

TRANSITION = SCENES / "sphere-transition.toml"


def quat_angle_deg(a: list[float], b: list[float]) -> float:
    """Angle of the rotation between two unit quaternions (w, x, y, z)."""
    d = abs(sum(x * y for x, y in zip(a, b)))
    return math.degrees(2.0 * math.acos(min(1.0, d)))


def errors(r: dict, ref: dict) -> tuple[float, float]:
    """(displacement error %, orientation error %) of a run against the reference: the 3-D
    COM displacement error over the reference displacement, and the angle between the end
    orientations over the reference's rotation."""
    d = [x - y for x, y in zip(r["displacement_mm"], ref["displacement_mm"])]
    dn = math.sqrt(sum(x * x for x in ref["displacement_mm"]))
    e_disp = 100.0 * math.sqrt(sum(x * x for x in d)) / dn
    e_rot = (
        100.0
        * quat_angle_deg(
            r["pose_end"]["quaternion_wxyz"], ref["pose_end"]["quaternion_wxyz"]
        )
        / max(ref["rotation_deg"], 1e-9)
    )
    return e_disp, e_rot


def work_precision(quick: bool) -> None:
    # The reference is BDF2 (second order) at a quarter millisecond: implicit Euler at 0.5 ms,
    # the earlier reference, is itself 1.5 % off it in displacement.
    ref_dt = "0.5 ms" if quick else "0.25 ms"
    # Every row states its stepping: the scene's own (BDF2, adaptive, Krylov, Newton tol 10 um)
    # is the "Krylov, step_tol 100 um, Newton tol 10 um" row; the others fix dt, use the direct
    # Newton and its default tolerance 0.1 um unless set.
    fixed = [
        'options.step_tol = "0 m"',
        "options.krylov = false",
        'options.newton_tol = "1e-7 m"',
    ]
    ref = run(
        TRANSITION,
        "--dt",
        ref_dt,
        *sets(*fixed, 'options.newton_tol = "1e-9 m"', 'options.integrator = "bdf2"'),
    )
    print(
        f"\n### Transition S111 -> S-1-11, 24 s (reference: BDF2, dt {ref_dt}, "
        f"Newton tol 1 nm)\n"
    )
    print(
        f"reference: displacement {[round(x, 2) for x in ref['displacement_mm']]} mm, "
        f"rotation {ref['rotation_deg']:.2f} deg, octant {ref['octant_start']} -> "
        f"{ref['octant_end']} (three points: {ref['three_point_end']}), "
        f"CPU {ref['cpu_s']:.1f} s\n"
    )
    print(
        "| integrator, dt, Newton | displacement mm | rotation deg | octant end | "
        "disp. error % | orient. error % | CPU s | steps | factorizations | GMRES its |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    pts = ["0.5 ms", "1 ms", "2 ms", "5 ms", "10 ms", "20 ms"]
    bdf = ["2 ms", "5 ms", "10 ms", "20 ms"]
    kry = ["5 ms", "10 ms", "15 ms"]
    if quick:
        pts, bdf, kry = ["2 ms", "5 ms"], ["10 ms"], ["10 ms"]
    krylov = ["options.krylov = true"]
    # (integrator, dt, label of the Newton, extra --set lines)
    cases = [("implicit_euler", dt, "direct, reuse 20", []) for dt in pts]
    cases += [
        ("implicit_euler", "5 ms", "direct, reuse 0", ["options.jacobian_reuse = 0"])
    ]
    cases += [("bdf2", dt, "direct, reuse 20", []) for dt in bdf]
    cases += [("bdf2", dt, "Krylov", krylov) for dt in kry]
    cases += [("implicit_euler", "5 ms", "Krylov", krylov)]
    if not quick:  # adaptive steps (options.step_tol), dt the longest
        scene = [*krylov, 'options.step_tol = "100 um"', 'options.newton_tol = "10 um"']
        cases += [("bdf2", "50 ms", "Krylov, step_tol 100 um, Newton tol 10 um", scene)]
        # In the same run: without the early refusal, and at the default Newton tolerance.
        cases += [
            (
                "bdf2",
                "50 ms",
                "Krylov, step_tol 100 um, Newton tol 10 um, no early refusal",
                [*scene, "options.step_abort = false"],
            )
        ]
        cases += [
            (
                "bdf2",
                "50 ms",
                f"Krylov, step_tol {tol}",
                [*krylov, f'options.step_tol = "{tol}"'],
            )
            for tol in ["100 um", "30 um"]
        ]
        # The factor's renewal threshold, in the same run: 2 was the default before 15 Dec.
        cases += [
            (
                "bdf2",
                "50 ms",
                "Krylov (refactor 2), step_tol 100 um",
                [*krylov, 'options.step_tol = "100 um"', "options.krylov_refactor = 2"],
            )
        ]
    for integ, dt, newton, extra in cases:
        r = best_of(
            1 if quick else 2,
            TRANSITION,
            "--dt",
            dt,
            *sets(*fixed, f'options.integrator = "{integ}"', *extra),
        )
        label = f"{integ}, {dt}, {newton}"
        if not r["valid"]:
            why = next(
                (w for w in r["warnings"] if "blow" in w or "NaN" in w), "invalid"
            )
            print(
                f"| {label} | - | - | - | - | - | {r['cpu_s']:.2f} | {r['steps']} | {why[:50]} | - |"
            )
            continue
        ed, eo = errors(r, ref)
        print(
            f"| {label} | {[round(x, 1) for x in r['displacement_mm']]} | "
            f"{r['rotation_deg']:.2f} | {r['octant_end']} | {ed:.2f} | {eo:.2f} | "
            f"{r['cpu_s']:.2f} | {r['steps']} | {r['factorizations']} | "
            f"{r['krylov_iters']} |"
        )
    if not quick:
        scatter(ref, fixed, ref_dt)


def scatter(ref: dict, fixed: list[str], ref_dt: str) -> None:
    """How far a run's error moves when its setting moves a little: stick/slip turns on events
    that small differences flip, so one row's error is one draw. The scene's setting with
    step_tol and dt nudged, and the reference's own integrator at other fine steps."""
    print(
        "\n#### Scatter: the scene's setting nudged (BDF2 adaptive, Krylov, Newton tol 10 um), "
        "and the reference at other fine steps\n"
    )
    print(
        "| setting | disp. error % | orient. error % | CPU s | residual evaluations |"
    )
    print("|---|---|---|---|---|")
    rows = []
    for tol in ["90 um", "100 um", "110 um"]:
        for dt in ["40 ms", "50 ms"]:
            r = run(
                TRANSITION,
                "--dt",
                dt,
                *sets('options.step_tol = "' + tol + '"'),
            )
            ed, eo = errors(r, ref)
            rows.append((ed, eo, r["cpu_s"]))
            print(
                f"| step_tol {tol}, dt {dt} | {ed:.2f} | {eo:.2f} | {r['cpu_s']:.2f} | "
                f"{r['force_evals']} |"
            )
    med = sorted(rows)[len(rows) // 2]
    print(
        f"| **all six** | median {med[0]:.2f}, max {max(x[0] for x in rows):.2f} | "
        f"max {max(x[1] for x in rows):.2f} | median "
        f"{sorted(x[2] for x in rows)[len(rows) // 2]:.2f} | |"
    )
    for dt in ["0.2 ms", "0.3 ms", "0.5 ms"]:
        r = run(
            TRANSITION,
            "--dt",
            dt,
            *sets(
                *fixed, 'options.newton_tol = "1e-9 m"', 'options.integrator = "bdf2"'
            ),
        )
        ed, eo = errors(r, ref)
        print(
            f"| reference's integrator at {dt} (against {ref_dt}) | {ed:.2f} | {eo:.2f} | "
            f"{r['cpu_s']:.2f} | {r['force_evals']} |"
        )


# The estimated parameters and the readings around them (docs/model-sphere.md, section 2).
VARIANTS: list[tuple[str, list[str]]] = [
    ("nominal (t 0.1 mm, 5 g budget, k_stretch 1e5 N/m)", []),
    ("strip t 0.05 mm (same mass: 2x wider)", ['rings.thickness = "0.05 mm"']),
    ("strip t 0.15 mm (same mass)", ['rings.thickness = "0.15 mm"']),
    ("strip t 0.2 mm (same mass)", ['rings.thickness = "0.2 mm"']),
    (
        "strips 1.5 g (coils heavier: 3.45 g)",
        ['rings.mass = "1.5 g"', 'coils.inner_mass = "0.0479 g"'],
    ),
    (
        "strips 3.2 g (coils lighter)",
        ['rings.mass = "3.2 g"', 'coils.inner_mass = "0.0094 g"'],
    ),
    ("stretch E A / l (steel's own)", ['rings.k_stretch = "auto"']),
    ("no out-of-plane stiffness (isotropic hinge)", ["rings.out_of_plane = 0.0"]),
]

# Self-contact and hinge-normal readings (docs/model-sphere.md), for the jumps only: the hub
# size is an estimate (5 mm), without contact the fold passes through the centre, and without
# the axis term jump_b's crumple makes the hinge normal vanish.
JUMP_VARIANTS: list[tuple[str, list[str]]] = [
    ("hub radius 3 mm", ['contact.hub_radius = "3 mm"']),
    ("hub radius 8 mm", ['contact.hub_radius = "8 mm"']),
    ("hub radius 10 mm", ['contact.hub_radius = "10 mm"']),
    ("no ring-ring contact (hub only)", ["contact.rings = false"]),
    ("no self-contact", ["contact.hub = false", "contact.rings = false"]),
    # The hinge normal's body-axis term (docs/model-sphere.md, Ring bending), weight 1 nominal.
    ("hinge normal: local only (normal_axis 0)", ["rings.normal_axis = 0.0"]),
    ("hinge normal: normal_axis 0.5", ["rings.normal_axis = 0.5"]),
    ("hinge normal: normal_axis 2", ["rings.normal_axis = 2.0"]),
]


def why_invalid(r: dict) -> str:
    """The warning that stopped a run (blow-up or NaN), shortened."""
    w = next((w for w in r["warnings"] if "blow" in w or "NaN" in w), "invalid")
    return w.replace("blow-up: a particle reached", "stopped:").split(" (limit")[0]


def paper(quick: bool, parts: tuple[str, ...] = ("slopes", "jumps")) -> None:
    variants = VARIANTS[:3] if quick else VARIANTS
    if "slopes" in parts:
        slopes(variants)
    if "jumps" in parts:
        jumps(variants, quick)


def slopes(variants: list[tuple[str, list[str]]]) -> None:
    print("\n### Slopes: climb_x (Fig. 24-(b) design), 48 s (two transitions)\n")
    print("paper (hardware): the sphere climbs 6 and 10 degree slopes.\n")
    print(
        "| reading | slope | climb mm (along the slope) | rise mm | octant end | CPU s | notes |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, extra in variants:
        for deg in (6, 10):
            r = run(SCENES / f"sphere-slope-{deg}.toml", *sets(*extra))
            if not r["valid"]:
                print(
                    f"| {name} | {deg} deg | - | - | - | {r['cpu_s']:.1f} | invalid |"
                )
                continue
            note = "; ".join(w[:40] for w in r["warnings"])
            print(
                f"| {name} | {deg} deg | {r['climb_mm']:+.1f} | {r['rise_mm']:+.1f} | "
                f"{r['octant_end']} | {r['cpu_s']:.1f} | {note} |"
            )


def jumps(variants: list[tuple[str, list[str]]], quick: bool) -> None:
    print("\n### Jumps: jump_a (Fig. 27-(a)) and jump_b (Fig. 27-(b)), from S11-1\n")
    print("paper (hardware): 70 mm (jump_a) and 180 mm (jump_b).\n")
    print(
        "| reading | pattern | jump height mm (COM rise) | clearance mm | horizontal mm | "
        "closest to centre mm | CPU s | notes |"
    )
    print("|---|---|---|---|---|---|---|---|")
    jv = variants + (JUMP_VARIANTS[:1] if quick else JUMP_VARIANTS)
    for name, extra in jv:
        for sc in ("a", "b"):
            scene = SCENES / f"sphere-jump-{sc}.toml"
            r = run(scene, *sets(*extra))
            note = ""
            if not r["valid"]:
                # A stopped run at the scenes' 2 ms is retried at 1 ms: a reading that runs
                # there is step-limited, one that stops again is not (the row says which).
                note = f"at 2 ms {why_invalid(r)}; dt 1 ms"
                cpu = r["cpu_s"]
                r = run(scene, "--dt", "1 ms", *sets(*extra))
                r["cpu_s"] += cpu
            hub = r.get("min_hub_distance_mm")
            hub_s = f"{hub:.1f}" if hub is not None else "-"
            if not r["valid"]:
                print(
                    f"| {name} | jump_{sc} | - | - | - | {hub_s} | {r['cpu_s']:.1f} | "
                    f"{note}: {why_invalid(r)} |"
                )
                continue
            print(
                f"| {name} | jump_{sc} | {r['jump_height_mm']:.1f} | {r['clearance_mm']:.1f} | "
                f"{r['horizontal_mm']:.1f} | {hub_s} | {r['cpu_s']:.1f} | {note} |"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer points (about 1 min)")
    ap.add_argument(
        "--only",
        choices=["wp", "paper", "slopes", "jumps"],
        help="one part only (paper: slopes and jumps)",
    )
    a = ap.parse_args()
    need_build()
    if a.only in (None, "wp"):
        work_precision(a.quick)
    if a.only in (None, "paper", "slopes", "jumps"):
        paper(a.quick, ("slopes", "jumps") if a.only in (None, "paper") else (a.only,))


if __name__ == "__main__":
    main()
