"""Wall time of ``tropism fit`` on the Moore root data: one model run, the mean-series fit
(starts, profiles), and every line on local Dask workers.

    python benchmarks/bench_fit.py [--lines 162] [--workers 2] [--repeat 5] [--skip-lines]

Measured in-process with ``time.perf_counter``: a model run is ``ScenarioModel(values)``
(set the keys, load, simulate 240 Heun steps of the 21-node root through the compiled
path, read the tip angle);
the mean fit is ``validation/data/moore2013/fit-mean.toml`` (4 parameters, 4 starts,
profile-likelihood intervals), its phases timed through the ``map`` the engine calls
(first the starts, then the profile sides); the lines are ``fit-lines.toml`` (one start
each from the mean fit's estimates, no profiles) on ``--workers`` local Dask processes,
Dask start-up included. With ``--lines`` < 162 the time of all 162 is extrapolated.
Targets: the mean fit <= 10 s, all lines on 2 workers <= 5 min.
"""

from __future__ import annotations

import argparse
import builtins
import statistics
import sys
import time
from pathlib import Path

import tropism
from tropism._fit import load_fit
from tropism._fit._model import prepare
from tropism._fit._run import fit_series
from tropism._scenario_io import tomllib

DATA = Path(__file__).resolve().parents[1] / "validation" / "data" / "moore2013"
TARGET_MEAN = 10.0
TARGET_LINES = 300.0


class _TimedMap:
    """The engine's ``map``, timing each call (call 1: the starts; call 2: profiles)."""

    def __init__(self):
        self.walls: list[float] = []

    def __call__(self, f, xs):
        t0 = time.perf_counter()
        out = list(builtins.map(f, xs))
        self.walls.append(time.perf_counter() - t0)
        return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lines", type=int, default=162)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--skip-lines", action="store_true")
    args = p.parse_args(argv)

    spec = load_fit(DATA / "fit-mean.toml")
    data = spec.series[""]
    model, *_ = prepare(spec, data)
    x0 = [q.start for q in spec.params]
    walls = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        model(x0)
        walls.append(time.perf_counter() - t0)
    per_run = statistics.median(walls)
    sc = model.scenario(x0)
    t0 = time.perf_counter()
    for _ in range(args.repeat):
        tropism.simulate(sc, progress=False, compiled=True)
    sim = (time.perf_counter() - t0) / args.repeat
    print(f"one model run: {per_run:.3f} s median of {args.repeat} (simulate {sim:.3f} s, "
          f"the rest {per_run - sim:+.3f} s: overrides, load, observable)")

    tm = _TimedMap()
    t0 = time.perf_counter()
    sf = fit_series(spec, data, map=tm, band=True)
    total = time.perf_counter() - t0
    s = sf.stats
    n_starts = sum(r.nfev for r in s.starts)
    n_prof = s.nfev_total - n_starts
    rest = total - sum(tm.walls)
    print(f"\nmean-series fit ({s.n} data, {s.p} parameters, {len(s.starts)} starts, profiles):")
    print(f"  {'part':<28} {'model runs':>10} {'wall [s]':>9} {'s/run':>7}")
    rows = [("starts (optimisations)", n_starts, tm.walls[0]),
            ("profiles (2p sides)", n_prof, tm.walls[1] if len(tm.walls) > 1 else 0.0),
            ("curve + band, Jacobian, rest", s.p + 1, rest)]
    for name, n, w in rows:
        print(f"  {name:<28} {n:>10d} {w:9.1f} {w / max(n, 1):7.3f}")
    ok_mean = total <= TARGET_MEAN
    print(f"  {'total':<28} {s.nfev_total + s.p + 1:>10d} {total:9.1f}   target "
          f"<= {TARGET_MEAN:g} s: {'met' if ok_mean else 'missed'}")

    if args.skip_lines:
        return 0
    fit = tomllib.loads((DATA / "fit-lines.toml").read_text())
    for q in fit["param"]:
        q["start"] = min(max(s.values()[q["key"]], q["bounds"][0]), q["bounds"][1])
    lines = sorted({*load_fit(fit, base=DATA).series})[: args.lines]
    fit["options"]["series"] = lines
    t0 = time.perf_counter()
    fr = tropism.fit(load_fit(fit, base=DATA), workers=args.workers)
    wall = time.perf_counter() - t0
    ok = [f for f in fr.fits.values() if f.stats is not None]
    runs = sum(f.stats.nfev_total for f in ok)
    full = wall * 162 / len(lines)
    print(f"\n{len(lines)} lines on {args.workers} workers: {wall:.1f} s ({runs} model runs, "
          f"{runs / len(lines):.0f} per line, {wall / len(lines):.2f} s per line)")
    ok_lines = full <= TARGET_LINES
    print(f"  all 162 lines: {full:.0f} s{' (extrapolated)' if len(lines) < 162 else ''}; "
          f"target <= {TARGET_LINES:g} s: {'met' if ok_lines else 'missed'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
