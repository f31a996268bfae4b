"""The compiled path of the time loop: which runs take it, and the stepper that does.

A closed-form scenario without loads (no self-weight, no obstacle, no FEM source) is a
state ``uhat`` ``(n, 3)`` (and ``gamma`` under the tip growth law) advanced by laws that
read the rod's shape: :mod:`coupling._fast_kernels` does whole stretches of steps of such
a run in one compiled call, for one rod or a batch of rods that share a grid and a step
sequence. :class:`Simulation` stays the reference: it decides once per run whether the
run is eligible (:func:`ineligible`) and worth compiling (:func:`worth_compiling`), and
then hands its stretches of steps (:meth:`Simulation.advance_to`) and its observations to
a :class:`FastStepper`; any later call of its own stepping takes the state back
(:meth:`FastStepper.release`).

When compiling pays: numba costs a fixed start-up (``import numba`` and loading the
cached kernels, :data:`STARTUP_WARM`; compiling them where the cache is cold,
:data:`STARTUP_COLD`, measured by ``benchmarks/bench_start.py``) and then saves nearly
all of the reference's time per stage (:data:`REFERENCE_STAGE`, measured by
``benchmarks/bench_loop.py``). A run takes the compiled path when its estimated reference
time exceeds the start-up (the ski-rental rule: at most twice the better choice in
hindsight). The choice depends on the run alone (and on whether the cache is warm), not
on what the process ran before, so that a scenario gives the same bits in any process;
``compiled=True`` forces it (fits, sweeps, ensembles), ``False`` (or
``TROPISM_NO_JIT=1``) forbids it.

One module of ~690 lines: :class:`FastStepper` is one class (a simulation's laws packed
into the kernels' slots, its stretches of steps, its frames unpacked), and the policy
before it decides when it runs.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from rod import Metrics, RodShape

from ._errors import SimulationError
from ._laws import GravitropismLaw, NutationLaw, PhototropismLaw, ThigmotropismLaw
from ._limits import MAX_TURN, ORTHO_TOL, unit
from ._result import Frame, Result, output_times
from ._result import notify as _notify
from ._signals import BREAKPOINT_SNAP

__all__ = ["FastStepper", "ineligible", "worth_compiling", "kernels", "batch_key",
           "batchable", "run_batch", "STARTUP_WARM", "STARTUP_COLD", "REFERENCE_STAGE",
           "cache_is_warm"]

# seconds: import numba and load the cached frame and stage kernels (bench_start.py:
# 0.35 s on the 2-core machine, shared)
STARTUP_WARM = 0.35
# seconds: compile them (an empty cache: a fresh install, a new numba; bench_start.py:
# 20 s)
STARTUP_COLD = 20.0
# seconds per stage of the reference loop, a + b n (bench_loop.py: 115-185 us per stage
# at n = 101, the load deciding)
REFERENCE_STAGE = (1.0e-4, 0.3e-6)
# node-steps of the batch per compiled call of a whole run (~0.05-0.2 s): the observers
# hear of the outputs after each such chunk
CHUNK = 2_000_000
# the Frenet floor of Simulation.observe (rod.frenet's default)
_FLOOR = 1e-10

_LAW_CODES = {GravitropismLaw: 0, PhototropismLaw: 1, NutationLaw: 2, ThigmotropismLaw: 3}
_kernels = None


def kernels():
    """The compiled stage kernels (:mod:`coupling._fast_kernels`, imports numba), or
    ``None`` where numba is off or missing (:mod:`rod._jit`)."""
    global _kernels
    from rod import _jit

    if not _jit.ENABLED or _jit.kernels() is None:
        return None
    if _kernels is None:
        from . import _fast_kernels

        _kernels = _fast_kernels
    return _kernels


def ineligible(sim) -> str | None:
    """Why ``sim`` cannot take the compiled path (``None``: it can): FEM sources, loads
    or obstacles, laws it does not know (a subclass of :class:`Simulation` that changes
    the stepping keeps the Python loop too: ``Simulation._own_stepping``)."""
    if sim.sources or sim.growth_field is not None:
        return "FEM auxin sources"
    if sim.sc.time.strict:
        return "time.strict (a resolution problem stops the run at its step)"
    if sim.mechanics.loaded:
        return "loads or obstacles (the Kirchhoff equilibrium)"
    if sim.contact.poles or sim.contact.events or sim.contact.held_gamma is not None:
        return "pole contact events"
    for law in sim.laws:
        if type(law) not in _LAW_CODES:
            return f"law {type(law).__name__}"
    return None


def _steps(sim) -> int:
    sc = sim.sc
    times = output_times(sc.time.end, sc.time.output_interval)
    dt = sc.time.dt
    return int(sum(max(1, math.ceil((b - a) / dt - 1e-9))
                   for a, b in zip(times[:-1], times[1:], strict=True)))


def cache_is_warm() -> bool:
    """Whether the stage kernels look compiled in numba's cache next to this module (a
    cache index newer than the source), judged without importing numba."""
    src = Path(__file__).with_name("_fast_kernels.py")
    try:
        stamp = src.stat().st_mtime
        return any(p.stat().st_mtime >= stamp
                   for p in (src.parent / "__pycache__").glob("_fast_kernels.advance-*.nbi"))
    except OSError:
        return False


def _estimate(sim) -> float:
    """Seconds the reference loop would take for ``sim``'s run (:data:`REFERENCE_STAGE`)."""
    a, b = REFERENCE_STAGE
    stages = 1 if sim.sc.time.scheme == "euler" else 2
    return _steps(sim) * stages * (a + b * sim.S.size)


