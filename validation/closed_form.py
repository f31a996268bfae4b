"""Closed-form laws (SI Secs. 1, 4, 5, 7, 8): the rod and the time loop against exact answers.

Checks: the exact helix for constant curvature; the fourth-order frame integrator on an
Euler spiral; thigmotropism's kappa = C exp(-QS/U) t and tau = omega/U (SI Eqs. 59-60)
read off the computed centreline; the sine law with autotropism reaching
theta = arcsin(tanh(CS/xi)); a stem turning its tip to a fixed light; nutation in the
fast-transport limit (SI Sec. 7C); the fitted temporal orders of forward Euler and Heun.
Exit status 1 when any error exceeds its tolerance.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from _common import Check, angle_between, fitted_order, parser, report

from rod import FrameIntegrator, frenet
from tropism import load_scenario, simulate
from tropism.analytical.laws import clothoid, helix, sine_law_steady_angle


def check_helix() -> Check:
    S = np.linspace(0, 2, 201)
    u = (2.0, -1.0, 0.7)
    shape = FrameIntegrator(S)(np.tile(u, (S.size, 1)), 1.1)
    r, _ = helix(S, u, 1.1)
    return Check("helix, constant u: max |r - r_exact|", float(np.abs(shape.r - r).max()),
                 1e-10, "round-off only (exact SE(3) exponential)")


def check_clothoid(quick: bool) -> Check:
    ns = np.array([11, 21, 41] if quick else [11, 21, 41, 81, 161])
    errs = []
    for n in ns:
        S = np.linspace(0, 1, n)
        u = np.zeros((n, 3))
        u[:, 1] = 6.0 * S
        errs.append(np.linalg.norm(FrameIntegrator(S)(u).r[-1] - clothoid(S, 6.0)[-1]))
    p = -fitted_order(ns - 1.0, errs)
    return Check("Euler spiral: fitted order of the Magnus-4 frames", abs(p - 4), 0.2,
                 f"order {p:.3f}, expected 4")


def check_thigmotropism() -> list[Check]:
    C, Q, U, w, t = 10.0, 3.0, 1.0, 2.0, 0.5
    sc = load_scenario({"time": {"end": t, "dt": 0.05}, "rod": {"nodes": 801},
                        "stimulus": [{"type": "thigmotropism", "C": C, "U": U, "Q": Q,
                                      "omega": w, "angle": math.pi / 2}]})
    res = simulate(sc)
    kappa, tau = frenet(res.S, res.u[-1])
    exact = C * np.exp(-Q * res.S / U) * t
    r, h = res.r[-1], res.S[1] - res.S[0]
    d1 = np.gradient(r, h, axis=0, edge_order=2)
    d2 = np.gradient(d1, h, axis=0, edge_order=2)
    d3 = np.gradient(d2, h, axis=0, edge_order=2)
    c12 = np.cross(d1, d2)
    inner = slice(10, -10)
    k_geo = np.linalg.norm(d2, axis=1)[inner]
    t_geo = (np.einsum("ij,ij->i", c12, d3) / np.einsum("ij,ij->i", c12, c12))[inner]
    return [
        Check("thigmotropism Eq. 59: kappa(u) vs C e^{-QS/U} t", float(np.abs(kappa - exact).max()),
              1e-9, "Heun is exact for a rate linear in t"),
        Check("thigmotropism Eq. 59: |r''| vs kappa (rel.)",
              float(np.abs(k_geo / exact[inner] - 1).max()), 1e-3, "FD on r(s), h = 1/800"),
        Check("thigmotropism Eq. 60: geometric torsion vs omega/U (rel.)",
              float(np.abs(t_geo - w / U).max() / (w / U)), 1e-3, "FD on r(s), h = 1/800"),
    ]


def check_sine_law() -> Check:
    C, xi = 1.0, 1.0
    sc = load_scenario({"time": {"end": 40.0, "dt": 0.05},
                        "rod": {"nodes": 101, "base": {"d3": [1.0, 0, 0], "d1": [0, 1.0, 0]}},
                        "growth": {"autotropism": xi}, "mechanics": {"gravity": [0, -1.0, 0]},
                        "stimulus": [{"type": "gravitropism", "C": C}]})
    res = simulate(sc)
    d3 = res.R[-1][:, :, 2]
    theta = np.arctan2(d3[:, 1], d3[:, 0])
    err = float(np.abs(theta - sine_law_steady_angle(res.S, C, xi)).max())
    return Check("sine law + autotropism: theta vs arcsin(tanh(CS/xi))", err, 1e-7,
                 "steady state at xi t = 40")


def check_light(quick: bool) -> Check:
    res = simulate(load_scenario("fig5-Q1-C2.5", {"time.end": 20.0 if quick else 30.0}))
    ang = angle_between(np.array([1.0, 1.0, 0.0]) - res.tip[-1], res.R[-1, -1][:, 2])
    return Check("fixed light (Fig. 5, Q=1, C=2.5): tip-to-light angle [rad]", ang,
                 1e-4 if quick else 1e-5, "exponential approach to e.d1 = 0")


def check_nutation_limit() -> Check:
    C, w, t = 1.5, 2.0, 3.0
    res = simulate(load_scenario({"time": {"end": t, "dt": 1e-3},
                                  "stimulus": [{"type": "nutation", "C": C, "U": 1e9,
                                                "omega": w}]}))
    exact = np.array([C * (1 - math.cos(w * t)) / w, -C * math.sin(w * t) / w])
    err = float(np.abs(res.uhat[-1][:, :2] - exact).max())
    return Check("nutation, U -> inf (SI Sec. 7C): uhat vs C(1-cos wt, -sin wt)/w", err, 1e-6,
                 "Heun O(dt^2), dt = 1e-3")


def check_orders(quick: bool) -> list[Check]:
    out = []
    cases = [("fig4-s3-C10", {"time.end": 1.0})]
    if not quick:
        cases.append(("fig5-Q1-C2.5", {"time.end": 2.0}))
    dts = np.array([0.025, 0.0125, 0.00625, 0.003125])
    for name, ov in cases:
        ov = {**ov, "rod.nodes": 41, "time.output_every": ov["time.end"]}
        ref = simulate(load_scenario(name, {**ov, "time.dt": dts[-1] / 32})).tip[-1]
        for scheme, order in (("euler", 1), ("heun", 2)):
            errs = [np.linalg.norm(simulate(load_scenario(
                name, {**ov, "time.scheme": scheme, "time.dt": dt})).tip[-1] - ref) for dt in dts]
            p = fitted_order(dts, errs)
            out.append(Check(f"{name}: fitted temporal order, {scheme}", abs(p - order), 0.2,
                             f"order {p:.3f}, expected {order}"))
    return out


def main(argv=None) -> int:
    args = parser(__doc__).parse_args(argv)
    checks = [check_helix(), check_clothoid(args.quick), *check_thigmotropism(),
              check_sine_law(), check_light(args.quick), check_nutation_limit(),
              *check_orders(args.quick)]
    return report("Closed-form laws", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
