"""Frame integrator (SI Eqs. 3-4): numpy reference vs compiled kernel vs batched ensemble.

    python benchmarks/bench_frames.py [--repeat 31] [--clock wall|cpu] [--quick]
                                      [--skip-startup]

Measured, in this order:

1. start-up (subprocesses, median of ``--runs``): ``python -c "import numpy,
   scipy.sparse"``; the same plus ``import numba``; in a process that has imported
   ``rod``: ``import numba``, importing the kernels (decoration, cache lookup), the
   first single-rod call and the first batched call, from a warm cache and from a cold
   one (an empty ``NUMBA_CACHE_DIR``: compile and write); and
   ``tropism run fig5-Q1-C2.5 --set time.end=0.02`` against the numpy + scipy import
   (the project's target: <= 1.3x);
2. per call of ``FrameIntegrator`` at n = 101, 201, 1001: numpy path, compiled path,
   and the raw compiled kernel (no argument checks), median microseconds; node-calls/s
   are nodes integrated per second, node-steps/s of a Heun step (two frame
   integrations) count the frames alone;
3. the ensemble axis: ``FrameIntegrator.many`` for B rods at n = 101, per rod.

Everything in-process runs under ``threadpool_limits(1)`` (one BLAS/OpenMP thread: the
per-core number; the sparse product and the small matrix products of the numpy path
would not gain from more threads at these sizes anyway). Variants are interleaved
round by round so that load from other processes hits them alike; ``--clock cpu`` times
by this thread's CPU time (``time.thread_time``), which is blind to being descheduled
on a loaded machine but not to a shared cache or core.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from _timing import interleaved
from threadpoolctl import threadpool_info, threadpool_limits

from rod import FrameIntegrator, _jit

PY = sys.executable


def _wall(cmd: list[str], runs: int, env=None) -> float:
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


_LOAD = """
import time
import numpy as np
from rod import FrameIntegrator, _jit
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
k = _jit.kernels()
t2 = time.perf_counter()
fi = FrameIntegrator(np.linspace(0, 1, 101), jit=True)
fi(np.zeros((101, 3)), 1.0)
t3 = time.perf_counter()
fi.many(np.zeros((2, 101, 3)), 1.0)
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3)
"""


def _child(code: str, env=None) -> list[float]:
    res = subprocess.run([PY, "-c", code], check=True, env=env, capture_output=True,
                         text=True)
    return [float(x) for x in res.stdout.split()[-4:]]


def _report_load(label: str, rows: list[list[float]]) -> None:
    med = [statistics.median(col) for col in zip(*rows, strict=True)]
    print(f"{label:<34} numba {med[0]:6.3f}  kernels {med[1]:6.3f}  first call "
          f"{med[2]:6.3f}  first many {med[3]:6.3f}  total {sum(med):6.3f} s")


def startup(runs: int) -> None:
    print(f"== start-up (subprocess wall time, median of {runs}) ==")
    base = _wall([PY, "-c", "import numpy, scipy.sparse"], runs)
    nb = _wall([PY, "-c", "import numpy, scipy.sparse, numba"], runs)
    print(f"python -c 'import numpy, scipy.sparse'       {base:7.3f} s")
    print(f"  + import numba                               {nb - base:+7.3f} s")
    _report_load("in-process, warm cache:", [_child(_LOAD) for _ in range(runs)])
    cold = []
    for _ in range(max(1, runs // 2)):
        d = tempfile.mkdtemp(prefix="numba-cold-")
        try:
            cold.append(_child(_LOAD, env={**os.environ, "NUMBA_CACHE_DIR": d}))
        finally:
            shutil.rmtree(d, ignore_errors=True)
    _report_load("in-process, cold cache (compile):", cold)
    tropism = shutil.which("tropism", path=os.path.dirname(PY))
    if tropism:
        out = tempfile.mkdtemp(prefix="bench-frames-")
        try:
            cmd = [tropism, "run", "fig5-Q1-C2.5", "-o", out, "--set", "output.vtk=false",
                   "--set", "time.end=0.02"]
            run = _wall(cmd, runs)
        finally:
            shutil.rmtree(out, ignore_errors=True)
        print(f"tropism run fig5-Q1-C2.5 time.end=0.02         {run:7.3f} s  "
              f"= {run / base:.2f}x the numpy + scipy import (target <= 1.3x)")


def per_call(ns, repeat: int, clock) -> None:
    print(f"== one FrameIntegrator call, order 4 (median of {repeat} rounds) ==")
    print(f"{'n':>5} {'path':<16} {'us/call':>9} {'M node-calls/s':>15} "
          f"{'M node-steps/s':>15}")
    rng = np.random.default_rng(0)
    k = _jit.kernels()
    R0, r0 = np.eye(3), np.zeros(3)
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        u = rng.normal(size=(n, 3))
        g = 1.0 + 0.1 * rng.random(n)
        fi = FrameIntegrator(S, jit=True)
        fns = {"numpy": lambda fi=fi, u=u, g=g: fi.reference(u, g, R0, r0)}
        if k is not None:
            s, r, R = np.empty(n), np.empty((n, 3)), np.empty((n, 3, 3))
            fns["compiled"] = lambda fi=fi, u=u, g=g: fi(u, g, R0, r0)
            fns["compiled (raw)"] = (lambda fi=fi, u=u, g=g, s=s, r=r, R=R: k.shape_into(
                u, g, fi.h, fi.order, fi._wts, fi._first, R0, r0, s, r, R))
        for name, t in interleaved(fns, repeat, clock).items():
            print(f"{n:5d} {name:<16} {1e6 * t:9.2f} {n / t / 1e6:15.2f} "
                  f"{n / (2 * t) / 1e6:15.2f}")


def ensemble(Bs, n: int, repeat: int, clock) -> None:
    print(f"== FrameIntegrator.many, n = {n}, order 4 (median of {repeat} rounds) ==")
    print(f"{'B':>5} {'path':<10} {'us/call':>10} {'us/rod':>8} {'M node-calls/s':>15}")
    rng = np.random.default_rng(1)
    S = np.linspace(0.0, 1.0, n)
    fi = FrameIntegrator(S, jit=True)
    compiled = _jit.kernels() is not None
    for B in Bs:
        u = rng.normal(size=(B, n, 3))
        g = 1.0 + 0.1 * rng.random((B, n))
        R0 = np.broadcast_to(np.eye(3), (B, 3, 3)).copy()
        r0 = np.zeros((B, 3))
        fns = {"numpy": lambda u=u, g=g, R0=R0, r0=r0: fi.many_reference(u, g, R0, r0)}
        if compiled:
            fns["compiled"] = lambda u=u, g=g, R0=R0, r0=r0: fi.many(u, g, R0, r0)
        for name, t in interleaved(fns, repeat, clock).items():
            print(f"{B:5d} {name:<10} {1e6 * t:10.1f} {1e6 * t / B:8.2f} "
                  f"{B * n / t / 1e6:15.2f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=31)
    p.add_argument("--runs", type=int, default=7, help="subprocess runs per start-up number")
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    p.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    p.add_argument("--skip-startup", action="store_true")
    args = p.parse_args(argv)
    clock = time.perf_counter if args.clock == "wall" else time.thread_time
    repeat = 5 if args.quick else args.repeat
    print(f"load average at start: {os.getloadavg()}; clock: {args.clock}")
    if _jit.kernels() is None:
        print(f"compiled kernel unavailable ({_jit.reason or 'disabled'}): numpy only")
    if not args.skip_startup:
        startup(2 if args.quick else args.runs)
    with threadpool_limits(1):
        libs = ", ".join(f"{d['internal_api']} {d['num_threads']} thread(s)"
                         for d in threadpool_info()) or "none"
        print(f"threadpool_limits(1): {libs}")
        per_call((101,) if args.quick else (101, 201, 1001), repeat, clock)
        ensemble((1, 8) if args.quick else (1, 2, 4, 8, 16, 32, 64, 128), 101, repeat,
                 clock)
    print(f"load average at end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
