"""Timing shared by the benchmark scripts (imported as a sibling module, the way the
validation scripts import ``_common``)."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

# the environment of a child process whose BLAS must run one thread (OpenMP, OpenBLAS, MKL)
ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
PACKAGES = ("coupling", "rod", "tissue", "tropism")


def compile_tree(root: Path) -> None:
    """Byte-compile the project's packages in the source tree ``root`` (as a wheel
    install does): where ``PYTHONDONTWRITEBYTECODE`` is set every child process would
    otherwise compile them again, and a whole-process timing would count it."""
    subprocess.run([sys.executable, "-m", "compileall", "-q",
                    *(str(Path(root) / p) for p in PACKAGES)], check=True)


def interleaved(fns: dict, repeat: int, clock=time.perf_counter, budget: float = 0.004) -> dict:
    """Median seconds per call of each ``fns[k]()``: ``repeat`` rounds, each round one
    batch of ~``budget`` s per function in turn, so that a burst of load from other
    processes hits every piece alike instead of one of them."""
    k = {}
    for name, fn in fns.items():
        fn()
        t0 = time.perf_counter()
        fn()
        k[name] = max(1, int(budget / max(time.perf_counter() - t0, 1e-7)))
    out = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = clock()
            for _ in range(k[name]):
                fn()
            out[name].append((clock() - t0) / k[name])
    return {name: statistics.median(v) for name, v in out.items()}