def worth_compiling(sim, compiled: bool | None = None) -> bool:
    """Whether ``sim``'s run should take the compiled path (see the module docstring)."""
    if compiled is False or ineligible(sim) is not None:
        return False
    if compiled is None:
        price = STARTUP_WARM if cache_is_warm() else STARTUP_COLD
        if _estimate(sim) < price:
            return False
    return kernels() is not None


def drives(observers) -> bool:
    """Whether a run with these observers can go many output times per compiled call
    (:meth:`FastStepper.drive`): none of them wants to hear of each step as it is taken
    (``step`` without ``steps``)."""
    return not any(getattr(ob, "step", None) is not None and getattr(ob, "steps", None) is None
                   for ob in observers)


def batchable(sim) -> bool:
    """Whether ``sim`` can be stepped in a batch (:func:`run_batch`): eligible, and numba
    available."""
    return worth_compiling(sim, compiled=True)


def batch_key(sim) -> tuple:
    """What rods must share to be stepped in one batch: grid, Magnus order, time scheme
    and steps, output times, the growth law's kind, and the kinds and latencies of the
    laws (which place the breakpoints)."""
    sc = sim.sc
    return (sim.S.size, float(sim.S[-1]), sim.mechanics.frames.order, sc.time.scheme,
            sc.time.dt, sc.time.end, sc.time.output_interval, sim.tip_growth,
            tuple((_LAW_CODES[type(law)], law.lag.latency) for law in sim.laws))


def _law_row(law, p: np.ndarray, k) -> None:
    """Fill the slots of one law (the layout of :mod:`coupling._fast_kernels`)."""
    p[k.C_], p[k.LAT], p[k.START], p[k.TOL] = (law.spec.C, law.lag.latency, law.lag.start,
                                               law.lag.tol)
    sp = law.spec
    if isinstance(law, GravitropismLaw):
        p[k.G0:k.G0 + 3] = law.g
        return
    p[k.U_], p[k.Q_] = sp.U, sp.Q
    if isinstance(law, PhototropismLaw):
        light = sp.light
        if light.position is not None:
            p[k.L_KIND], p[k.L_P0:k.L_P0 + 3] = 0, light.position
        elif light.direction is not None:
            p[k.L_KIND], p[k.L_P0:k.L_P0 + 3] = 1, unit(light.direction)
        else:
            p[k.L_KIND], p[k.L_R], p[k.L_Y] = 2, light.R, light.Y
        p[k.L_OMEGA] = light.omega if light.omega is not None else 0.0
        p[k.L_DAYNIGHT] = sp.intensity == "day-night"
        p[k.L_RADIUS] = law.light.radius
    elif isinstance(law, NutationLaw):
        p[k.N_SC], p[k.N_TH0], p[k.N_OM], p[k.N_AL], p[k.N_OMH] = (
            law.S_c, sp.theta0, sp.omega, sp.alpha, sp.omega_hat)
    else:
        p[k.T_OM], p[k.T_SC], p[k.T_PSI], p[k.T_DECAY] = sp.omega, sp.contact, sp.angle, sp.decay


