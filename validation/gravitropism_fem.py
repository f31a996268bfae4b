"""Gravitropism, FEM mode against the closed form (SI Eqs. 27, 33-34): the section drift
problem driving the rod, in and out of the regime where the closed form holds.

1. Every gravitropic preset in both modes with the default tissue parameters (k/Q a
   twentieth of the source-wall distance, D = 0): tip trajectories must agree; and the
   same presets with k/Q = a/4, outside that regime: the difference is a finding.
2. Mesh refinement in that regime: the Galerkin identities Q M0 = C_in - C_out and
   Q M2 = k f2 M0 - D oint A n2 make the moments exact but for the wall term, and the
   wall term the mesh lets through (its resolved diffusivity D_res ~ k h/40 at D = 0)
   vanishes faster than any power of h: the difference falls by orders of magnitude per
   halving of h (the table gives the observed orders).
3. Out of the regime (k/Q = a/4): the FEM converges under refinement (observed order of
   the successive differences) to a response the closed form overstates: a finding.
4. Diffusion: the tip trajectory against D, relative to the closed form (a finding).

Exit status 1 when a check (not a finding) exceeds its tolerance.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from _common import Check, parser, report, write_sections

from coupling import SimulationError
from tropism import load_scenario, preset_names, simulate

# gravitropism by FEM; other stimuli of combined presets keep their closed-form laws
FEM = {"transport.model": "fem", "transport.fem": ["gravitropism"]}
# In the regime the neglected wall term is ~exp(-20) ~ 2e-9 of the response; tip
# differences accumulate it over the run: 1e-6 L bounds that with a wide margin.
AGREE = 1e-6


def _tip_diff(a, b) -> float:
    return float(np.abs(a.tip - b.tip).max() / a.scenario.rod.length)


def _timed(sc):
    t0 = time.perf_counter()
    res = simulate(sc, progress=False)
    return res, time.perf_counter() - t0


def gravitropic_presets(quick: bool) -> list[str]:
    names = [n for n in preset_names()
             if any(st.type == "gravitropism" for st in load_scenario(n).stimulus)]
    if quick:
        names = ["fig4-s2-C1", "fig9a-cucumber-control"]
    return names


def _amplification(sc, reference) -> float:
    """Tip difference / L of the closed form when its initial curvature is perturbed by
    random 1e-9: how much the run amplifies a small disturbance (a heavy growing stem near
    its buckling load does, by ~1e4 over the Fig. 7 runs)."""
    from coupling import Simulation

    sim = Simulation(sc)
    rng = np.random.default_rng(0)
    sim.state["uhat"][:, :2] += 1e-9 * rng.standard_normal((sc.rod.nodes, 2))
    return _tip_diff(reference, sim.run())


def both_modes(quick: bool) -> list[Check]:
    out = []
    for name in gravitropic_presets(quick):
        sc = load_scenario(name)
        ov = {"time.end": sc.time.end / 5} if quick else {}
        a, ta = _timed(load_scenario(name, ov))
        b, tb = _timed(load_scenario(name, {**ov, **FEM}))
        # the FEM moments carry a relative error ~1e-8 at every step (the neglected wall
        # term); a run that amplifies a 1e-9 disturbance by A may amplify that by ~100 A
        amp = _amplification(load_scenario(name, ov), a)
        tol = max(AGREE, 100.0 * amp)
        out.append(Check(f"{name}: fem vs closed form, max |tip| / L", _tip_diff(a, b), tol,
                         f"closed {ta:.2f} s, fem {tb:.2f} s ({tb / ta:.1f}x); "
                         f"1e-9 disturbance grows to {amp:.1e}"))
        # outside the regime: the transport length k/Q = a/4 (half the source-wall distance)
        out_of = {f"stimulus.{i}.Q": 4.0 / _radius(sc) for i, st in enumerate(sc.stimulus)
                  if st.type == "gravitropism"}
        try:
            c = simulate(load_scenario(name, {**ov, **FEM, **out_of}), progress=False)
            d, why = _tip_diff(a, c), "auxin reaches the wall"
        except SimulationError as err:  # a different trajectory may meet a snap-through
            d, why = math.inf, f"run stopped: {err}"
        out.append(Check(f"FINDING {name}, k/Q = a/4: fem vs closed form, max |tip| / L",
                         d, math.inf, why))
    return out


def _radius(sc) -> float:
    sec = sc.rod.section
    return min(sec.a, sec.b) if sec.shape == "ellipse" else sc.rod.radius


def refinement(quick: bool) -> tuple[list[Check], list[str]]:
    name, a = "fig4-s3-C10", 0.02
    ov = {"time.end": 0.5 if quick else 1.0}
    closed = simulate(load_scenario(name, ov))
    hs = [a / 5, a / 10, a / 20] if quick else [a / 5, a / 10, a / 20, a / 40]
    rows = ["| h | dofs | in regime: fem vs closed | k/Q = a/4: fem vs closed | "
            "k/Q = a/4: change from previous h |", "|---|---|---|---|---|"]
    checks = []
    prev, diffs, d_ins = None, [], []
    for h in hs:
        fem = simulate(load_scenario(name, {**ov, **FEM, "transport.h": h}))
        out = simulate(load_scenario(name, {**ov, **FEM, "transport.h": h,
                                            "stimulus.0.Q": 4.0 / a}))
        d_in = _tip_diff(closed, fem)
        d_out = _tip_diff(closed, out)
        step = float(np.abs(out.tip - prev.tip).max()) if prev is not None else math.nan
        if prev is not None:
            diffs.append(step)
        prev = out
        from coupling import Simulation

        dofs = Simulation(load_scenario(name, {**ov, **FEM, "transport.h": h})).growth_field
        rows.append(f"| {h:.4g} | {dofs.section.w0.size} | {d_in:.2e} | {d_out:.3e} | "
                    f"{step:.2e} |")
        d_ins.append(d_in)
    orders = np.log(np.array(d_ins[:-1]) / d_ins[1:]) / np.log(2.0)
    rows.append("\nobserved orders in the regime (successive halvings of h): "
                + ", ".join(f"{o:.1f}" for o in orders))
    checks.append(Check("in regime, default h = a/20: fem vs closed", d_ins[2], AGREE))
    checks.append(Check("in regime: the difference falls with every halving of h",
                        float(max(0.0, -orders.min())), 0.0,
                        "orders " + ", ".join(f"{o:.1f}" for o in orders)))
    if len(diffs) >= 2:
        order = float(np.polyfit(np.log(hs[1:]), np.log(diffs), 1)[0])
        rows.append(f"\nobserved order of the out-of-regime FEM under refinement: {order:.2f}")
        # a converging FEM: successive differences shrink (order > 0.5 with margin for the
        # first-order D_res limit of the wall layer at D = 0)
        checks.append(Check("out of regime: FEM converges under refinement",
                            max(0.0, 0.5 - order), 0.0,
                            f"order {order:.2f} of the successive tip differences"))
    checks.append(Check("FINDING k/Q = a/4: closed form vs FEM, max |tip| / L", d_out,
                        math.inf, "the wall term the closed form neglects"))
    return checks, rows


def diffusion(quick: bool) -> tuple[list[Check], list[str]]:
    name = "fig4-s3-C10"
    ov = {"time.end": 0.5 if quick else 1.0}
    closed = simulate(load_scenario(name, ov))
    Ds = [0.0, 1e-2, 1e-1] if quick else [0.0, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1]
    rows = ["| D | k a/D | sqrt(D/Q)/(a - r0) | fem vs closed, max abs(tip)/L |",
            "|---|---|---|---|"]
    checks = []
    for D in Ds:
        fem = simulate(load_scenario(name, {**ov, **FEM, "transport.D": D}))
        d = _tip_diff(closed, fem)
        ka_D = "inf" if D == 0 else f"{1.0 * 0.02 / D:.3g}"
        rows.append(f"| {D:g} | {ka_D} | {math.sqrt(D / 2000.0) / 0.01:.3g} | {d:.3e} |")
        checks.append(Check(f"FINDING D = {D:g}: fem vs closed, max |tip| / L", d, math.inf))
    return checks, rows


def main(argv=None) -> int:
    args = parser(__doc__).parse_args(argv)
    checks = both_modes(args.quick)
    c2, rows2 = refinement(args.quick)
    c3, rows3 = diffusion(args.quick)
    checks += c2 + c3
    write_sections("gravitropism_fem", [("Mesh refinement (fig4-s3-C10)", rows2),
                                        ("Diffusion (fig4-s3-C10)", rows3)], args.outdir)
    return report("Gravitropism, FEM vs closed form", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
