"""Cross-section drift (SI Eqs. 14, 16-17, 24, 27-32): FEM against exact and closed forms.

Checks: area and second moments of disk and ellipse (O(h^2) polygon error); uniform and
linear growth through the moment vectors; the moment identities of SI Eq. 27 with a no-flux
wall (to round-off); the radial Bessel solution without drift (aligned ring O(h^2), ring
cutting elements O(h^1.5) in the worst case); a manufactured solution (L2 O(h^2), H1 O(h));
the D = 0 result against the D -> 0+ limit computed by characteristics, and D > 0 results
approaching it linearly in D; the Boltzmann limit Q -> 0 with P1 (order 2) and curved P2
(order 4); the closed form M2 = k f2 (C_in - C_out)/Q^2 where transport
and diffusion lengths are short; the interpolated response to f against direct solves.

Findings (printed, not checks): the regime map of the closed form's relative error over
k/(Q a) and k a/D (table and PNG), the interpolation error of the fields.
Exit status 1 when any error exceeds its tolerance.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
from _common import Check, fitted_order, parser, report
from skfem import Basis, ElementTriP1, Functional, LinearForm

from tissue import (
    DriftOperator,
    DriftParams,
    DriftResponse,
    disk,
    ellipse,
    from_triangles,
    solve_drift,
    wall_layer,
)
from tropism.analytical.tissue import (
    disk_geometry,
    drift_disk_f0,
    drift_disk_limit_D0,
    ellipse_geometry,
    manufactured_drift,
)

RATE_TOL = 0.2


def l2_error(s, A, exact) -> float:
    bq = Basis(s.mesh, ElementTriP1(), intorder=4)
    return math.sqrt(Functional(lambda w: (w["A"] - exact(w.x)) ** 2)
                     .assemble(bq, A=bq.interpolate(A)))


# --------------------------------------------------------------------------- checks


def check_geometry(quick: bool) -> list[Check]:
    hs = np.array([0.2, 0.1, 0.05] if quick else [0.2, 0.1, 0.05, 0.025])
    out = []
    for name, make, ex in (("disk a=1.3", lambda h: disk(1.3, h), disk_geometry(1.3)),
                           ("ellipse 1 x 0.6", lambda h: ellipse(1.0, 0.6, h),
                            ellipse_geometry(1.0, 0.6))):
        secs = [make(h) for h in hs]
        for key in ("area", "I1", "I2"):
            err = [abs(getattr(s, key) - ex[key]) / ex[key] for s in secs]
            p = fitted_order(hs, err)
            out.append(Check(f"{name}: {key} fitted order (polygon)", abs(p - 2), RATE_TOL,
                             f"order {p:.2f}, rel. err {err[-1]:.1e} at h={hs[-1]}"))
    return out


def check_growth_moments() -> Check:
    worst = 0.0
    for s in (disk(0.02, 0.002), ellipse(1.0, 0.6, 0.1, ring=0.3)):
        c0, c1, c2 = 0.3, -1.7, 2.9
        g = c0 + c1 * s.x1 + c2 * s.x2
        worst = max(worst, abs((s.w2 @ g) / s.I1 - c2) / abs(c2),
                    abs(-(s.w1 @ g) / s.I2 + c1) / abs(c1),
                    abs((s.w0 @ g) / s.area - c0) / c0,
                    abs(s.w2 @ np.full(s.n_dofs, c0)) / s.I1 * math.sqrt(s.area))
    return Check("g = c0 + c1 x1 + c2 x2: uhat1 = c2, uhat2 = -c1, gbar = c0 (SI Eqs. 16-17)",
                 worst, 1e-12, "exact on the P1 space; uniform g: no curvature")


def check_identities() -> Check:
    base = ellipse(1.0, 0.6, 0.1)
    rng = np.random.default_rng(7)
    p = np.stack([base.x1, base.x2], axis=1)
    inner = np.setdiff1d(np.arange(base.n_dofs), base.mesh.boundary_nodes())
    p[inner] += 0.015 * rng.standard_normal((inner.size, 2))
    cases = [(disk(1.0, 0.05, ring=0.7, wall_layer=0.005), 0.7, 0.01),
             (disk(1.0, 0.05), 0.7, 0.0), (ellipse(1.0, 0.5, 0.05, ring=0.3), 0.3, 0.0),
             (from_triangles(p, base.mesh.t.T), 0.35, 1.0)]
    worst = 0.0
    for s, r0, D in cases:
        prm = DriftParams(k=1.3, Q=0.8, r0=r0, C_in=2.0, C_out=0.7, D=D)
        op = DriftOperator(s, prm)
        f = np.array([0.6, -0.7])
        sol = op.solve(f)
        xS = np.array([op.load @ s.x1, op.load @ s.x2])
        r = [prm.Q * sol.M0 - (prm.C_in - prm.C_out),
             *(prm.Q * np.array([sol.M1, sol.M2]) - (prm.k * f * sol.M0 - sol.wall_flux + xS))]
        worst = max(worst, np.abs(r).max() / (prm.C_in + prm.C_out))
    return Check("identities Q M0 = dC, Q M_i = k f_i M0 - D oint A n_i + int x_i S",
                 worst, 1e-10, "4 meshes, D = 0.01, 0, 0, 1 (round-off)")


def check_bessel(quick: bool) -> list[Check]:
    a, D, Q = 1.0, 0.05, 1.0
    hs = np.array([0.08, 0.04, 0.02] if quick else [0.08, 0.04, 0.02, 0.01])
    err = []
    for h in hs:
        s = disk(a, h, ring=0.6)
        A = solve_drift(s, DriftParams(0.0, Q, 0.6, 1.0, 0.0, D=D), (0, 0)).A
        err.append(l2_error(s, A, lambda x: drift_disk_f0(np.hypot(x[0], x[1]), a, 0.6, D, Q,
                                                          1.0, 0.0)))
    p_al = fitted_order(hs, err)
    hs_c = np.array([0.06, 0.03, 0.015])
    worst = []
    for h in hs_c:
        s = disk(a, h)
        e = []
        for r0 in 0.55 + 0.1 * np.arange(7) / 7:
            A = solve_drift(s, DriftParams(0.0, Q, r0, 1.0, 0.0, D=D), (0, 0)).A
            e.append(l2_error(s, A, lambda x, r0=r0: drift_disk_f0(np.hypot(x[0], x[1]), a,
                                                                   r0, D, Q, 1.0, 0.0)))
        worst.append(max(e))
    p_cut = fitted_order(hs_c, worst)
    return [Check("f = 0 Bessel solution, aligned ring: L2 order", abs(p_al - 2), RATE_TOL,
                  f"order {p_al:.2f}, L2 err {err[-1]:.1e}"),
            Check("f = 0 Bessel solution, ring cutting elements: worst L2 order",
                  abs(p_cut - 1.5), RATE_TOL, f"order {p_cut:.2f} (worst of 7 radii)")]


def check_manufactured(quick: bool) -> list[Check]:
    k, f, D, Q = 1.0, np.array([0.6, -0.8]), 0.5, 1.0
    A_ex, g_ex, S = manufactured_drift(1.0, k, f, D, Q)
    hs = np.array([0.1, 0.05, 0.025] if quick else [0.1, 0.05, 0.025, 0.0125])
    l2, h1 = [], []
    for h in hs:
        s = disk(1.0, h)
        op = DriftOperator(s, DriftParams(k, Q, 0.5, 0.0, 0.0, D=D))
        bq = Basis(s.mesh, ElementTriP1(), intorder=6)
        Ah = bq.interpolate(op.field(f, load=LinearForm(lambda v, w: S(w.x) * v).assemble(bq)))
        l2.append(math.sqrt(Functional(lambda w: (w["A"] - A_ex(w.x)) ** 2).assemble(bq, A=Ah)))
        h1.append(math.sqrt(Functional(lambda w: ((w["A"].grad - g_ex(w.x)) ** 2).sum(0))
                            .assemble(bq, A=Ah)))
    p2, p1 = fitted_order(hs, l2), fitted_order(hs, h1)
    return [Check("manufactured exp(k f.x/D)(2 + cos(pi r^2)): L2 order", abs(p2 - 2), RATE_TOL,
                  f"order {p2:.2f}"),
            Check("manufactured: H1 seminorm order", abs(p1 - 1), RATE_TOL, f"order {p1:.2f}")]


def check_D0_limit(quick: bool) -> tuple[list[Check], list[str]]:
    hs = np.array([0.1, 0.05, 0.025] if quick else [0.1, 0.05, 0.025, 0.0125])
    out, rows = [], []
    for a, r0, k, rho, Q, cin, cout in ((1.0, 0.8, 1.0, 1.0, 1.0, 1.0, 0.5),
                                        (1.0, 0.6, 1.0, 0.6, 2.0, 1.0, 0.2)):
        M0_ex, Mp_ex = drift_disk_limit_D0(a, r0, k, rho, Q, cin, cout)
        err = []
        for h in hs:
            s = disk(a, h, ring=r0, wall_layer=h / 80)
            sol = solve_drift(s, DriftParams(k, Q, r0, cin, cout, D=0.0), (0.0, rho))
            err.append(abs(sol.M2 - Mp_ex) / abs(Mp_ex))
            closed = k * rho * (cin - cout) / Q**2
            rows.append(f"  k/(Qa)={k / Q:<5g} |f|={rho:<4g} h={h:<7g} M2 FEM {sol.M2:.7f}  "
                        f"characteristics {Mp_ex:.7f}  closed form {closed:.7f}")
        p = fitted_order(hs, err)
        out.append(Check(f"D = 0 vs D -> 0+ characteristics (k/Q={k / Q:g}, |f|={rho:g}): order",
                         abs(p - 2), RATE_TOL, f"order {p:.2f}"))
        out.append(Check(f"D = 0 vs characteristics (k/Q={k / Q:g}, |f|={rho:g}): rel. error",
                         err[-1], 3e-4 if quick else 1e-4, f"h = {hs[-1]}"))
    # resolved D > 0 approach M(0) linearly
    s = disk(1.0, 0.04, ring=0.8, wall_layer=0.04 / 80)
    op0 = DriftOperator(s, DriftParams(1.0, 1.0, 0.8, 1.0, 0.5, D=0.0))
    M0 = op0.solve((0, 1)).M2
    Ds = op0.D_res * np.array([16.0, 8.0, 4.0, 2.0])
    d = [abs(solve_drift(s, DriftParams(1.0, 1.0, 0.8, 1.0, 0.5, D=D), (0, 1)).M2 - M0)
         for D in Ds]
    p = fitted_order(Ds, d)
    out.append(Check("resolved D > 0 -> D = 0 result: order in D", abs(p - 1), RATE_TOL,
                     f"order {p:.2f}, slope dM2/dD = {d[-1] / Ds[-1]:.3f}"))
    return out, rows


def check_boltzmann(quick: bool) -> list[Check]:
    """Q -> 0 (Boltzmann limit, k/D = 10 on the unit disk): M2/M0 = -I2(10)/I1(10). The
    moments converge at O(h^{2p}): P1 h^2, curved P2 h^4 (tests/test_drift.py)."""
    from scipy.special import iv

    exact = -iv(2, 10.0) / iv(1, 10.0)
    prm = DriftParams(k=1.0, Q=1e-10, r0=0.5, C_in=1.0, C_out=0.5, D=0.1)
    out = []
    for order, hs, p_ex in ((1, [0.05, 0.025, 0.0125], 2.0),
                            (2, [0.1, 0.08, 0.05, 0.04, 0.025, 0.02], 4.0)):
        hs = hs[:3] if quick and order == 1 else hs
        err = []
        for h in hs:
            s = disk(1.0, h, ring=0.5, wall_layer=wall_layer(0.1, 1.0, h))
            sol = solve_drift(s, prm, (0.0, -1.0), order=order)
            err.append(abs(sol.M2 / sol.M0 - exact))
        p = fitted_order(np.array(hs), err)
        out.append(Check(f"Boltzmann limit M2/M0 = -I2(10)/I1(10), P{order}: fitted order",
                         abs(p - p_ex), RATE_TOL, f"order {p:.2f} (expected {p_ex:g}), "
                         f"error {err[-1]:.1e} at h = {hs[-1]}"))
    return out


def check_closed_form_regime() -> Check:
    worst = 0.0
    for D in (1e-3, 0.0):
        s = disk(1.0, 0.05, ring=0.5, wall_layer=wall_layer(D, 0.05, 0.05))
        sol = solve_drift(s, DriftParams(0.05, 1.0, 0.5, 1.0, 0.4, D=D), (0.0, 1.0))
        worst = max(worst, abs(sol.M2 / (0.05 * 0.6) - 1))
    return Check("closed form M2 = k f2 dC/Q^2 at k/Q = 0.05, a - r0 = 0.5 (rel.)", worst, 1e-3,
                 "wall term ~exp(-10)")


def regime_map(quick: bool, outdir: Path | None):
    """Relative error closed/FEM - 1 of M2 over k/(Q a) and k a/D (a = Q = 1, r0 = 0.8)."""
    a, Q, r0, cin, cout = 1.0, 1.0, 0.8, 1.0, 0.5
    ks = np.array([0.01, 0.03, 0.1, 0.3, 1.0, 3.0])
    pes = np.array([1.0, 10.0, 100.0, 1000.0, np.inf])
    h = 0.08 if quick else 0.04
    err = np.empty((ks.size, pes.size))
    for i, k in enumerate(ks):
        for j, pe in enumerate(pes):
            D = 0.0 if np.isinf(pe) else k * a / pe
            s = disk(a, h, ring=r0, wall_layer=wall_layer(D, k, h))
            sol = solve_drift(s, DriftParams(k, Q, r0, cin, cout, D=D), (0.0, 1.0))
            err[i, j] = k * (cin - cout) / Q**2 / sol.M2 - 1
    lines = ["Regime map: closed form M2 = k f2 (C_in - C_out)/Q^2 over FEM M2, minus 1 "
             f"(a = Q = 1, r0 = 0.8, f = e2, h = {h})",
             "k/(Qa) | ka/D " + " ".join(f"{'inf' if np.isinf(p) else f'{p:g}':>10}"
                                         for p in pes)]
    for i, k in enumerate(ks):
        lines.append(f"{k:>14g} " + " ".join(f"{e:>10.3g}" for e in err[i]))
    if outdir is not None:
        fig = plot_regime_map(ks, pes, err)
        outdir.mkdir(parents=True, exist_ok=True)
        fig.savefig(outdir / "section_regime_map.png", dpi=120)
        lines.append(f"(figure: {outdir / 'section_regime_map.png'})")
    # where transport k/Q and diffusion sqrt(D/Q) are both short next to a - r0 = 0.2
    short = (ks[:, None] / Q <= 0.1 * (a - r0)) & (
        np.sqrt(np.where(np.isinf(pes), 0.0, ks[:, None] * a / np.where(np.isinf(pes), 1, pes))
                / Q) <= 0.1 * (a - r0))
    chk = Check("closed form where k/Q and sqrt(D/Q) <= (a - r0)/10: max rel. error",
                float(np.abs(err[short]).max()), 1e-3, f"{int(short.sum())} cells of the map")
    return chk, lines


def plot_regime_map(ks, pes, err):
    """Figure of the regime map (log10 of the relative error); returns the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    v = np.log10(np.maximum(np.abs(err), 1e-8))
    im = ax.imshow(v, origin="lower", cmap="viridis", aspect="auto")
    ax.set_xticks(range(pes.size), ["inf (D=0)" if np.isinf(p) else f"{p:g}" for p in pes])
    ax.set_yticks(range(ks.size), [f"{k:g}" for k in ks])
    ax.set_xlabel("k a / D")
    ax.set_ylabel("k / (Q a)")
    for i in range(ks.size):
        for j in range(pes.size):
            ax.text(j, i, f"{err[i, j]:.2g}", ha="center", va="center", fontsize=8,
                    color="w" if v[i, j] < -2 else "k")
    fig.colorbar(im, ax=ax, label="log10 |closed form / FEM - 1|")
    ax.set_title("Closed-form M2 = k f2 (C_in - C_out)/Q^2: relative error (r0 = 0.8 a)")
    fig.tight_layout()
    return fig


