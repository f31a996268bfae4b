"""Wall time of one rod equilibrium solve (rod.Equilibrium.solve), cold and warm-started.

    python benchmarks/bench_equilibrium.py [--repeat 200] [--nodes 101 201 401]

What is measured, per grid size, as the median over ``--repeat`` calls in-process:
- free, cold: the Fig. 7 setting (horizontal-ish heavy stem, G = 2.5, gamma = 1.2,
  uhat2 = 0.3) from ``guess=None`` (u = uhat);
- free, warm: the same after a quasi-static step (uhat changed by ~1e-3, gamma by 1e-3,
  the base turned by 1e-3 rad), warm-started from the previous state: the cost of one
  time step of the coupled loop;
- contact, warm: a vertical stem (G = 0.1) pushed by the canopy corner (SI Sec. 6),
  the same small step, the contact warm-started.
The solver object is built once per grid (outside the timing). Newton iterations are
reported for each case.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from rod import Corner, Equilibrium, rotation_about

HORIZONTAL = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
UP = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _median(f, repeat: int) -> float:
    f()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench(n: int, repeat: int) -> None:
    S = np.linspace(0.0, 1.0, n)
    eq = Equilibrium(S)
    uhat = np.zeros((n, 3))
    uhat[:, 1] = 0.3
    step = 1e-3 * np.stack([np.sin(3 * S), np.cos(2 * S), S], axis=1)
    base1 = rotation_about((0.0, 1.0, 0.2), 1e-3) @ HORIZONTAL
    g, gy = (0.0, 0.0, -1.0), (0.0, -1.0, 0.0)

    def cold():
        return eq.solve(uhat, 1.2, 2.5, g, HORIZONTAL)

    prev = cold()

    def warm():
        return eq.solve(uhat + step, 1.201, 2.5, g, base1, guess=prev)

    corner = [Corner((0.02, 0.6, 0.0))]
    cprev = eq.solve(np.zeros((n, 3)), 1.0, 0.1, gy, UP, obstacles=corner)
    assert cprev.contact is not None

    def contact():
        return eq.solve(step, 1.001, 0.1, gy, UP, obstacles=corner, guess=cprev)

    for name, f in (("free, cold", cold), ("free, warm", warm), ("contact, warm", contact)):
        t = _median(f, repeat)
        print(f"{n:5d} {name:<14} {1e3 * t:11.3f} {f().iterations:10d}", flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=200)
    p.add_argument("--nodes", type=int, nargs="+", default=[101, 201, 401])
    args = p.parse_args(argv)
    print(f"{'nodes':>5} {'case':<14} {'median [ms]':>11} {'iterations':>10}")
    for n in args.nodes:
        bench(n, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
