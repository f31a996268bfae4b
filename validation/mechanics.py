"""Rod mechanics (SI Secs. 1, 6, 8D; Eqs. 3-13, 51, 56): equilibrium against exact answers.

Checks: the small-load cantilever against Euler-Bernoulli's G/8 (relative error O(G^2):
the deflection is odd in G); the heavy cantilever, a grown rod with intrinsic curvature
and a 3D anisotropic rod against collocation (scipy solve_bvp) with the fitted spatial
order; Greenhill's self-buckling load 7.837 where an eigenvalue of the discrete
Jacobian crosses zero; a cantilever pushed by the canopy corner and by a pole against
linear beam theory; the continuum balance m' + gamma d3 x n = 0 on the solution; a
quasi-static heavy stem and a canopy-like contact sequence: residual and Newton
iterations at every step. Exit status 1 when any error exceeds its tolerance.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _common import Check, fitted_order, parser, report  # noqa: E402
from analytical_rod import (  # noqa: E402
    cantilever_tip_deflection,
    greenhill_critical_load,
    kirchhoff_rod_3d,
    planar_heavy_rod,
    point_load_for_deflection,
)

from rod import Corner, Equilibrium, Pole, rotation_about  # noqa: E402

# d3 = e_x, d1 = e_z, d2 = -e_y: a horizontal rod bending in the x-z plane (gravity -z)
HORIZONTAL = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
# d3 = e_y, d1 = e_x, d2 = -e_z: the canopy plane x-y of SI Sec. 6 (gravity -y)
UP = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
DOWN_Z, DOWN_Y = (0.0, 0.0, -1.0), (0.0, -1.0, 0.0)


def solver(n, L=1.0, **kw) -> Equilibrium:
    return Equilibrium(np.linspace(0.0, L, n), **kw)


def check_euler_bernoulli() -> list[Check]:
    Gs = np.array([1e-3, 3e-3, 1e-2, 3e-2, 1e-1])
    eq = solver(101)
    rel = [abs(-eq.solve(np.zeros((101, 3)), 1.0, G, DOWN_Z, HORIZONTAL).shape.r[-1, 2]
               / cantilever_tip_deflection(G) - 1) for G in Gs]
    p = fitted_order(Gs, rel)
    return [Check("cantilever, G = 1e-3: tip deflection vs G/8 (rel.)", rel[0], 2e-8,
                  "geometric correction ~1.25e-2 G^2"),
            Check("cantilever: order of the rel. error in G", abs(p - 2), 0.2,
                  f"order {p:.3f}, expected 2 (deflection odd in G)")]


def check_heavy_cantilever(quick: bool) -> list[Check]:
    G = 5.0
    sol = planar_heavy_rod(G, tol=1e-11)
    ref = sol.sol(1.0)
    ns = np.array([41, 81, 161] if quick else [41, 81, 161, 321])
    errs = []
    for n in ns:
        st = solver(n).solve(np.zeros((n, 3)), 1.0, G, DOWN_Z, HORIZONTAL)
        errs.append(np.hypot(st.shape.r[-1, 0] - ref[2], st.shape.r[-1, 2] - ref[3]))
    p = -fitted_order(ns - 1.0, errs)
    return [Check(f"heavy cantilever G = {G:g}, {ns[-1]} nodes: tip vs solve_bvp",
                  errs[-1], 2e-9 if quick else 2e-10, "4th-order discretisation"),
            Check("heavy cantilever: fitted spatial order", abs(p - 4), 0.25,
                  f"order {p:.3f}, expected 4")]


def check_grown_rod() -> Check:
    n = 201
    S = np.linspace(0, 1, n)
    uhat = np.zeros((n, 3))
    uhat[:, 1] = 0.8 - 0.5 * S
    base = rotation_about((0.0, 1.0, 0.0), -0.3) @ HORIZONTAL
    st = solver(n).solve(uhat, 1 + 0.5 * S, 3.0, DOWN_Z, base)
    ref = planar_heavy_rod(3.0, 0.3, gamma=lambda s: 1 + 0.5 * s,
                           uhat=lambda s: 0.8 - 0.5 * s, tol=1e-11).sol(S)
    err = max(np.abs(st.shape.r[:, 0] - ref[2]).max(), np.abs(st.shape.r[:, 2] - ref[3]).max())
    return Check("grown rod gamma = 1 + S/2, uhat2 = 0.8 - S/2, G = 3: max |r - r_ref|", err,
                 1e-8, "201 nodes vs solve_bvp")


def check_3d(quick: bool) -> list[Check]:
    K = (1.0, 2.0, 2.0 / 3.0)
    e_g = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])

    def uhat(S):
        return np.vstack([0.5 + 0 * S, -0.8 * S, 0.7 + 0 * S])

    sol = kirchhoff_rod_3d(3.0, e_g, HORIZONTAL, K, uhat, gamma=1.3, tol=1e-10)
    ns = np.array([21, 41, 81] if quick else [21, 41, 81, 161])
    errs = []
    for n in ns:
        S = np.linspace(0, 1, n)
        st = solver(n, K=K).solve(uhat(S).T, 1.3, 3.0, e_g, HORIZONTAL)
        ref = sol.sol(S)
        errs.append(max(np.abs(st.shape.r - ref[0:3].T).max(),
                        np.abs(st.m - ref[12:15].T).max()))
    p = -fitted_order(ns - 1.0, errs)
    return [Check(f"3D rod K = (1, 2, 2/3), twist, oblique g, {ns[-1]} nodes: |r|, |m| error",
                  errs[-1], 2e-8 if quick else 2e-9, "vs solve_bvp on (r, R, m)"),
            Check("3D rod: fitted spatial order", abs(p - 4), 0.3, f"order {p:.3f}, expected 4")]


def column_eigenvalue(eq: Equilibrium, G: float) -> complex:
    """Eigenvalue nearest zero of dF/du (u1 block) at the straight vertical column."""
    u0 = np.zeros((eq.n, 3))
    lam = np.linalg.eigvals(eq.jacobian(u0, u0, 1.0, G, DOWN_Z, components=(0,)))
    return lam[np.argmin(np.abs(lam))]


def critical_load(n: int) -> float:
    """G where the eigenvalue of the straight column's Jacobian crosses zero."""
    eq = solver(n)
    return brentq(lambda G: column_eigenvalue(eq, G).real, 7.0, 8.5, xtol=1e-11)


