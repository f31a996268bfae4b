"""Closed-form time loop: per-step cost of the reference loop and of the compiled path.

    python benchmarks/bench_loop.py [--repeat 5] [--name fig5-Q1-C2.5] [--batch 8]
                                    [--clock wall|cpu]

Measured: fig5 (101 nodes, Heun, dt = 0.02, phototropism with its transport delay) run
in-process with ``time.end = 100`` and with ``time.end = 1``, VTK off, no observers
(``coupling.Simulation(sc, compiled=...).run()``, outputs every ``end/100``); the
difference of the two wall times over the difference of their step counts is the cost
of one step without the start-up, the outputs' share included (100 outputs each). Node-
steps/s = nodes x steps / s. The compiled kernels are loaded before timing (their start-
up is ``bench_start.py``'s). ``--batch B``: ``tropism.simulate_many`` on B copies of the
scenario with different ``C``, per rod. Rounds interleave the variants; medians of
``--repeat`` rounds. Everything under ``threadpool_limits(1)`` (one BLAS thread: the
per-core number). ``--clock cpu`` times by this thread's CPU time
(``time.thread_time``): blind to being descheduled on a loaded machine, not to sharing
its caches and cores. Issue 12's target: >= 5 M node-steps/s (~20 us per step at 101 nodes).
"""

from __future__ import annotations

import argparse
import statistics
import time

from threadpoolctl import threadpool_limits

import tropism
from coupling import Simulation, _fast

TARGET = 5e6


class _Count:
    def __init__(self):
        self.n = 0

    def step(self, sim):
        self.n += 1

    def steps(self, sim, count):
        self.n += count


def _timed(fn, clock=time.perf_counter) -> float:
    t0 = clock()
    fn()
    return clock() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--name", default="fig5-Q1-C2.5")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    args = ap.parse_args(argv)
    clock = time.perf_counter if args.clock == "wall" else time.thread_time

    long_, short = 100.0, 1.0
    scs = {end: tropism.load_scenario(args.name, {"time.end": end, "output.vtk": False})
           for end in (long_, short)}
    n = scs[short].rod.nodes
    counts = {}
    for end, sc in scs.items():
        c = _Count()
        Simulation(sc, compiled=True).run([c])  # also loads the kernels
        counts[end] = c.n
    steps = counts[long_] - counts[short]
    batch = {end: [tropism.load_scenario(args.name, {"time.end": end, "output.vtk": False,
                                                     "stimulus.0.C": 1.0 + 0.1 * i})
                   for i in range(args.batch)] for end in (long_, short)}
    tropism.simulate_many(batch[short])
    assert _fast.loaded()

    variants = {
        "reference": lambda end: Simulation(scs[end], compiled=False).run(),
        "compiled": lambda end: Simulation(scs[end], compiled=True).run(),
        f"compiled, batch of {args.batch} (per rod)": lambda end: tropism.simulate_many(
            batch[end]),
    }
    per = {k: 1.0 for k in variants}
    per[f"compiled, batch of {args.batch} (per rod)"] = float(args.batch)
    times = {k: [] for k in variants}
    with threadpool_limits(1):
        for _ in range(args.repeat):
            for name, fn in variants.items():
                t_long = _timed(lambda fn=fn: fn(long_), clock)
                t_short = _timed(lambda fn=fn: fn(short), clock)
                times[name].append((t_long - t_short) / steps / per[name])
    print(f"{args.name}: {n} nodes, {counts[long_]} vs {counts[short]} steps "
          f"(time.end {long_:g} vs {short:g}), VTK off, 1 BLAS thread, "
          f"{args.clock} clock, median of {args.repeat}")
    print(f"{'path':34s} {'us/step':>10s} {'M node-steps/s':>15s}")
    ref = statistics.median(times["reference"])
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:34s} {m * 1e6:10.2f} {n / m / 1e6:15.2f}   ({ref / m:.0f}x)")
    best = statistics.median(times["compiled"])
    ok = n / best >= TARGET
    print(f"target >= {TARGET / 1e6:g} M node-steps/s (one rod, compiled): "
          f"{'met' if ok else 'missed'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
