"""Auxin transport along the stem (SI Eqs. 36-47): modal FEM and 3D tube against exact answers.

Checks: the D = 0 delayed solution (SI Eq. 38) with fitted orders in space and time, for
Crank-Nicolson and TR-BDF2; thigmotropism's rotating profile (SI Eq. 47) both ways from a
contact; uniform growth (material speed U/gamma and dilution); the mean of SI Eq. 41 with
a ring source and a central sink; Neumann eigenvalues of the disk against the Bessel roots;
the Fourier-Bessel steady state of cross-sectional diffusion for several D; the modal
truncation error of the linear profile's moments; the modal method against the 3D tube;
CN's ringing with kinked data at a large Courant number (fig8a). Then the physical
estimate (SI Sec. 4A values): how much curvature response diffusion removes in real stems.
Exit status 1 when any error exceeds its tolerance.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from _common import Check, fitted_order, parser, report

from tissue import AxialTransport, TubeTransport, disk, section_modes
from tropism.analytical.axial import (
    bessel_moment_ratio,
    delayed_moments,
    fourier_bessel_weights,
    neumann_disk_eigenvalues,
    uniform_growth_amplitude,
)

A = 0.02  # the presets' stem radius


def _theta(t):
    t = np.maximum(t, 0.0)
    return 2.0 * t**3 / (1.0 + t**2)  # C^2 where the constant history joins


def _nutation(t):
    return np.cos(_theta(t)), np.sin(_theta(t))


def _run(tr, data, T, dt, gamma=None):
    tr.steady(tr.profile(*data(0.0)))
    for k in range(1, int(round(T / dt)) + 1):
        t = k * dt
        tr.step(dt, tr.profile(*data(t)), None if gamma is None else gamma(t))
    return tr


def _err(tr, exact):
    s = tr.modes.section
    return float(np.abs(tr.moments()[:, 1:] - exact).max() / max(s.I1, s.I2))


def _order_check(name, hs, errs, expected, note=""):
    p = fitted_order(hs, errs)
    return Check(f"{name}: fitted order", abs(p - expected), 0.2,
                 f"order {p:.2f} (expected {expected}); finest error {errs[-1]:.2e} {note}")


def check_delayed(quick: bool) -> list[Check]:
    modes = section_modes(disk(A, A / 3), tol=None)
    s = modes.section
    ns = np.array([51, 101, 201] if quick else [51, 101, 201, 401])
    out = []
    errs = []
    for n in ns:
        S = np.linspace(0, 1, n)
        tr = AxialTransport(modes, S, U=1.0, Q=1.0, source=1.0)
        tr.steady(tr.profile(0.0, 1.0))
        errs.append(np.abs(tr.moments()[:, 2] - s.I1 * np.exp(-(1 - S))).max() / s.I1)
    out.append(_order_check("Eq. 38 steady, D = 0, h", 1.0 / (ns - 1), errs, 2))
    for scheme in ("cn", "trbdf2"):
        errs = []
        for n in ns:
            S = np.linspace(0, 1, n)
            tr = _run(AxialTransport(modes, S, U=1.0, Q=1.0, source=1.0, scheme=scheme),
                      _nutation, 2.0, 0.5 / (n - 1))
            errs.append(_err(tr, delayed_moments(S, 2.0, _nutation, U=1.0, Q=1.0, S_c=1.0,
                                                 I1=s.I1, I2=s.I2)))
        out.append(_order_check(f"Eq. 38 turning tip signal, {scheme}, h and dt = h/2",
                                1.0 / (ns - 1), errs, 2))
    dts = np.array([0.1, 0.05, 0.025] if quick else [0.1, 0.05, 0.025, 0.0125])
    S = np.linspace(0, 1, 1601)
    for scheme in ("cn", "trbdf2"):
        errs = [_err(_run(AxialTransport(modes, S, U=1.0, Q=1.0, source=1.0, scheme=scheme),
                          _nutation, 2.0, dt),
                     delayed_moments(S, 2.0, _nutation, U=1.0, Q=1.0, S_c=1.0, I1=s.I1,
                                     I2=s.I2)) for dt in dts]
        out.append(_order_check(f"Eq. 38 turning tip signal, {scheme}, dt (h = 1/1600)",
                                dts, errs, 2))
    # thigmotropism, Eq. 47 with the phase omega |S - S_c|/U, both ways
    om, Qt, psi = 6.0, 3.0, math.pi / 2
    errs = []
    for n in ns:
        S = np.linspace(0, 1, n)
        tr = AxialTransport(modes, S, U=1.0, Q=Qt, omega=om, source=0.5, both_ways=True)
        tr.steady(tr.profile(-math.cos(psi), -math.sin(psi)))
        ex = delayed_moments(S, 0.0, lambda t: (0 * t - math.cos(psi), 0 * t - math.sin(psi)),
                             U=1.0, Q=Qt, S_c=0.5, I1=s.I1, I2=s.I2, omega=om,
                             both_ways=True)
        errs.append(_err(tr, ex))
    out.append(_order_check("Eq. 47 thigmotropism (omega = 6, both ways), h", 1.0 / (ns - 1),
                            errs, 2))
    # uniform growth
    c = 0.5
    errs = []
    for n in ns:
        S = np.linspace(0, 1, n)
        tr = _run(AxialTransport(modes, S, U=1.0, Q=1.0, source=1.0), _nutation, 2.0,
                  0.5 / (n - 1), gamma=lambda t: 1.0 + c * t)
        t0, amp = uniform_growth_amplitude(S, 2.0, U=1.0, Q=1.0, L=1.0, c=c)
        a1, a2 = _nutation(t0)
        errs.append(_err(tr, np.stack([a1 * amp * s.I2, a2 * amp * s.I1], axis=1)))
    out.append(_order_check("uniform growth gamma = 1 + t/2 (U/gamma, dilution), h",
                            1.0 / (ns - 1), errs, 2))
    # Eq. 41 mean
    b = 3.0 * s.ring_load(0.5 * A) - 1.0 * s.point_load()
    errs = []
    for n in ns:
        S = np.linspace(0, 1, n)
        tr = AxialTransport(modes, S, U=1.0, Q=1.0, source=1.0, production=b)
        tr.steady(tr.profile(0.0, 1.0))
        errs.append(np.abs(tr.moments()[:, 0] - 2.0 * (1 - np.exp(-(1 - S)))).max() / 2.0)
    out.append(_order_check("Eq. 41 mean with ring source, central sink, h", 1.0 / (ns - 1),
                            errs, 2))
    return out


def check_section(quick: bool) -> list[Check]:
    out = []
    hs = 0.5 * np.array([0.4, 0.2, 0.1] if quick else [0.4, 0.2, 0.1, 0.05])
    exact = neumann_disk_eigenvalues(0.5, 8)[1:]
    errs = [np.abs(section_modes(disk(0.5, h), tol=None).eigenvalues[1:8] / exact - 1).max()
            for h in hs]
    out.append(_order_check("Neumann eigenvalues of the disk vs (j'_mn/a)^2", hs, errs, 2))
    # truncation of the linear profile's moment
    full = section_modes(disk(A, A / 10), tol=None)
    for tol in (1e-4, 1e-6, 1e-8):
        m = full.truncated(tol)
        p = m.project(m.section.x1)
        err = 1.0 - (p @ m.moment_matrix[:, 1]) / m.section.I2
        out.append(Check(f"truncation tol = {tol:g}: moment of x1 lost (rel.)", err, tol,
                         f"{m.K} of {full.K} modes kept"))
    # Fourier-Bessel steady states
    S = np.linspace(0, 1, 401)
    hs = A / np.array([4.0, 8.0] if quick else [4.0, 8.0, 16.0])
    for D in (1e-5, 1e-4, 1e-3):
        exact = bessel_moment_ratio(1 - S, a=A, U=1.0, Q=1.0, D_section=D)
        errs = []
        for h in hs:
            m = section_modes(disk(A, h), tol=1e-10)
            tr = AxialTransport(m, S, U=1.0, Q=1.0, D_section=D, source=1.0)
            tr.steady(tr.profile(1.0, 0.0))
            errs.append(np.abs(tr.moments()[:, 1] / m.section.I2 - exact).max())
        out.append(_order_check(f"Bessel steady state D = {D:g} (moment at l: "
                                f"{exact[0]:.3g} vs {math.exp(-1):.3g} at D = 0)", hs, errs,
                                2))
    return out


def check_tube(quick: bool) -> list[Check]:
    a = 0.25
    kw = dict(U=1.0, Q=2.0, D_axial=0.01, D_section=0.02, omega=2.0, source=0.5,
              both_ways=True)
    levels = [(0.1, 11), (0.05, 21)] if quick else [(0.1, 11), (0.05, 21), (0.025, 41)]
    diffs = []
    for h, n in levels:
        s = disk(a, h)
        S = np.linspace(0, 1, n)
        tb = TubeTransport(s, S, **kw)
        tr = AxialTransport(section_modes(s, tol=None), S, **kw)
        tb.steady(0.0, -1.0)
        tr.steady(tr.profile(0.0, -1.0))
        dt = 0.5 / (n - 1)
        for k in range(1, int(round(0.5 / dt)) + 1):
            th = -math.pi / 2 + 2.0 * k * dt
            tb.step(dt, math.cos(th), math.sin(th))
            tr.step(dt, tr.profile(math.cos(th), math.sin(th)))
        diffs.append(np.abs(tb.moments()[:, 1:] - tr.moments()[:, 1:]).max() / s.I1)
    p = fitted_order([h for h, _ in levels], diffs)
    return [Check(f"modal vs 3D tube, all terms on, {tb.n_unknowns} unknowns", diffs[-1],
                  6e-3,
                  f"gap order {p:.2f} (the tube's incompatible-corner error); "
                  f"{tb.iterations} BiCGSTAB its/step")]


def check_ringing(quick: bool) -> list[Check]:
    """fig8a transport (U = Q = 5, dt = 0.02, 101 nodes: Courant 10) with the kinked
    constant-history signal theta = t: max error over t > 0.3."""
    modes = section_modes(disk(A, A / 3), tol=None)
    s = modes.section
    S = np.linspace(0, 1, 101)

    def data(t):
        return np.cos(t), np.sin(t)

    res = {}
    for scheme in ("cn", "trbdf2"):
        tr = AxialTransport(modes, S, U=5.0, Q=5.0, source=1.0, scheme=scheme)
        tr.steady(tr.profile(1.0, 0.0))
        worst = 0.0
        T = math.pi if quick else 2 * math.pi
        for k in range(1, int(round(T / 0.02)) + 1):
            t = k * 0.02
            tr.step(0.02, tr.profile(*data(t)))
            if t > 0.3:
                ex = delayed_moments(S, t, data, U=5.0, Q=5.0, S_c=1.0, I1=s.I1, I2=s.I2)
                worst = max(worst, _err(tr, ex))
        res[scheme] = worst
    return [Check("fig8a transport, Courant 10, kinked signal: CN max error", res["cn"], 2e-3,
                  f"TR-BDF2 {res['trbdf2']:.2e}: CN rings behind the kink"),
            Check("fig8a transport, Courant 10, kinked signal: TR-BDF2 max error",
                  res["trbdf2"], 5e-4, "L-stable: damps it")]


# --------------------------------------------------------------------------- physics


def physical_estimate(quick: bool, outdir: Path | None) -> list[Check]:
    """SI Sec. 4A: U ~ 3e-4 cm/s, D ~ 1e-6 cm^2/s, a ~ 0.1 cm, l = U/Q ~ 1 cm, L ~ 1-10 cm.

    Cross-sectional diffusion turns the linear tip profile into Neumann modes decaying at
    ``Q + D (j_n/a)^2``: the curvature drive (the x2-moment) at distance ``xi`` from the tip
    is ``sum_n w_n exp(-D (j_n/a)^2 xi/U)`` of its D = 0 value; integrated along a long stem
    the total bending drive is ``sum_n w_n Q/(Q + D (j_n/a)^2)`` of it.
    """
    U, l = 3e-4, 1.0
    Q = U / l
    j, w = fourier_bessel_weights(400)
    rows = []
    for D in (1e-7, 1e-6):
        for a in (0.05, 0.1, 0.2):
            lam1 = (j[0] / a) ** 2
            at_l = float(np.sum(w * np.exp(-D * (j / a) ** 2 * l / U)))
            total = float(np.sum(w * Q / (Q + D * (j / a) ** 2)))
            rows.append((D, a, Q + D * lam1, (Q + D * lam1) / Q, at_l, total,
                         a * a / (D * j[0] ** 2), l / U))
    # the FEM in physical units (cm, s), D = 1e-6, a = 0.1: the ratio at xi = l
    D, a = 1e-6, 0.1
    m = section_modes(disk(a, a / (8 if quick else 16)), tol=1e-10)
    S = np.linspace(0.0, 3.0, 301)
    kw = dict(U=U, Q=Q, source=3.0)
    with_d = AxialTransport(m, S, D_section=D, D_axial=D, **kw)
    without = AxialTransport(m, S, **kw)
    for tr in (with_d, without):
        tr.steady(tr.profile(0.0, 1.0))
    fem = float(with_d.moments([2.0])[0, 2] / without.moments([2.0])[0, 2])
    exact = float(bessel_moment_ratio([l], a=a, U=U, Q=Q, D_section=D, D_axial=D,
                                      length=3.0)[0] / math.exp(-Q * l / U))
    pe = U * l / D
    lines = ["| D [cm^2/s] | a [cm] | Q + D (1.8412/a)^2 [1/s] | vs Q | x2-moment at s = l, "
             "with/without D | total bending drive, with/without | section diffusion time "
             "a^2/(D j1^2) [s] | transit l/U [s] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r[0]:.0e} | {r[1]:.2f} | {r[2]:.3e} | {r[3]:.2f} | {r[4]:.3f} | "
                     f"{r[5]:.3f} | {r[6]:.0f} | {r[7]:.0f} |")
    text = ("Physical estimate (SI Sec. 4A: U = 3e-4 cm/s, l = U/Q = 1 cm, Q = 3e-4 1/s)\n\n"
            + "\n".join(lines)
            + f"\n\nFEM (D_section = D_axial = 1e-6, a = 0.1, modal, h = a/"
              f"{8 if quick else 16}): ratio at s = l {fem:.4f} (Bessel series {exact:.4f}); "
              f"axial Peclet U l/D = {pe:.0f}, relative change of the decay rate by axial "
              f"diffusion D Q/U^2 = {D * Q / U**2:.1e}.\n")
    print(text)
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / "physical_estimate.md").write_text(text)
    mid = [r for r in rows if r[0] == 1e-6 and r[1] == 0.1][0]
    return [Check("physical estimate: FEM vs Bessel ratio at s = l (D = 1e-6, a = 0.1)",
                  abs(fem - exact), 4e-3 if quick else 1e-3,
                  f"ratio {fem:.3f}: diffusion removes {100 * (1 - fem):.0f} % at s = l, "
                  f"{100 * (1 - mid[5]):.0f} % of the total drive; rate x{mid[3]:.2f}")]


def main(argv=None) -> int:
    args = parser(__doc__).parse_args(argv)
    checks = [*check_delayed(args.quick), *check_section(args.quick),
              *check_tube(args.quick), *check_ringing(args.quick),
              *physical_estimate(args.quick, args.outdir)]
    return report("Axial transport", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