class FastStepper:
    """The state of a batch of eligible simulations, stepped by the compiled kernels.

    Parameters
    ----------
    sims
        Simulations with one :func:`batch_key`, at one time; their state, frozen masks
        and delay lines are taken over (:meth:`adopt`).
    """

    def __init__(self, sims):
        k = kernels()
        if k is None:
            raise RuntimeError("the compiled path needs numba")
        self.k = k
        self.sims = list(sims)
        s0 = self.sims[0]
        if any(batch_key(s) != batch_key(s0) for s in self.sims[1:]):
            raise ValueError("a batch needs one grid, step sequence and law layout")
        B, n = len(self.sims), s0.S.size
        fi = s0.mechanics.frames
        self.S, self.h, self.order = s0.S, fi.h, fi.order
        self.wts, self.first = fi._wts, fi._first
        self.heun = s0.sc.time.scheme != "euler"
        self.tip = s0.tip_growth
        self.ltype = np.array([_LAW_CODES[type(law)] for law in s0.laws], dtype=np.int64)
        self.lpar = np.zeros((B, len(s0.laws), k.N_LAW_SLOTS))
        self.rpar = np.zeros((B, k.N_ROD_SLOTS))
        self._photo = [i for i, law in enumerate(s0.laws) if isinstance(law, PhototropismLaw)]
        self._grav = [i for i, law in enumerate(s0.laws)
                      if isinstance(law, GravitropismLaw) and law.lag]
        for b, sim in enumerate(self.sims):
            for i, law in enumerate(sim.laws):
                _law_row(law, self.lpar[b, i], k)
                if isinstance(law, GravitropismLaw):
                    self.lpar[b, i, k.G_HIST] = -1.0
            for q, i in enumerate(self._photo):
                self.lpar[b, i, k.L_DELAY] = q
            for q, i in enumerate(self._grav):
                self.lpar[b, i, k.G_HIST] = q
            sc, rp = sim.sc, self.rpar[b]
            rp[k.R_BASE:k.R_BASE + 9] = sim.mechanics._base_R0.ravel()
            rp[k.R_POS:k.R_POS + 3] = sim.mechanics.base_r
            rp[k.R_SPIN] = sc.rod.base_rotation.rate
            rp[k.R_GROW] = sc.growth.rate
            rp[k.R_XI] = sim.xi
            rp[k.R_KHAT] = math.nan if sim.contact.khat is None else sim.contact.khat
            g = sc.growth
            rp[k.R_TIP:k.R_TIP + 5] = g.beta, g.delta_C, g.Q, g.U, g.A_star
            up = np.asarray(sim.vertical, dtype=float)
            rp[k.R_UP:k.R_UP + 3] = up / np.linalg.norm(up)
        self.uhat = np.zeros((B, n, 3))
        self.gamma = np.ones((B, n))
        self.frozen = np.zeros((B, n), dtype=bool)
        self.acc_s = np.zeros((B, n))
        self.acc_r = np.zeros((B, n, 3))
        self.acc_R = np.zeros((B, n, 3, 3))
        self.valid = np.zeros(B, dtype=bool)
        self.t_rod = np.zeros(B)
        self.done = np.zeros(B, dtype=np.int64)
        self.status = np.zeros(B, dtype=np.int64)
        self.err = np.zeros((B, 2))
        self.gam_out = np.ones((B, n))
        self.kappa = np.zeros((B, n))
        self.tau = np.zeros((B, n))
        self.met = np.zeros((B, 3))
        self.guard = np.full((B, k.N_GUARD_SLOTS), math.nan)
        self.guard[:, [k.G_SEG, k.G_TURN]] = 0.0
        self._reported: list[set[str]] = [set() for _ in range(B)]
        # a batch (simulate_many): errors stay in `status`, the first simulation plans
        # the steps, and the others get their state back only at the end (`_mark`)
        self.batch = False
        # the times where a rate switches on (latencies ending): fixed without events
        self._breakpoints = s0.breakpoints()
        self.adopt()

    # -- the Python objects' state ------------------------------------------------------

    def _lines(self, sim):
        return ([sim.laws[i].delay for i in self._photo],
                [sim.laws[i].history for i in self._grav])

    def adopt(self) -> None:
        """Take the simulations' state: time, ``uhat`` (and ``gamma``), the frozen mask
        and the delay lines' histories."""
        B, n = len(self.sims), self.S.size
        lines = [self._lines(sim) for sim in self.sims]
        cap_p = max([256] + [dl._t.size for ph, _ in lines for dl in ph])
        cap_g = max([256] + [dl._t.size for _, gr in lines for dl in gr])
        Kp, Kg = len(self._photo), len(self._grav)
        self.ph_t = np.zeros((B, Kp, cap_p))
        self.ph_v = np.zeros((B, Kp, cap_p, 2))
        self.ph_nc = np.zeros((B, Kp, 2), dtype=np.int64)
        self.ph_h = np.zeros((B, Kp))
        self.gr_t = np.zeros((B, Kg, cap_g))
        self.gr_v = np.zeros((B, Kg, cap_g, 2 * n))
        self.gr_nc = np.zeros((B, Kg, 2), dtype=np.int64)
        for b, (sim, (ph, gr)) in enumerate(zip(self.sims, lines, strict=True)):
            self.uhat[b] = sim.state["uhat"]
            if self.tip:
                self.gamma[b] = sim.state["gamma"]
            self.frozen[b] = sim.contact.frozen
            for q, dl in enumerate(ph):
                m = dl._n
                self.ph_t[b, q, :m], self.ph_v[b, q, :m] = dl._t[:m], dl._v[:m]
                self.ph_nc[b, q] = m, dl._t.size
                self.ph_h[b, q] = dl.horizon
            for q, dl in enumerate(gr):
                m = dl._n
                self.gr_t[b, q, :m], self.gr_v[b, q, :m] = dl._t[:m], dl._v[:m]
                self.gr_nc[b, q] = m, dl._t.size
        self.t = float(self.sims[0].t)
        self.valid[:] = False
        self._mark()

    def _mark(self) -> None:
        """Hand the state to the simulations (copies; :meth:`current` checks them)."""
        for b, sim in enumerate(self.sims):
            y = {"uhat": self.uhat[b].copy()}
            if self.tip:
                y["gamma"] = self.gamma[b].copy()
            sim.state = y
            if sim.contact.khat is not None:
                sim.contact.frozen[:] = self.frozen[b]
        self._given = [(sim.state, sim.t) for sim in self.sims]

    def current(self) -> bool:
        """Whether the simulations still hold the state this stepper gave them (else
        something stepped or changed them: :meth:`adopt` again)."""
        return all(sim.state is y and sim.t == t
                   for sim, (y, t) in zip(self.sims, self._given, strict=True))

    def release(self) -> None:
        """Give the delay lines' histories back to the laws' :class:`DelayLine` objects,
        so that the Python loop can go on from here."""
        for b, sim in enumerate(self.sims):
            ph, gr = self._lines(sim)
            for q, dl in enumerate(ph):
                m, cap = self.ph_nc[b, q]
                dl._t, dl._v = np.empty(cap), np.empty((cap, 2))
                dl._t[:m], dl._v[:m], dl._n = self.ph_t[b, q, :m], self.ph_v[b, q, :m], int(m)
                dl.horizon = float(self.ph_h[b, q])
            for q, dl in enumerate(gr):
                m, cap = self.gr_nc[b, q]
                dl._t, dl._v = np.empty(cap), np.empty((cap, dl.dim))
                dl._t[:m], dl._v[:m], dl._n = self.gr_t[b, q, :m], self.gr_v[b, q, :m], int(m)

    # -- stepping -----------------------------------------------------------------------

    def _grow(self) -> None:
        """Double the room of the delay lines (a kernel call returned ``ROOM``)."""
        for name in ("ph_t", "ph_v", "gr_t", "gr_v"):
            a = getattr(self, name)
            b = np.zeros(a.shape[:2] + (2 * a.shape[2],) + a.shape[3:])
            b[:, :, : a.shape[2]] = a
            setattr(self, name, b)

    def run(self, n_steps: int, h: float, t_end: float) -> None:
        """``n_steps`` steps of size ``h`` of every rod from :attr:`t`, then time
        ``t_end`` (the loop's snapped time) and the shape there; failed rods keep their
        status (:meth:`error`)."""
        k = self.k
        ok = self.status == k.OK
        self.t_rod[ok] = self.t
        self.done[:] = 0
        while True:
            k.advance(n_steps, h, t_end, self.heun, self.tip, self.S, self.h, self.order,
                      self.wts, self.first, self.ltype, self.lpar, self.rpar, self.uhat,
                      self.gamma, self.frozen, self.acc_s, self.acc_r, self.acc_R,
                      self.valid, self.t_rod, self.done, self.status, self.err, self.ph_t,
                      self.ph_v, self.ph_nc, self.ph_h, self.gr_t, self.gr_v, self.gr_nc,
                      self.guard, MAX_TURN)
            if not (self.status == k.ROOM).any():
                break
            self._grow()
        self.t = float(t_end)
        for b in range(len(self.sims)):
            self.report(b)

    def report(self, b: int) -> None:
        """Tell simulation ``b``'s :class:`~coupling.RunGuard` what the kernels watched in
        its steps: the resolution warnings of the first steps beyond ``MAX_TURN`` (one
        per kind, in time order, both in one when in the same step), the largest turns."""
        k, gd, guard = self.k, self.guard[b], self.sims[b].guard
        events = []
        for kind, (ti, di, vi) in (("space", (k.G_SPACE_T, k.G_SPACE_DT, k.G_SPACE_V)),
                                   ("time", (k.G_TIME_T, k.G_TIME_DT, k.G_TIME_V))):
            if not math.isnan(gd[ti]) and kind not in self._reported[b]:
                self._reported[b].add(kind)
                events.append((float(gd[ti]), float(gd[di]), kind, float(gd[vi])))
        events.sort()
        i = 0
        while i < len(events):
            t, dt, kind, v = events[i]
            seg, turn = (v, 0.0) if kind == "space" else (0.0, v)
            if i + 1 < len(events) and events[i + 1][0] == t:  # the same step
                seg = turn = 0.0
                for _, _, kd, vv in events[i:i + 2]:
                    seg, turn = (vv, turn) if kd == "space" else (seg, vv)
                i += 1
            guard.note(t, dt, seg, turn)
            i += 1
        guard.segment_turn = max(guard.segment_turn, float(gd[k.G_SEG]))
        guard.step_turn = max(guard.step_turn, float(gd[k.G_TURN]))

    def error(self, b: int) -> SimulationError | None:
        """The error that stopped rod ``b``, worded as the reference loop (its guard)
        words it."""
        k, st = self.k, int(self.status[b])
        t, v = self.err[b]
        if st == k.OK:
            return None
        self.report(b)
        cause = self.sims[b].guard.cause()
        states = {k.UHAT_NONFINITE: ("state", "intrinsic curvature uhat"),
                  k.GAMMA_NONFINITE: ("state", "stretch gamma"),
                  k.PRED_UHAT_NONFINITE: ("predicted state", "intrinsic curvature uhat"),
                  k.PRED_GAMMA_NONFINITE: ("predicted state", "stretch gamma")}
        if st in states:
            what, name = states[st]
            return SimulationError(f"the {what} ({name}) became non-finite at "
                                   f"t = {t:.6g}; {cause}")
        if st == k.FRAME_NONFINITE:
            return SimulationError(f"the {k.FRAME_QUANTITIES[int(v)]} became non-finite "
                                   f"at t = {t:.6g}; {cause}")
        if st == k.FRAME_ORTHO:
            return SimulationError(f"the frames lost orthonormality at t = {t:.6g} "
                                   f"(|R^T R - I| = {v:.3g} > {ORTHO_TOL:g}); {cause}")
        if st == k.GAMMA_ZERO:
            return SimulationError(f"the growth stretch reached zero at t = {t:.6g} "
                                   "(SI Eq. 42 gives negative growth here)")
        return SimulationError(f"the tip reached the light at t = {t:.6g} "
                               f"(distance {v:.3g} <= stem radius)")

    def observe(self) -> None:
        """Output quantities at :attr:`t` into ``gam_out, kappa, tau, met``."""
        if not self.valid.all():  # the shape of the state now (the first output)
            self.run(0, 0.0, self.t)
        self.k.observe(self.S, self.rpar, self.uhat, self.gamma, self.tip, self.t,
                       self.acc_R, _FLOOR, self.gam_out, self.kappa, self.tau, self.met)

    # -- one simulation: Simulation.advance_to and Simulation.observe -------------------

    def plan(self, sim, target: float, t: float | None = None
             ) -> list[tuple[int, float, float]]:
        """The steps of :meth:`Simulation.advance_to` from ``sim.t`` to ``target`` as
        stretches ``(count, size, end)`` of equal steps: the grid of equal steps no longer
        than ``time.dt``, a step holding a breakpoint split there, with the reference's
        arithmetic on the times (so that both paths step at the same times, bit for bit).
        The breakpoints (latencies ending) are fixed: the compiled path has no events.
        ``t``: the start (default ``sim.t``)."""
        dt = sim.sc.time.dt
        snap = BREAKPOINT_SNAP * dt
        t = sim.t if t is None else t
        bps = [b for b in self._breakpoints if b > t]
        n_sub = max(1, math.ceil((target - t) / dt - 1e-9))
        h = (target - t) / n_sub
        if not any(t < b < target for b in bps):
            return [(n_sub, h, float(target))]  # no step to split
        out: list[list] = []

        def take(size, end):
            if out and out[-1][1] == size:
                out[-1][0] += 1
                out[-1][2] = end
            else:
                out.append([1, size, end])

        for _ in range(n_sub):
            t_next = t + h
            split = False
            while True:
                bp = next((b for b in bps if t < b < t_next - snap), None)
                size = h if not (split or bp is not None) else (
                    (t_next if bp is None else bp) - t)
                t = t + size
                take(size, t)
                if bp is None:
                    break
                split = True
                if t >= t_next - snap:
                    break
        out[-1][2] = float(target)
        return [(int(c), float(s), float(e)) for c, s, e in out]

    def advance_to(self, sim, target: float, observers=()) -> None:
        """:meth:`Simulation.advance_to` of ``sim``, the stepper's first simulation (in a
        batch, of every simulation: they share the step sequence); reports to
        ``observers`` (``steps(sim, k)`` after each stretch, or ``step(sim)`` after each
        step, then taken one compiled call each)."""
        if not self.batch and not self.current():
            self.adopt()
        each = [ob for ob in observers
                if getattr(ob, "step", None) is not None and getattr(ob, "steps", None) is None]
        for count, size, end in self.plan(sim, target):
            if each:
                t = self.t
                for i in range(count):
                    t = end if i == count - 1 else t + size
                    self._go(sim, 1, size, t)
                    for ob in each:
                        ob.step(sim)
                continue
            self._go(sim, count, size, end)
            for ob in observers:
                f = getattr(ob, "steps", None)
                if f is not None:
                    f(sim, count)
        sim.t = float(target)

    def _go(self, sim, n: int, h: float, t_end: float) -> None:
        self.run(n, h, t_end)
        if not self.batch:
            err = self.error(0)
            if err is not None:
                raise err
        for s in self.sims if self.batch else (sim,):
            s.t = float(t_end)
        if not self.batch:
            self._mark()

    def plan_run(self, times) -> tuple[np.ndarray, ...]:
        """The stretches of a whole run from :attr:`t` through the output times
        ``times[1:]`` (:meth:`plan` for each), as the arrays ``counts, sizes, ends, marks``
        of :func:`coupling._fast_kernels.advance_outputs`; the first stretch (no steps)
        gives the output at ``times[0]``."""
        sim = self.sims[0]
        rows = [(0, 0.0, float(times[0]), 0)]
        t = float(times[0])
        for i, target in enumerate(times[1:], 1):
            stretches = self.plan(sim, float(target), t)
            rows += [(c, s, e, -1) for c, s, e in stretches[:-1]]
            c, s, e = stretches[-1]
            rows.append((c, s, e, i))
            t = float(target)
        counts, sizes, ends, marks = zip(*rows, strict=True)
        return (np.array(counts, dtype=np.int64), np.array(sizes), np.array(ends),
                np.array(marks, dtype=np.int64))

    def drive(self, times, observers, stop_on_error: bool = False) -> list:
        """Run every simulation through the output times ``times`` (``times[0]`` =
        :attr:`t`), many output times per compiled call
        (:func:`coupling._fast_kernels.advance_outputs`), in chunks of about
        :data:`CHUNK` node-steps after each of which the observers hear of the steps
        (``steps``) and the outputs (``output``) of the chunk: run folders are written as
        the run goes.

        Returns, per simulation, ``(outputs, error)``: the arrays of its output rows
        (:meth:`result`) and the :class:`SimulationError` that stopped it, or ``None``.
        With ``stop_on_error`` the first error stops the drive at the end of its chunk.
        """
        k = self.k
        B, n, m = len(self.sims), self.S.size, len(times)
        counts, sizes, ends, marks = self.plan_run(times)
        o = (np.empty((B, m, n)), np.empty((B, m, n, 3)), np.empty((B, m, n, 3, 3)),
             np.empty((B, m, n, 3)), np.empty((B, m, n)), np.empty((B, m, n)),
             np.empty((B, m, n)), np.empty((B, m, 3)))
        n_out = np.zeros(B, dtype=np.int64)
        told = [0] * B
        errors: list = [None] * B
        ok = self.status == k.OK
        self.t_rod[ok] = self.t
        self.done[:] = 0
        Q = counts.size
        work = np.cumsum((counts + 1) * n * B)
        q = 0
        while q < Q:
            e = int(np.searchsorted(work, work[q] + CHUNK, side="right"))
            e = min(max(e, q + 1), Q)
            r = q
            while r < e:
                r = q + k.advance_outputs(
                    counts[q:e], sizes[q:e], ends[q:e], marks[q:e], r - q, self.heun,
                    self.tip, self.S, self.h, self.order, self.wts, self.first, self.ltype,
                    self.lpar, self.rpar, self.uhat, self.gamma, self.frozen, self.acc_s,
                    self.acc_r, self.acc_R, self.valid, self.t_rod, self.done, self.status,
                    self.err, self.ph_t, self.ph_v, self.ph_nc, self.ph_h, self.gr_t,
                    self.gr_v, self.gr_nc, self.guard, MAX_TURN, ORTHO_TOL, _FLOOR,
                    self.gam_out, self.kappa, self.tau, self.met, n_out, *o)
                if r < e:
                    self._grow()
            self.t = float(ends[e - 1])
            steps = int(counts[q:e].sum())
            for b, sim in enumerate(self.sims):
                if errors[b] is not None:
                    continue
                sim.t = self.t
                self.report(b)
                errors[b] = self.error(b)
                for ob in observers[b]:
                    fn = getattr(ob, "steps", None)
                    if fn is not None and steps:
                        fn(sim, steps)
                for i in range(told[b], int(n_out[b])):
                    frame = self._frame_at(sim, o, b, i, float(times[i]))
                    for ob in observers[b]:
                        fn = getattr(ob, "output", None)
                        if fn is not None:
                            fn(sim, frame)
                told[b] = int(n_out[b])
            q = e
            if stop_on_error and any(err is not None for err in errors):
                break
        self._mark()
        return [(tuple(a[b] for a in o), errors[b]) for b in range(B)]

    @staticmethod
    def _frame_at(sim, o, b: int, i: int, t: float) -> Frame:
        s, r, R, uh, g, ka, ta, met = (a[b, i] for a in o)
        shape = RodShape(S=sim.S, s=s, r=r, R=R)
        return Frame(t=t, shape=shape, u=uh, uhat=uh, gamma=g, kappa=ka, tau=ta,
                     metrics=Metrics(length=float(s[-1]), alignment=float(met[0]),
                                     curvature=float(met[1]), torsion=float(met[2])))

    @staticmethod
    def result(sim, times, outputs, outdir=None) -> Result:
        """The :class:`Result` of a simulation from its output arrays (:meth:`drive`)."""
        s, r, R, uh, g, ka, ta, met = outputs
        res = Result(scenario=sim.sc, t=np.array([float(t) for t in times]), S=sim.S, s=s,
                     r=r, R=R, u=uh.copy(), uhat=uh, gamma=g, kappa=ka, tau=ta,
                     metrics={"length": s[:, -1].copy(), "alignment": met[:, 0].copy(),
                              "curvature": met[:, 1].copy(), "torsion": met[:, 2].copy()},
                     outdir=Path(outdir) if outdir is not None else None)
        res.events = list(sim.events)
        res.warnings = list(sim.guard.warnings)
        return res

    def frame(self, sim, b: int = 0) -> Frame:
        """:meth:`Simulation.observe` of simulation ``b`` of this stepper (``sim``), its
        output quantities computed by :meth:`observe` (done here for one simulation)."""
        if not self.batch:
            if not self.current():
                self.adopt()
            self.observe()
        shape = RodShape(S=sim.S, s=self.acc_s[b].copy(), r=self.acc_r[b].copy(),
                         R=self.acc_R[b].copy())
        m = self.met[b]
        return Frame(t=sim.t, shape=shape, u=self.uhat[b].copy(), uhat=self.uhat[b].copy(),
                     gamma=self.gam_out[b].copy(), kappa=self.kappa[b].copy(),
                     tau=self.tau[b].copy(),
                     metrics=Metrics(length=float(shape.s[-1]), alignment=float(m[0]),
                                     curvature=float(m[1]), torsion=float(m[2])))