def check_greenhill(quick: bool) -> list[Check]:
    exact = greenhill_critical_load()
    ns = np.array([21, 41, 81] if quick else [21, 41, 81, 161])
    Gc = [critical_load(n) for n in ns]
    errs = np.abs(np.array(Gc) - exact)
    p = -fitted_order(ns - 1.0, errs)
    return [Check(f"Greenhill: G_c = {Gc[-1]:.7f} ({ns[-1]} nodes) vs {exact:.7f}", errs[-1],
                  2e-7 if quick else 2e-8, "zero eigenvalue of the discrete Jacobian"),
            Check("Greenhill: fitted order of G_c", abs(p - 4), 0.3, f"order {p:.3f}, expected 4")]


def check_contact() -> list[Check]:
    n, a = 201, 0.6
    eq = solver(n)
    deltas = np.array([0.04, 0.02, 0.01, 0.005])
    rel, pos = [], 0.0
    for d in deltas:
        st = eq.solve(np.zeros((n, 3)), 1.0, 0.0, DOWN_Y, UP, obstacles=[Corner((d, a, 0.0))])
        rel.append(abs(st.contact.force / point_load_for_deflection(d, a) - 1))
        pos = max(pos, float(np.abs(st.contact.point - [d, a, 0.0]).max()))
    p = fitted_order(deltas, rel)
    x0, ra, c = 0.7, 0.02, 0.05
    eqp = solver(n, radius=ra)
    st = eqp.solve(np.zeros((n, 3)), 1.0, 0.0, DOWN_Z, HORIZONTAL,
                   obstacles=[Pole((x0, -(ra + c - 0.005), 0.0), c)])
    ct = st.contact
    pole = abs(ct.force / point_load_for_deflection(ct.point[1], ct.point[0]) - 1)
    return [Check("corner push delta = 0.005: f_c vs 3 delta/a^3 (rel.)", rel[-1], 2e-4,
                  "linear beam theory, correction O(delta^2)"),
            Check("corner push: order of the rel. force error in delta", abs(p - 2), 0.2,
                  f"order {p:.3f}, expected 2"),
            Check("corner push: |r(S_c) - p|", pos, 1e-10, "contact condition, Newton tol"),
            Check("pole push: f_c vs 3 w_c/x_c^3 at the contact point (rel.)", pole, 1e-4,
                  "a + c = 0.07, delta = 0.005")]


def check_continuum_balance() -> Check:
    n, G = 201, 5.0
    h = 1.0 / (n - 1)
    uhat = np.zeros((n, 3))
    uhat[:, 1] = 0.5
    eq = solver(n)
    st = eq.solve(uhat, 1.1, G, DOWN_Z, HORIZONTAL)
    m = np.einsum("nij,nj->ni", st.shape.R, eq.K * (st.u - uhat))

    def d(f):
        return (f[:-4] - 8 * f[1:-3] + 8 * f[3:-1] - f[4:]) / (12 * h)

    bal = np.abs(d(m) + 1.1 * np.cross(st.shape.d3[2:-2], st.n[2:-2])).max()
    return Check("m' + gamma d3 x n with m = R K (u - uhat), FD of order 4", float(bal), 1e-6,
                 "discretisation, h = 5e-3, G = 5")


