"""Cost of the auxin transport along the stem: modal method (section modes x SUPG P1 in S)
against the 3D tube reference, and a phototropism run against the closed-form preset.

    python benchmarks/bench_axial.py [--quick] [--steps 200] [--threads 1]

Measured (in-process, wall clock, median of the steps): section assembly, dense
eigen-decomposition, truncation, the first factorisation, a step (its right-hand side and
its LAPACK tridiagonal solve separately), moments on the axial grid and coefficients at 101
rod nodes. 'resolution' is section dofs x axial nodes (what the FEM resolves); 'modal' is
modes kept x axial nodes (what is evolved); with all modes they are equal.

BLAS threads default to 1: on a shared 2-core machine OpenBLAS's threads oversubscribe
the cores and small dense products (the tube's recovered diffusion, 105 x 105) took 2 ms
instead of 0.1 ms, a tube step 114 ms instead of 9 ms (measured). ``--threads`` changes it.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

if __name__ == "__main__":  # before numpy loads OpenBLAS
    _n = sys.argv[sys.argv.index("--threads") + 1] if "--threads" in sys.argv else "1"
    for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_v, _n)

import numpy as np  # noqa: E402

from tissue import (  # noqa: E402
    AxialTransport,
    TubeTransport,
    disk,
    section_modes,
    section_operators,
)

A = 0.02


def _t(fn, *args, repeat=1, **kw):
    out = []
    res = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = fn(*args, **kw)
        out.append(time.perf_counter() - t0)
    return statistics.median(out), res


def modal_case(h: float, n_ax: int, tol, steps: int, D: float = 1e-4) -> dict:
    s = disk(A, h)
    t_asm, _ = _t(section_operators, s)
    t_eig, full = _t(section_modes, s, tol=None, repeat=3 if s.n_dofs < 2000 else 1)
    t_eig -= t_asm  # section_modes assembles too
    t_cut, m = _t(lambda: full if tol is None else full.truncated(tol))
    S = np.linspace(0.0, 1.0, n_ax)
    tr = AxialTransport(m, S, U=1.0, Q=1.0, D_section=D, source=1.0)
    t_steady, _ = _t(tr.steady, tr.profile(0.0, 1.0))
    dt = 10.0 / 500
    t_first, _ = _t(tr.step, dt, tr.profile(0.1, 1.0))
    per = []
    for k in range(steps):
        p = tr.profile(math.cos(0.01 * k), math.sin(0.01 * k))
        t0 = time.perf_counter()
        tr.step(dt, p)
        per.append(time.perf_counter() - t0)
    # inside a step: the right-hand side (tridiagonal products) and the LAPACK solve
    g = tr.gamma
    t_rhs, rhs = _t(tr._apply_op, 1.0, g, -0.5 * dt, g, tr._z, repeat=20)
    lu = tr._factor(1.0, g, 0.5 * dt, g)  # the steps above met this matrix: cached
    b = rhs.reshape(-1, 1)
    t_solve, _ = _t(tr._lapack[1], *lu, b, repeat=20)
    S_rod = np.linspace(0.0, 1.0, 101)
    t_mom, _ = _t(tr.moments, repeat=20)
    t_coef, _ = _t(tr.coefficients, S_rod, repeat=20)
    return dict(n_dofs=s.n_dofs, K=m.K, n_ax=n_ax, res=s.n_dofs * n_ax, modal=m.K * n_ax,
                asm=t_asm, eig=t_eig, cut=t_cut, steady=t_steady, first=t_first,
                step=statistics.median(per), rhs=t_rhs, solve=t_solve, mom=t_mom,
                coef=t_coef, dropped=float(m.dropped.max()))


def print_header() -> None:
    print(f"{'dofs':>5} {'K':>5} {'n_ax':>5} {'resolution':>10} {'modal':>8} "
          f"{'asm[s]':>7} {'eig[s]':>7} {'1st[ms]':>8} {'step[us]':>9} {'rhs[us]':>8} "
          f"{'lapack[us]':>10} {'mom[us]':>8} {'coef[us]':>9} {'dropped':>8}")


def print_row(r: dict) -> None:
    print(f"{r['n_dofs']:5d} {r['K']:5d} {r['n_ax']:5d} {r['res']:10d} {r['modal']:8d} "
              f"{r['asm']:7.3f} {r['eig']:7.3f} {1e3 * r['first']:8.2f} "
              f"{1e6 * r['step']:9.1f} {1e6 * r['rhs']:8.1f} {1e6 * r['solve']:10.1f} "
              f"{1e6 * r['mom']:8.1f} {1e6 * r['coef']:9.1f} {r['dropped']:8.1e}", flush=True)


def phototropism_budget(h: float, tol) -> tuple[float, float, dict]:
    """fig5-Q1-C2.5 in closed form (500 steps) vs the transport a FEM run adds per step:
    one step and two coefficient evaluations at the 101 rod nodes (Heun's two stages)."""
    from tropism import load_scenario, simulate

    sc = load_scenario("fig5-Q1-C2.5")
    closed = min(_t(simulate, sc, progress=False)[0] for _ in range(3))
    s = disk(A, h)
    m = section_modes(s, tol=tol)
    S_rod = np.linspace(0.0, 1.0, 101)
    tr = AxialTransport(m, S_rod, U=1.0, Q=1.0, D_section=1e-4, source=1.0)
    t0 = time.perf_counter()
    tr.steady(tr.profile(0.0, -1.0))
    n = round(sc.time.end / sc.time.dt)
    for k in range(1, n + 1):
        th = 0.5 * math.sin(0.3 * k * sc.time.dt)
        prov = tr.step(sc.time.dt, tr.profile(-math.cos(th), -math.sin(th)), commit=False)
        tr.coefficients(S_rod)
        tr.coefficients(S_rod, prov)
        tr.commit()
    transport = time.perf_counter() - t0
    return closed, transport, dict(res=s.n_dofs * S_rod.size, modal=m.K * S_rod.size, steps=n)


def tube_case(h: float, n_ax: int, steps: int) -> dict:
    s = disk(A, h)
    S = np.linspace(0.0, 1.0, n_ax)
    t0 = time.perf_counter()
    tb = TubeTransport(s, S, U=1.0, Q=1.0, D_section=1e-4, source=1.0)
    tb.steady(0.0, 1.0)
    per, its = [], []
    for k in range(1, steps + 1):
        t1 = time.perf_counter()
        tb.step(0.01, math.sin(0.05 * k), math.cos(0.05 * k))
        per.append(time.perf_counter() - t1)
        its.append(tb.iterations)
    return dict(n=tb.n_unknowns, asm=tb.timings["assembly"], steady=tb.timings["steady"],
                step=statistics.median(per), its=statistics.median(its),
                total=time.perf_counter() - t0, steps=steps)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--threads", type=int, default=1, help="BLAS threads (set at start-up)")
    args = p.parse_args(argv)
    steps = 50 if args.quick else args.steps

    print("Modal method, D_section = 1e-4 (a = 0.02, U = Q = 1, dt = 0.02)")
    hs = [A / 5, A / 10] if args.quick else [A / 5, A / 10, A / 20]
    print_header()
    for h in hs:
        for tol in (1e-6, None):
            print_row(modal_case(h, 101, tol, steps))
    # 10x finer: along S (10x nodes) and across (10x section dofs, h / sqrt(10))
    print_row(modal_case(A / 10, 1001, 1e-6, steps))
    if not args.quick:
        print_row(modal_case(A / 10 / math.sqrt(10), 101, 1e-6, steps))

    print("\nPhototropism run (fig5-Q1-C2.5, 500 steps): closed form vs the transport a FEM "
          "run adds")
    for h, tol in ([(A / 10, 1e-6)] if args.quick else [(A / 20, 1e-6), (A / 20, None)]):
        closed, transport, info = phototropism_budget(h, tol)
        print(f"  resolution {info['res']:7d} (modal {info['modal']:7d}): closed form "
              f"{closed:.3f} s, transport {transport:.3f} s ({1e3 * transport / info['steps']:.3f}"
              f" ms/step), (closed + transport)/closed = {(closed + transport) / closed:.2f}",
              flush=True)

    print("\n3D tube reference (P1 tets, SUPG, CN + Jacobi-BiCGSTAB), D_section = 1e-4")
    cases = [(A / 5, 101)] if args.quick else [(A / 5, 201), (A / 10, 101)]
    for h, n in cases:
        r = tube_case(h, n, 10 if args.quick else 20)
        print(f"  {r['n']:7d} unknowns: assembly {r['asm']:.2f} s, steady {r['steady']:.2f} s, "
              f"step {1e3 * r['step']:.1f} ms ({r['its']:.0f} BiCGSTAB its), total "
              f"{r['total']:.1f} s for {r['steps']} steps", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