def run_batch(sims, observers=None, outdirs=None) -> list:
    """Run eligible simulations with one :func:`batch_key` together to ``time.end``, the
    batch stepped by the compiled kernels, many steps and output times per call
    (:meth:`FastStepper.drive`): what :meth:`Simulation.run` does for each (``start``,
    ``steps``, ``output`` at every output time, ``close``), with the same results to
    round-off.

    Parameters
    ----------
    sims
        The simulations, fresh (at ``t = 0``).
    observers
        One sequence of observers per simulation (default none).
    outdirs
        One run folder (or ``None``) per simulation, recorded in its :class:`Result`.

    Returns
    -------
    list
        Per simulation its :class:`Result`, or the :class:`SimulationError` that stopped
        it (the others go on).
    """
    sims = list(sims)
    B = len(sims)
    observers = [list(o) for o in (observers or [()] * B)]
    outdirs = list(outdirs or [None] * B)
    out: list = [None] * B
    closed = [False] * B
    try:
        for sim, obs in zip(sims, observers, strict=True):
            _notify(obs, "start", sim)
            sim._project()
        fs = FastStepper(sims)
        fs.batch = True
        sc = sims[0].sc
        times = output_times(sc.time.end, sc.time.output_interval)
        for b, (outputs, err) in enumerate(fs.drive(times, observers)):
            sim = sims[b]
            if err is None:
                res = fs.result(sim, times, outputs, outdirs[b])
            out[b] = err if err is not None else res
            closed[b] = True
            _notify(observers[b], "close", sim, res if err is None else None)
    except BaseException:
        for b, sim in enumerate(sims):
            if not closed[b]:
                _notify(observers[b], "close", sim, None)
        raise
    return out


def loaded() -> bool:
    """Whether the stage kernels are loaded in this process (numba imported)."""
    return _kernels is not None and "numba" in sys.modules
