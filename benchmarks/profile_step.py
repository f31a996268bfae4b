"""Where one time step of a closed-form preset goes: frames, laws, delay line, Heun, output.

    python benchmarks/profile_step.py [--preset fig5-Q1-C2.5] [--repeat 15]

Times each piece of ``Simulation.step`` in isolation, in-process, on a simulation warmed
up to ``t = 2`` (the delay line filled), one BLAS thread (``threadpool_limits(1)``):
median microseconds per call over ``--repeat`` batches, each long enough to dwarf the
timer. The pieces are the calls the loop makes: per Heun step two stages, each
``curvature_and_stretch`` + ``configuration`` (the frame integrator) + every law's
``rate``; the rest of ``rates`` and of ``step`` (dict arithmetic, finiteness checks) is
what remains of the measured totals. ``observe`` (an output time) is reported per call
and amortised over ``time.output_every / time.dt`` steps.
"""

from __future__ import annotations

import argparse
import os
import sys

from _timing import interleaved
from threadpoolctl import threadpool_limits

from coupling import Simulation
from coupling._laws import Context
from tropism import load_scenario


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="fig5-Q1-C2.5")
    p.add_argument("--repeat", type=int, default=41)
    p.add_argument("--frames", choices=("auto", "numpy", "compiled"), default="auto",
                   help="path of the frame integrator (auto: as a run would, from t = 0)")
    args = p.parse_args(argv)
    from rod import _jit

    if args.frames == "numpy":
        _jit.ENABLED = False
    elif args.frames == "compiled":
        _jit.THRESHOLD = 0  # the auto integrator switches at its first call
    sc = load_scenario(args.preset, {"output.vtk": False})
    sim = Simulation(sc)
    if sim.mechanics.loaded or sim.sources:
        print("this profile is for closed-form presets without loads", file=sys.stderr)
        return 2
    dt = sc.time.dt
    with threadpool_limits(1):
        while sim.t < 2.0:
            sim.step(dt)
        t, y = sim.t, sim.state
        uhat, gamma = sim.curvature_and_stretch(t, y)
        u, shape = sim.mechanics.configuration(t, uhat, gamma)
        ctx = Context(t=t, shape=shape, u=u, uhat=uhat, gamma=gamma, accepted=False)
        n = sim.S.size
        fns = {
            "step (whole Heun step)": lambda: sim.step(dt),
            "rates (one stage)": lambda: sim.rates(t, y),
            "  configuration (frames)": lambda: sim.mechanics.configuration(t, uhat, gamma),
            "  curvature_and_stretch": lambda: sim.curvature_and_stretch(t, y),
        }
        for law in sim.laws:
            fns[f"  {type(law).__name__}.rate"] = lambda law=law: law.rate(ctx)
            if hasattr(law, "delay"):
                s = shape.s
                tq = t - (s[-1] - s) / law.U
                now = law.light.signal(t, shape)
                fns["    DelayLine.sample"] = (
                    lambda law=law, tq=tq, now=now: law.delay.sample(tq, t, now))
                fns["    signal (tip)"] = lambda law=law: law.light.signal(t, shape)
        fns["observe (per output)"] = sim.observe
        rows = {k: 1e6 * v for k, v in interleaved(fns, args.repeat).items()}
    stage = rows["rates (one stage)"]
    laws = sum(v for k, v in rows.items() if k.endswith(".rate"))
    frames = rows["  configuration (frames)"]
    cs = rows["  curvature_and_stretch"]
    step = rows["step (whole Heun step)"]
    every = max(1, round(sc.time.output_interval / dt))
    per_step = step + rows["observe (per output)"] / every
    print(f"{args.preset}: n = {n} nodes, dt = {dt}, scheme {sc.time.scheme}, "
          f"frames {args.frames}, one BLAS thread, median of {args.repeat} interleaved "
          f"rounds, load average {os.getloadavg()[0]:.1f}")
    print(f"{'piece':<36} {'us/call':>9}")
    for k, v in rows.items():
        print(f"{k:<36} {v:9.1f}")
    print(f"{'  rest of rates (Context, zeros, dict)':<36} {stage - frames - laws - cs:9.1f}")
    print(f"{'rest of step (Heun dicts, checks)':<36} {step - 2 * stage:9.1f}")
    print(f"per step with an output every {every} steps: {per_step:.1f} us = "
          f"{n / per_step:.3f} M node-steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
