"""Cost of the cross-section drift problem (SI Eq. 27) against the number of unknowns.

    python benchmarks/bench_section.py [--repeat 3] [--D 0.01] [--quick] [--order 2]

Measured, per disk mesh (radius 1, ring at 0.8, wall layers graded to D/k), median of
``--repeat`` runs, in-process, single thread as numpy/SuperLU run here:

- ``assemble``: building the section's ``DriftOperator`` (L, M, B1, B2, loads);
- ``solve``: one drift solve for a new direction (one sparse LU, or two at unresolved D);
- ``response``: precomputing ``DriftResponse`` (disk: radial solves rotated; and the
  general polar grid without the rotation, 13 x 16 directions);
- ``moments(200)`` / ``weights(200)``: evaluating moments / weights for 200 directions
  (what the rod asks for at every step, one direction per node).

``--order 2``: the curved P2 space (``DriftOperator(order=2)``); the response columns are
P1 only (``DriftResponse`` interpolates P1 fields) and are left out.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from tissue import DriftOperator, DriftParams, DriftResponse, disk, wall_layer


def timed(fn, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--D", type=float, default=0.01)
    p.add_argument("--quick", action="store_true", help="the two coarsest meshes only")
    p.add_argument("--order", type=int, default=1, choices=(1, 2))
    args = p.parse_args(argv)
    hs = [0.1, 0.05] if args.quick else [0.1, 0.05, 0.025, 0.0125]
    k, D = 1.0, args.D
    params = DriftParams(k=k, Q=1.0, r0=0.8, C_in=1.0, C_out=0.5, D=D)
    rng = np.random.default_rng(0)
    r = np.sqrt(rng.uniform(0, 1, 200))
    t = rng.uniform(0, 2 * np.pi, 200)
    F = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    print(f"disk a = 1, r0 = 0.8, k = {k}, Q = 1, D = {D}; times in seconds (median of "
          f"{args.repeat})")
    print(f"{'h':>7} {'dofs':>7} {'assemble':>9} {'solve':>8} {'resp(rot)':>10} "
          f"{'resp(grid)':>10} {'moments200':>10} {'weights200':>10}")
    for h in hs:
        s = disk(1.0, h, ring=0.8, wall_layer=wall_layer(D, k, h))
        o = args.order
        t_asm = timed(lambda s=s, o=o: DriftOperator(s, params, order=o), args.repeat)
        op = DriftOperator(s, params, cache=1, order=o)
        dirs = iter(rng.uniform(-0.7, 0.7, (10 * args.repeat, 2)))
        t_solve = timed(lambda op=op, d=dirs: op.solve(next(d)), args.repeat)
        if o == 2:
            print(f"{h:7g} {op.n_dofs:7d} {t_asm:9.3f} {t_solve:8.3f}", flush=True)
            continue
        t_rot = timed(lambda s=s: DriftResponse(s, params), 1)
        t_grid = timed(lambda s=s: DriftResponse(s, params, n_theta=16, rotate=False), 1)
        R = DriftResponse(s, params)
        t_m = timed(lambda R=R: R.moments(F), 5 * args.repeat)
        t_w = timed(lambda R=R: R.weights(F), 5 * args.repeat)
        print(f"{h:7g} {s.n_dofs:7d} {t_asm:9.3f} {t_solve:8.3f} {t_rot:10.2f} {t_grid:10.2f} "
              f"{t_m:10.2e} {t_w:10.2e}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
