"""Light, nutation and touch, FEM mode against the closed form (SI Eqs. 36-47): auxin
transported along the stem by tissue.AxialTransport driving the rod.

1. Every light, nutation and touch preset in both modes at D = 0. Without growth the
   transported moments are the delayed closed form, and the tip trajectories agree to
   the discretisation; with growth (U/gamma in material coordinates and the dilution,
   which the closed form leaves out) or a decaying touch (whose delay the closed form
   neglects, SI Sec. 4E) the difference is a finding, not an error.
2. Refinement (fig5-Q1-C2.5): axial elements and time step halved together; the
   difference to the closed form falls at the observed order.
3. Diffusion: the same preset at the SI's cross-sectional Peclet numbers.

Exit status 1 when a check (not a finding) exceeds its tolerance.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from _common import Check, fitted_order, parser, report, write_sections

from tropism import load_scenario, preset_names, simulate

# the transported stimuli by FEM; gravity in combined presets keeps its closed form
FEM = {"transport.model": "fem",
       "transport.fem": ["phototropism", "nutation", "thigmotropism"]}
AXIAL = ("phototropism", "nutation", "thigmotropism")
# Without growth, at the presets' resolution (dt 0.02-0.05, two axial elements per rod
# segment): second-order errors of the transport ~1e-4 L; 1e-3 L bounds them.
AGREE = 1e-3


def _presets(quick: bool) -> list[str]:
    if quick:
        return ["fig5-Q1-C2.5", "fig8a-nutation", "fig8e-s8-thigmotropism"]
    return [n for n in preset_names()
            if any(st.type in AXIAL for st in load_scenario(n).stimulus)]


def _finding(sc) -> str:
    why = []
    if sc.growth.rate or sc.growth.model == "tip":
        why.append("growth")
    if any(getattr(st, "decay", 0.0) for st in sc.stimulus):
        why.append("decaying touch")
    if any(getattr(st, "from_contact", False) for st in sc.stimulus):
        why.append("contact event")
    return ", ".join(why)


def both_modes(quick: bool) -> list[Check]:
    out = []
    for name in _presets(quick):
        sc = load_scenario(name)
        ov = {"time.end": sc.time.end / 4} if quick else {}
        t0 = time.perf_counter()
        a = simulate(load_scenario(name, ov), progress=False)
        ta = time.perf_counter() - t0
        t0 = time.perf_counter()
        b = simulate(load_scenario(name, {**ov, **FEM}), progress=False)
        tb = time.perf_counter() - t0
        d = float(np.abs(a.tip - b.tip).max() / sc.rod.length)
        why = _finding(sc)
        note = f"closed {ta:.2f} s, fem {tb:.2f} s ({tb / ta:.1f}x)"
        if why:
            out.append(Check(f"FINDING {name} ({why}): fem vs closed, max |tip| / L", d,
                             math.inf, note))
        else:
            out.append(Check(f"{name}: fem vs closed, max |tip| / L", d, AGREE, note))
    return out


def refinement(quick: bool) -> tuple[list[Check], list[str]]:
    name = "fig5-Q1-C2.5"
    base = {"time.end": 2.0, "time.output_every": 0.1}
    closed = simulate(load_scenario(name, {**base, "time.dt": 1e-3}))
    levels = [(1, 0.04), (2, 0.02), (4, 0.01)] if quick else [(1, 0.04), (2, 0.02), (4, 0.01),
                                                               (8, 0.005)]
    rows = ["| axial elements per rod segment | dt | fem vs closed, max abs(tip) |",
            "|---|---|---|"]
    diffs = []
    for refine, dt in levels:
        fem = simulate(load_scenario(name, {**base, **FEM, "transport.axial_refine": refine,
                                            "time.dt": dt}))
        d = float(np.abs(fem.tip - closed.tip).max())
        diffs.append(d)
        rows.append(f"| {refine} | {dt:g} | {d:.3e} |")
    order = fitted_order([1.0 / r for r, _ in levels], diffs)
    rows.append(f"\nobserved order (axial h and dt halved together): {order:.2f}")
    return [Check("fig5-Q1-C2.5 refinement: observed order ~2", abs(order - 2.0), 0.3,
                  f"order {order:.2f}")], rows


def diffusion(quick: bool) -> tuple[list[Check], list[str]]:
    name, a = "fig5-Q1-C2.5", 0.02
    closed = simulate(load_scenario(name))
    Ds = [1e-6, 1e-5] if quick else [1e-7, 1e-6, 1e-5, 1e-4]
    rows = ["| D | D (1.8412/a)^2 / Q | fem vs closed, max abs(tip) "
            "| final tip-light angle [deg] |", "|---|---|---|---|"]
    checks = []
    light = np.array([1.0, 1.0, 0.0])
    for D in Ds:
        fem = simulate(load_scenario(name, {**FEM, "transport.D": D}))
        d = float(np.abs(fem.tip - closed.tip).max())
        e = light - fem.tip[-1]
        ang = math.degrees(math.acos(min(1.0, float(e @ fem.R[-1, -1][:, 2])
                                         / np.linalg.norm(e))))
        rows.append(f"| {D:g} | {D * (1.8412 / a) ** 2:.3g} | {d:.3e} | {ang:.3f} |")
        checks.append(Check(f"FINDING D = {D:g}: fem vs closed, max |tip|", d, math.inf))
    return checks, rows


def main(argv=None) -> int:
    args = parser(__doc__).parse_args(argv)
    checks = both_modes(args.quick)
    c2, rows2 = refinement(args.quick)
    c3, rows3 = diffusion(args.quick)
    checks += c2 + c3
    write_sections("transport_fem", [("Refinement (fig5-Q1-C2.5, t = 2)", rows2),
                                     ("Cross-sectional diffusion (fig5-Q1-C2.5)", rows3)],
                   args.outdir)
    return report("Light, nutation and touch, FEM vs closed form", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
