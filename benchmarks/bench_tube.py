"""Wall time of the 3D tube reference (tissue._tube) at >= 20,000 unknowns.

    python benchmarks/bench_tube.py [--repeat 3]

The case of ``tests/test_tube.py::thin_stem_case`` (thin stem a = 0.02, h = a/5, 201
planes, 40 Crank-Nicolson steps), timed as the issue's budget asks (the reference within
60 s): the tube's own ``timings`` (assembly, steady GMRES, the BiCGSTAB steps) and the whole
case including the modal method, medians over ``--repeat`` runs, one BLAS thread
(threadpoolctl). The budget is reported, not asserted: tests check results, benchmarks
time them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the case lives in tests/

BUDGET_S = 60.0


def main(argv=None) -> int:
    from threadpoolctl import threadpool_limits

    from tests.test_tube import thin_stem_case

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args(argv)
    walls, parts = [], []
    with threadpool_limits(limits=1, user_api="blas"):
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            s, tb, _, _ = thin_stem_case()
            walls.append(time.perf_counter() - t0)
            parts.append(dict(tb.timings))
    med = {k: statistics.median(d[k] for d in parts) for k in parts[0]}
    wall = statistics.median(walls)
    print(f"tube: {tb.n_unknowns} unknowns ({s.n_dofs} section nodes x {tb.n_ax} planes), "
          f"one BLAS thread, median of {args.repeat}")
    print("  " + "  ".join(f"{k} {v:.2f} s" for k, v in med.items()))
    print(f"  whole case (tube + modal method, 40 steps): {wall:.2f} s; budget {BUDGET_S:.0f} s "
          f"-> {wall / BUDGET_S:.2f} of it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
