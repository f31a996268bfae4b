"""Wall time of every preset (median of several runs), closed-form mode, no output files.

    python benchmarks/bench_presets.py [--repeat 3] [--match fig4] [--set KEY=VALUE ...]

Measures `coupling.simulate` on the loaded scenario (loading excluded), in-process.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from tropism import load_scenario, preset_names, simulate


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--match", default="")
    p.add_argument("--set", action="append", default=[])
    args = p.parse_args(argv)
    names = [n for n in preset_names() if args.match in n]
    total = 0.0
    print(f"{'preset':<32} {'median [s]':>10} {'min [s]':>8} {'steps':>6}")
    for name in names:
        sc = load_scenario(name, args.set)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            simulate(sc, progress=False)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        total += med
        steps = round(sc.time.end / sc.time.dt)
        print(f"{name:<32} {med:10.3f} {min(times):8.3f} {steps:6d}", flush=True)
    print(f"{'all ' + str(len(names)) + ' presets':<32} {total:10.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
