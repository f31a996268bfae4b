"""Wall time of the gravitropic presets in both transport modes (median of several runs).

    python benchmarks/bench_fem.py [--repeat 3] [--match fig4]

FEM time includes building the section mesh and the drift response (per run, as a user
pays it); imports are excluded (warmed up first). Target (issue 3): fem within 5x.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from coupling import Simulation
from tropism import load_scenario, preset_names


def _median(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--match", default="")
    args = p.parse_args(argv)
    names = [n for n in preset_names() if args.match in n
             and any(st.type == "gravitropism" for st in load_scenario(n).stimulus)]
    Simulation(load_scenario("fig4-s2-C1", {"transport.model": "fem", "time.end": 0.01}))
    print(f"{'preset':<28} {'closed [s]':>10} {'fem [s]':>8} {'setup [s]':>9} {'ratio':>6}")
    for name in names:
        cf = load_scenario(name)
        fe = load_scenario(name, {"transport.model": "fem"})
        t_cf = _median(lambda cf=cf: Simulation(cf).run(), args.repeat)
        t_fe = _median(lambda fe=fe: Simulation(fe).run(), args.repeat)
        t_set = _median(lambda fe=fe: Simulation(fe), args.repeat)
        print(f"{name:<28} {t_cf:10.3f} {t_fe:8.3f} {t_set:9.3f} {t_fe / t_cf:6.2f}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