def check_quasi_static(quick: bool) -> list[Check]:
    """A heavy stem rising under gravitropism while it grows (the Fig. 7 setting,
    G = 2.5, gamma = 1 + 0.1 t): ``d uhat2/dt = -C f1``, ``f1 = e_g . d1`` (SI Eq. 34),
    C = 1, forward Euler, each step warm-started from the previous one."""
    n = 201
    eq = solver(n)
    uhat = np.zeros((n, 3))
    st = None
    worst, iters = 0.0, 0
    dt, steps = (0.02, 100) if quick else (0.01, 500)
    base = rotation_about((0.0, 1.0, 0.0), -0.5) @ HORIZONTAL  # 0.5 rad above horizontal
    for k in range(steps):
        st = eq.solve(uhat, 1 + 0.1 * k * dt, 2.5, DOWN_Z, base, guess=st)
        worst = max(worst, st.residual / np.abs(st.m).max())
        if k:
            iters = max(iters, st.iterations)
        uhat[:, 1] -= dt * (st.shape.d1 @ np.array(DOWN_Z))
    tip = np.degrees(np.arctan2(st.shape.d3[-1, 2], st.shape.d3[-1, 0]))
    return [Check(f"quasi-static heavy stem, {steps} steps: max residual / max |m|",
                  worst, 2e-10, f"Newton tol 1e-10 + round-off; tip ends at {tip:.0f} deg"),
            Check("quasi-static heavy stem: max Newton iterations per warm step", float(iters),
                  3.0, f"dt = {dt:g}")]


def check_canopy_sequence() -> list[Check]:
    """A rod of length 2 curving towards +x past the corner (1, 1.2) as its intrinsic
    curvature relaxes: first contact, sliding, every step at f_c >= 0 and r(S_c) = p."""
    n = 161
    eq = Equilibrium(np.linspace(0, 2, n))
    corner = Corner((1.0, 1.2, 0.0))
    st, worst, iters, fmin, touched = None, 0.0, 0, np.inf, 0
    for kappa in np.linspace(0.86, 0.70, 33):
        uhat = np.zeros((n, 3))
        uhat[:, 1] = kappa
        st = eq.solve(uhat, 1.0, 0.05, DOWN_Y, UP, obstacles=[corner], guess=st)
        worst = max(worst, st.residual)
        iters = max(iters, st.iterations)
        if st.contact is not None:
            touched += 1
            fmin = min(fmin, st.contact.force)
            worst = max(worst, float(np.abs(st.contact.point - corner.point).max()))
    return [Check(f"canopy-like sequence ({touched} steps in contact): max residual", worst,
                  1e-10, "moment and |r(S_c) - p|"),
            Check("canopy-like sequence: max Newton iterations per step", float(iters), 4.0,
                  "first contact costs one more"),
            Check("canopy-like sequence: -min f_c (never adhesive)", max(-fmin, 0.0), 0.0,
                  f"min f_c = {fmin:.3g}")]


def figure(outdir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.8))
    for G in (0.25, 2.5, 10.0, 30.0):
        st = solver(101).solve(np.zeros((101, 3)), 1.0, G, DOWN_Z, HORIZONTAL)
        ref = planar_heavy_rod(G, tol=1e-9).sol(np.linspace(0, 1, 101))
        ax[0].plot(st.shape.r[:, 0], st.shape.r[:, 2], label=f"G = {G:g}")
        ax[0].plot(ref[2], ref[3], "k:", lw=1)
    ax[0].set_aspect("equal")
    ax[0].set_title("heavy cantilever (dotted: solve_bvp)")
    ax[0].legend(fontsize=8)
    eq = solver(41)
    Gs = np.linspace(6.5, 9.0, 26)
    ax[1].plot(Gs, [column_eigenvalue(eq, G).real for G in Gs], "o-", ms=3)
    ax[1].axhline(0, color="k", lw=0.5)
    ax[1].axvline(greenhill_critical_load(), color="r", lw=0.8, label="Greenhill 7.837")
    ax[1].set_xlabel("G")
    ax[1].set_title("straight column: eigenvalue of dF/du nearest 0")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    outdir.mkdir(parents=True, exist_ok=True)
    fig.savefig(outdir / "mechanics.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    args = parser(__doc__).parse_args(argv)
    checks = [*check_euler_bernoulli(), *check_heavy_cantilever(args.quick), check_grown_rod(),
              *check_3d(args.quick), *check_greenhill(args.quick), *check_contact(),
              check_continuum_balance(), *check_quasi_static(args.quick),
              *check_canopy_sequence()]
    if args.outdir is not None:
        figure(args.outdir)
    return report("Rod mechanics", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
