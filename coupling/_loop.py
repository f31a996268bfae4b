"""The time loop: quasi-static rod, intrinsic curvature and stretch advanced in time.

At every time the rod is in equilibrium (SI Sec. 1: the elastic time scale is far shorter
than growth), so the state is just ``uhat(S, t)`` (and ``gamma(S, t)`` under the tip
growth law, and the growth fields' coefficients in fem mode). The curvature laws (SI Eq.
50: stimuli add; SI Eq. 22: autotropism ``- xi u``) are advanced by forward Euler (as in
the SI) or by Heun's second-order scheme (the default).

The loop writes nothing: it reports to *observers* (the run-folder writer, a progress
bar, anything with the :class:`Observer` methods), as diffrax takes a progress meter and
py-pde trackers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from rod import frenet, metrics

from . import _fast
from ._errors import SimulationError
from ._events import ContactEvents
from ._guard import RunGuard, signal_speeds
from ._laws import Context, tip_growth_rate
from ._mechanics import StemMechanics
from ._resolve import resolve
from ._result import Frame, Result, collect, output_times
from ._result import notify as _notify
from ._signals import BREAKPOINT_SNAP
from ._specs import Scenario

__all__ = ["Observer", "Simulation", "output_times"]

# Inside the loop numpy's floating-point overflow, division by zero and invalid values
# raise (as the tests run) instead of printing a warning: the guard turns them into a
# SimulationError naming the time and the likely cause. Underflow (to 0) is benign.
def _fp_errors() -> np.errstate:
    return np.errstate(over="raise", divide="raise", invalid="raise", under="ignore")


class Observer(Protocol):
    """What the time loop reports, in order: ``start``, then ``output`` at every output
    time and ``step`` after every accepted step, and ``close`` at the end (also when the
    run stops with an error, with ``result = None``). Any method may be left out.
    An observer with ``steps(sim, count)`` is told of ``count`` steps at once where the
    compiled path takes a stretch of steps in one call (else ``step`` after each)."""

    def start(self, sim: Simulation) -> None: ...

    def output(self, sim: Simulation, frame: Frame) -> None: ...

    def step(self, sim: Simulation) -> None: ...

    def close(self, sim: Simulation, result: Result | None) -> None: ...


class Simulation:
    """One run of a scenario, step by step.

    The state is a dict of arrays advanced together by the time scheme:

    - ``"uhat"`` ``(n, 3)``: intrinsic curvature carried by the closed-form laws;
    - ``"B"`` ``(n, K)``: coefficients of the growth fields ``g`` (FEM auxin sources,
      :class:`~coupling.GrowthField`), whose moments add to ``uhat`` and ``gamma``;
    - ``"gamma"`` ``(n,)``: the stretch under the tip growth law (SI Eq. 42).

    Parameters
    ----------
    scenario
        The scenario to run (its context-dependent defaults are resolved here).
    sources
        Auxin sources solved by finite elements (:class:`~coupling.AuxinSource`), with
        ``growth_field`` the :class:`~coupling.GrowthField` over their fields. Built from
        the scenario when ``transport.model = "fem"``.
    compiled
        Whether :meth:`run` takes the compiled path (:mod:`coupling._fast`: closed-form
        runs without loads; this loop is the reference): ``None`` when the run is long
        enough to pay for numba's start-up, ``True`` whenever eligible, ``False`` never.
    """

    def __init__(self, scenario: Scenario, sources=None, growth_field=None, *,
                 compiled: bool | None = None):
        sc = resolve(scenario)
        self.sc = sc
        n = sc.rod.nodes
        self.S = np.linspace(0.0, sc.rod.length, n)
        self.guard = RunGuard(self.S, strict=sc.time.strict)
        self.guard.signals(sc.time.dt, signal_speeds(sc))
        with _fp_errors():
            try:
                self.mechanics = StemMechanics(sc, self.S)
                if sources is None and sc.transport.model == "fem":
                    # imported here: the FEM stack (scikit-fem) loads only for fem runs
                    from ._sources import build_sources

                    sources, growth_field = build_sources(sc, self.S)
            except FloatingPointError as err:
                raise SimulationError(f"setting up the run: floating-point {err}; likely "
                                      "cause: a value of the scenario beyond what the "
                                      "computation holds") from None
        self.sources = list(sources or [])
        fem_types = {src.stimulus_type for src in self.sources}
        specs = [st for st in sc.stimulus if st.type not in fem_types]
        poles = [self.mechanics.obstacles[i] for i in self.mechanics.poles]
        self.contact = ContactEvents(sc, self.S, specs, poles)
        self.laws = self.contact.initial_laws(specs)
        self.growth_field = growth_field
        self.xi = sc.growth.autotropism
        self.vertical = -sc.mechanics.g
        self.tip_growth = sc.growth.model == "tip"
        self.t = 0.0
        self.state = self.initial_state()
        self.compiled = compiled
        self._fast = None  # the compiled stepper running this simulation (run())
        # (t, state, (uhat, gamma), (u, shape) or None) of the state step() accepted last,
        # for the next step; observe() adds its configuration (u, shape) without loads
        self._memo = None

    def _remembered(self, t: float, y):
        """The memo of the state ``y`` at ``t`` (``self._memo``) if it is that state's,
        else ``None``."""
        memo = self._memo
        return memo if memo is not None and memo[0] == t and memo[1] is y else None

    @property
    def events(self) -> list[dict]:
        """Contact events so far (see :class:`~coupling.ContactEvents`)."""
        return self.contact.events

    def initial_state(self) -> dict[str, np.ndarray]:
        n = self.S.size
        uhat0 = np.zeros((n, 3))
        y = {"uhat": uhat0}
        if self.growth_field is not None:
            # the initial curvature is carried by g = uhat1 x2 - uhat2 x1 (SI Eq. 16)
            y["B"] = self.growth_field.initial(n, self.sc.rod.initial_curvature)
        else:
            uhat0[:, :2] = self.sc.rod.initial_curvature
        if self.tip_growth:
            y["gamma"] = np.ones(n)
        return y

    # -- configuration ------------------------------------------------------------------

    def curvature_and_stretch(self, t: float, y: dict) -> tuple[np.ndarray, np.ndarray]:
        """Total ``uhat`` ``(n, 3)`` and ``gamma`` ``(n,)`` of a state at time ``t``."""
        uhat = y["uhat"]
        gamma = y["gamma"] if self.tip_growth else np.full(self.S.size,
                                                            1.0 + self.sc.growth.rate * t)
        if "B" in y:
            uh, gbar = self.growth_field.curvature(y["B"])
            uhat = uhat + uh
            gamma = gamma + gbar
        if self.contact.held_gamma is not None:
            # below a pole contact the stem holds its length (SI Sec. 8G)
            gamma = gamma.copy()
            gamma[self.contact.held] = self.contact.held_gamma
        return uhat, gamma

    @property
    def uhat(self) -> np.ndarray:
        return self.curvature_and_stretch(self.t, self.state)[0]

    @property
    def gamma(self) -> np.ndarray:
        return self.curvature_and_stretch(self.t, self.state)[1]

    def rates(self, t: float, y: dict, accepted: bool = False,
              left: bool = False) -> dict[str, np.ndarray]:
        """Time derivative of the state at time ``t`` (SI Eqs. 18, 21-22, 42, 50).

        ``accepted``: ``y`` is the accepted state at ``t`` (the first stage of a step), so
        delayed signals record it in their history and contact events are looked for.
        ``left``: a stage at the end of a step, where rates that switch on at ``t`` (a
        latency ending) take their value just before ``t``.
        """
        if self._fast is not None:  # stepping in Python again: take the state back
            self._fast.release()
            self._fast = None
        memo, self._memo = self._remembered(t, y) if accepted else None, None
        conf = None
        if memo is not None:
            uhat, gamma = memo[2]  # computed by the step that accepted y (step())
            conf = memo[3]  # and its shape, by observe() at an output time
        else:
            uhat, gamma = self.curvature_and_stretch(t, y)
        # lazy: a stage whose stimuli read no frames (the first stage of a light's or an
        # oscillator's run) does not integrate them
        u, shape = conf or self.mechanics.configuration(t, uhat, gamma, lazy=True)
        ctx = Context(t=t, shape=shape, u=u, uhat=uhat, gamma=gamma, accepted=accepted,
                      left=left)
        if accepted:
            self._accepted = (u, gamma, uhat)  # for the guard's resolution check
            if self.mechanics.loaded:
                self.mechanics.record(t)
            self.laws = self.contact.check(ctx, self.laws, self.sources, self.mechanics.last)
        du = np.zeros_like(uhat)
        for law in self.laws:
            du += law.rate(ctx)
        d = {"uhat": du}
        if "B" in y:
            terms = []
            for src in self.sources:
                c = src.coefficients(ctx)
                # before its latency a source drives no growth
                on = src.responding(t, left)
                terms.append((src.beta, c, src.A_star) if on else (0.0, c, 0.0))
            d["B"] = self.growth_field.rate(y["B"], terms, self.xi)
            if self.xi:
                # SI Eq. 22: the growth fields relax their own curvature (SI Eq. 21); the
                # closed-form part takes the rest of - xi u
                du[:, :2] -= self.xi * (u[:, :2] - (uhat[:, :2] - y["uhat"][:, :2]))
        elif self.xi:
            du[:, :2] -= self.xi * u[:, :2]
        if self.contact.khat is not None or self.contact.events:
            for v in d.values():
                v[self.contact.frozen] = 0.0
        if self.tip_growth:
            d["gamma"] = tip_growth_rate(self.sc.growth, shape)
        return d

    def _project(self) -> None:
        """Pole-limited curvature (SI Sec. 8F): freeze each node that reaches ``khat``,
        its curvature scaled back onto ``khat`` (in fem mode by adding a linear field to
        its growth field, which changes the curvature and not the stretch)."""
        khat, frozen = self.contact.khat, self.contact.frozen
        if khat is None:
            return
        memo = self._remembered(self.t, self.state)
        if memo is not None:
            uh = memo[2][0]
        else:
            uh, _ = self.curvature_and_stretch(self.t, self.state)
        k = np.hypot(uh[:, 0], uh[:, 1])
        hit = (k >= khat) & ~frozen
        if hit.any():
            self._memo = None  # the state changes here
            excess = uh[hit, :2] * (khat / k[hit] - 1.0)[:, None]
            if "B" in self.state:
                self.state["B"][hit] += self.growth_field.linear(excess)
            else:
                self.state["uhat"][hit, :2] += excess
            frozen |= hit

    def step(self, dt: float) -> float:
        """Advance the state by ``dt`` (Heun or forward Euler, ``time.scheme``), or by less
        when the first stage predicts a pole contact within the step (the step then lands
        on it); return the step taken."""
        t, y = self.t, self.state
        k1 = self.rates(t, y, accepted=True)
        onset = self.contact.onset
        if onset is not None and t + BREAKPOINT_SNAP * self.sc.time.dt < onset < t + dt:
            dt = onset - t
        for src in self.sources:
            src.advance(t, dt)
        u0, gamma0, uhat0 = self._accepted
        if self.sc.time.scheme == "euler":
            new = {key: y[key] + dt * k1[key] for key in y}
        else:
            y1 = {key: y[key] + dt * k1[key] for key in y}
            self.guard.state(t + dt, y1, "predicted state")
            k2 = self.rates(t + dt, y1, left=True)
            new = {key: y[key] + 0.5 * dt * (k1[key] + k2[key]) for key in y}
        self.guard.state(t + dt, new)
        if self.tip_growth and np.any(new["gamma"] <= 0):
            raise SimulationError(f"the growth stretch reached zero at t = {t + dt:.6g} "
                                  "(SI Eq. 42 gives negative growth here)")
        configuration = self.curvature_and_stretch(t + dt, new)
        self.guard.step(t, dt, u0, gamma0, uhat0, configuration[0])
        for src in self.sources:
            src.accept()
        self.t, self.state = t + dt, new
        # the next step's first stage starts from this state at this time: it takes this
        # uhat and gamma instead of computing them again (in fem mode, from the growth
        # fields), unless the state changes first (_project)
        self._memo = (self.t, new, configuration, None)
        self._project()
        return dt

    def breakpoints(self) -> list[float]:
        """Times after now where a rate switches on (a latency ending, a predicted pole
        contact), sorted: the loop lands a step on each, so that the time scheme keeps its
        order across the jump.
        (The kinks such a jump leaves at later multiples of the latency in a delayed
        response cost a second-order scheme nothing.)"""
        starts = [law.lag.start for law in self.laws if getattr(law, "lag", None)]
        starts += [src.lag.start for src in self.sources if getattr(src, "lag", None)]
        onset = self.contact.onset  # a pole contact predicted (ContactEvents)
        if onset is not None and onset > self.t + BREAKPOINT_SNAP * self.sc.time.dt:
            starts.append(onset)
        return sorted(t for t in starts if t > self.t and math.isfinite(t))

    def advance_to(self, target: float, observers: Sequence[Observer] = ()) -> None:
        """Step to ``target`` in equal steps no longer than ``time.dt``; a step holding a
        breakpoint (:meth:`breakpoints`: a latency ending, a predicted pole contact) is
        split there, the step grid otherwise kept, so that a run depends continuously on
        where its breakpoints fall (a latency being fitted, say)."""
        dt = self.sc.time.dt
        snap = BREAKPOINT_SNAP * dt
        if self._fast is not None:  # compiled: no events, the breakpoints known
            self._fast.advance_to(self, target, observers)
            return
        n_sub = max(1, math.ceil((target - self.t) / dt - 1e-9))
        h = (target - self.t) / n_sub
        for _ in range(n_sub):
            t_next = self.t + h  # the grid point this step ends on
            split = False
            while True:
                bp = next((b for b in self.breakpoints() if b < t_next - snap), None)
                size = h if not (split or bp is not None) else (
                    (t_next if bp is None else bp) - self.t)
                taken = self.step(size)
                _notify(observers, "step", self)
                if bp is None and taken == size:
                    break
                split = True  # landed on a breakpoint, or an event cut the step
                if self.t >= t_next - snap:
                    break
        self.t = float(target)

    # -- observation --------------------------------------------------------------------

    def tissue_fields(self, frame: Frame, stations) -> dict[str, np.ndarray]:
        """Nodal fields on the sections of the rod nodes ``stations``, ``(k, n_dofs)``
        each: ``g`` and one ``auxin_<type>`` per FEM stimulus."""
        ctx = Context(t=frame.t, shape=frame.shape, u=frame.u, uhat=frame.uhat,
                      gamma=frame.gamma)
        out = {"g": self.growth_field.field(self.state["B"][stations])}
        for src in self.sources:
            key = f"auxin_{src.stimulus_type}"
            out[key] = out.get(key, 0.0) + src.field(ctx, stations)
        return out

    def observe(self) -> Frame:
        """The stem now: shape, curvatures, Frenet curvature and torsion, metrics."""
        if self._fast is not None:
            return self._fast.frame(self)
        memo = self._remembered(self.t, self.state)
        if memo is not None:
            uhat, gamma = memo[2]
        else:
            uhat, gamma = self.curvature_and_stretch(self.t, self.state)
        u, shape = self.mechanics.configuration(self.t, uhat, gamma)
        if not self.mechanics.loaded:
            # the next step's first stage starts from this state: without loads its
            # configuration is this one (with them, the equilibrium is solved again, warm)
            self._memo = (self.t, self.state, (uhat, gamma), (u, shape))
        kappa, tau = frenet(self.S, u, gamma)
        m = metrics(shape, u, gamma, vertical=self.vertical, kappa_tau=(kappa, tau))
        return Frame(t=self.t, shape=shape, u=u.copy(), uhat=uhat.copy(), gamma=gamma.copy(),
                     kappa=kappa, tau=tau, metrics=m)

    def _own_stepping(self) -> bool:
        """Whether this class steps and observes as :class:`Simulation` does (a subclass
        that changes either keeps the Python loop)."""
        cls = type(self)
        return all(getattr(cls, name) is getattr(Simulation, name)
                   for name in ("rates", "step", "curvature_and_stretch", "_project",
                                "observe", "advance_to"))

    def run(self, observers: Sequence[Observer] = (), outdir: str | Path | None = None
            ) -> Result:
        """Run to ``time.end``, reporting to ``observers``; return the :class:`Result`
        (``outdir``: recorded in it, where the observers write)."""
        sc = self.sc
        times = output_times(sc.time.end, sc.time.output_interval)
        frames: list[Frame] = []
        result = None
        _notify(observers, "start", self)
        try:
            with _fp_errors():
                try:
                    result = self._run(observers, times, frames, outdir)
                except FloatingPointError as err:
                    # numpy's overflow / invalid value, raised (not printed) in the loop
                    raise SimulationError(f"floating-point {err} in the step from "
                                          f"t = {self.t:.6g}; {self.guard.cause()}") from None
        finally:
            _notify(observers, "close", self, result)
        return result

    def _run(self, observers, times, frames, outdir) -> Result:
        sc = self.sc
        self._project()
        if self._own_stepping() and _fast.worth_compiling(self, self.compiled):
            self._fast = _fast.FastStepper([self])
            if _fast.drives(observers):  # many output times per compiled call
                (outputs, err), = self._fast.drive(times, [observers], stop_on_error=True)
                if err is not None:
                    raise err
                return self._fast.result(self, times, outputs, outdir)
        for i, t_next in enumerate(times):
            if i:
                self.advance_to(float(t_next), observers)
            frame = self.observe()
            self.guard.frame(frame)  # before any observer writes it
            frames.append(frame)
            _notify(observers, "output", self, frame)
        result = collect(sc, self.S, frames, Path(outdir) if outdir is not None else None)
        if self.mechanics.loaded:
            self.mechanics.configuration(self.t, *self.curvature_and_stretch(self.t,
                                                                             self.state))
            self.mechanics.record(self.t)
            result.equilibrium = self.mechanics.log_table()
        result.events = list(self.events)
        result.warnings = list(self.guard.warnings)
        return result

