"""Start-up: a short ``tropism run`` against importing numpy and scipy.sparse, and the
price of the compiled time loop's kernels.

    python benchmarks/bench_start.py [--runs 15] [--skip-numba]

Measured as whole processes (``subprocess``, wall time, interleaved, medians of
``--runs``): ``tropism run fig5-Q1-C2.5 --set time.end=0.02 -o TMP --overwrite`` (two output times,
a run folder with VTK) against ``python -c "import numpy, scipy.sparse"``, the floor any
scientific Python command pays (issue 12's target: <= 1.3x). The project's bytecode is
compiled first (``compileall``, as a wheel install does, and as any first import does
unless ``PYTHONDONTWRITEBYTECODE`` is set, as on the machine these numbers were taken
on: without ``.pyc`` files every start compiles ~50 modules, ~50 ms). Then, unless
``--skip-numba``: in a fresh process, the seconds to import numba and load the compiled
time loop's kernels (:func:`coupling._fast.kernels` plus a first call) from a warm cache
and from a cold one (an empty ``NUMBA_CACHE_DIR``: compile and write), the
``STARTUP_WARM``/``STARTUP_COLD`` of :mod:`coupling._fast`'s ski-rental rule. Numpy's
BLAS runs single-threaded in every child (``OMP_NUM_THREADS=1`` and friends, the
``threadpoolctl`` limit of one thread): these commands do no BLAS work worth threads.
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
from pathlib import Path

from _timing import ONE_THREAD, compile_tree

PY = sys.executable
TROPISM = str(Path(PY).with_name("tropism"))
TARGET = 1.3

_LOAD = """
import time
t0 = time.perf_counter()
import tropism
from coupling import Simulation, _fast
sc = tropism.load_scenario("fig5-Q1-C2.5", {"time.end": 0.1, "output.vtk": False})
t1 = time.perf_counter()
Simulation(sc, compiled=True).run()
t2 = time.perf_counter()
assert _fast.loaded()
print(t2 - t1)
"""


def _wall(cmd, env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env=env)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--skip-numba", action="store_true")
    args = ap.parse_args(argv)
    env = {**os.environ, **ONE_THREAD}
    root = Path(__file__).resolve().parents[1]
    compile_tree(root)
    tmp = Path(tempfile.mkdtemp(prefix="bench-start-"))
    cmds = {
        "python -c 'import numpy, scipy.sparse'": [PY, "-c", "import numpy, scipy.sparse"],
        "tropism run fig5-Q1-C2.5 --set time.end=0.02": [
            TROPISM, "run", "fig5-Q1-C2.5", "--set", "time.end=0.02", "-o", str(tmp / "r"),
            "--overwrite"],
    }
    for cmd in cmds.values():  # warm the file cache and numba's/Python's caches
        _wall(cmd, env)
    times = {k: [] for k in cmds}
    for _ in range(args.runs):
        for name, cmd in cmds.items():
            times[name].append(_wall(cmd, env))
    med = {k: statistics.median(v) for k, v in times.items()}
    base, run = med.values()
    print(f"whole processes, wall, median of {args.runs} (1 BLAS thread):")
    for name, m in med.items():
        print(f"  {name:48s} {m:6.3f} s")
    print(f"  ratio {run / base:.2f}x (target <= {TARGET}x: "
          f"{'met' if run / base <= TARGET else 'missed'})")
    if not args.skip_numba:
        warm = [float(subprocess.run([PY, "-c", _LOAD], check=True, capture_output=True,
                                     text=True, env=env).stdout) for _ in range(3)]
        cold_dir = tmp / "numba-cache"
        cold = []
        for _ in range(2):
            shutil.rmtree(cold_dir, ignore_errors=True)
            cold.append(float(subprocess.run(
                [PY, "-c", _LOAD], check=True, capture_output=True, text=True,
                env={**env, "NUMBA_CACHE_DIR": str(cold_dir)}).stdout))
        print("compiled time loop: import numba, load the kernels, a 5-step run")
        print(f"  warm cache {statistics.median(warm):6.2f} s   cold cache (compile) "
              f"{statistics.median(cold):6.2f} s")
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