def check_response(quick: bool) -> tuple[list[Check], list[str]]:
    h = 0.08 if quick else 0.05
    rng = np.random.default_rng(11)
    m = 20 if quick else 60
    r = np.sqrt(rng.uniform(0, 1, m))
    t = rng.uniform(0, 2 * np.pi, m)
    F = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    out, rows = [], []
    for name, make, r0 in (("disk", lambda wl: disk(1.0, h, ring=0.8, wall_layer=wl), 0.8),
                           ("ellipse", lambda wl: ellipse(1.0, 0.7, h, ring=0.5, wall_layer=wl),
                            0.5)):
        for D in (0.1, 0.01, 0.0):
            s = make(wall_layer(D, 1.0, h))
            prm = DriftParams(1.0, 1.0, r0, 1.0, 0.5, D=D)
            t0 = time.perf_counter()
            R = DriftResponse(s, prm)
            tp = time.perf_counter() - t0
            op = DriftOperator(s, prm)
            A = np.array([op.field(f) for f in F])
            M = A @ np.stack([s.w0, s.w1, s.w2]).T
            eM = np.abs(R.moments(F) - M)[:, 1:].max() / np.abs(M[:, 1:]).max()
            Ai = R.field(F)
            eL2 = math.sqrt((((Ai - A) ** 2) @ s.w0).max() / ((A**2) @ s.w0).max())
            eMax = np.abs(Ai - A).max() / np.abs(A).max()
            out.append(Check(f"response {name}, D = {D:g}: moments vs direct solves (rel.)", eM,
                             1e-3, f"K = {R.K}, {R.solves} solves, {s.n_dofs} dofs"))
            rows.append(f"  {name:<8} D={D:<5g} K={R.K:<4d} solves={R.solves:<4d} "
                        f"moments {eM:.1e}  field L2 {eL2:.1e}  field max {eMax:.1e}  "
                        f"precompute {tp:.2f}s")
    return out, rows


def main(argv=None) -> int:
    args = parser(__doc__).parse_args(argv)
    q = args.quick
    checks = [*check_geometry(q), check_growth_moments(), check_identities(), *check_bessel(q),
              *check_manufactured(q)]
    d0, d0_rows = check_D0_limit(q)
    checks += [*d0, *check_boltzmann(q), check_closed_form_regime()]
    chk_map, map_lines = regime_map(q, args.outdir)
    checks.append(chk_map)
    resp, resp_rows = check_response(q)
    checks += resp
    print("D = 0 (limit D -> 0+) on the disk, f along e2:")
    print("\n".join(d0_rows))
    print()
    print("\n".join(map_lines))
    print()
    print("Response to f (random directions |f| <= 1) against direct solves; field errors "
          "relative to the largest field (a finding: a sharp wall layer that moves with f)")
    print("\n".join(resp_rows))
    print()
    if args.outdir is not None:
        args.outdir.mkdir(parents=True, exist_ok=True)
        (args.outdir / "section_findings.txt").write_text(
            "\n".join([*d0_rows, "", *map_lines, "", *resp_rows]) + "\n")
    return report("Cross-section drift", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
