"""The time loop: quasi-static rod, intrinsic curvature and stretch advanced in time.

At every time the rod is in equilibrium (SI Sec. 1: the elastic time scale is far shorter
than growth), so the state is just ``uhat(S, t)`` (and ``gamma(S, t)`` under the tip
growth law). Without loads ``u = uhat`` and the shape follows by integrating SI Eqs. 3-4
from the clamped base. The curvature laws (SI Eq. 50: stimuli add; SI Eq. 22:
autotropism ``- xi u``) are advanced by forward Euler (as in the SI) or by Heun's
second-order scheme (the default).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rod import (
    Corner,
    Equilibrium,
    FrameIntegrator,
    Pole,
    RodError,
    RodShape,
    disk_stiffness,
    frenet,
    metrics,
    proximity,
)

from ._errors import SimulationError
from ._laws import Context, make_law, tip_growth_rate
from ._outputs import Progress, RunWriter
from ._scenario import Scenario, load_scenario

__all__ = ["Result", "Simulation", "simulate", "run", "output_times"]

# Largest move of any rod point between two equilibrium solves, relative to the length,
# before the run stops: a quasi-static step at the presets' dt moves the tip < 2 %.
_JUMP = 0.25


@dataclass
class Result:
    """A finished (or interrupted) run, at the output times.

    Attributes
    ----------
    t
        Output times, ``(m,)``.
    S
        Material arc length of the nodes, ``(n,)``.
    s
        Current arc length, ``(m, n)``.
    r
        Centreline, ``(m, n, 3)``.
    R
        Frames, ``(m, n, 3, 3)``, columns ``d1, d2, d3``.
    u, uhat
        Curvature and intrinsic curvature in the local frame, ``(m, n, 3)``.
    gamma
        Growth stretch, ``(m, n)``.
    kappa, tau
        Frenet curvature and torsion (SI Eqs. 6-7), ``(m, n)``.
    metrics
        SI Sec. 5 metrics: ``length, alignment, curvature, torsion``, each ``(m,)``.
    equilibrium
        With loads: per accepted step ``t, residual, iterations, contact_S, contact_force``
        (``nan`` without contact), each ``(steps + 1,)``; ``None`` without loads.
    events
        Contact events: ``{"t", "type", "S", "psi", "point"}`` dicts.
    """

    scenario: Scenario
    t: np.ndarray
    S: np.ndarray
    s: np.ndarray
    r: np.ndarray
    R: np.ndarray
    u: np.ndarray
    uhat: np.ndarray
    gamma: np.ndarray
    kappa: np.ndarray
    tau: np.ndarray
    metrics: dict[str, np.ndarray]
    outdir: Path | None = None
    equilibrium: dict[str, np.ndarray] | None = None
    events: list = field(default_factory=list)

    @property
    def tip(self) -> np.ndarray:
        """Tip positions, ``(m, 3)``."""
        return self.r[:, -1]

    def shape(self, i: int) -> RodShape:
        return RodShape(S=self.S, s=self.s[i], r=self.r[i], R=self.R[i])


@dataclass
class _Frames:
    """Accumulates output frames in memory."""

    t: list = field(default_factory=list)
    rows: list = field(default_factory=list)


class Simulation:
    """One run of a scenario, step by step (the object behind :func:`simulate`).

    The state is a dict of arrays advanced together by the time scheme:

    - ``"uhat"`` ``(n, 3)``: intrinsic curvature carried by the closed-form laws;
    - ``"B"`` ``(n, K)``: coefficients of the growth fields ``g`` (FEM auxin sources,
      :class:`~coupling._growth.GrowthField`), whose moments add to ``uhat`` and ``gamma``;
    - ``"gamma"`` ``(n,)``: the stretch under the tip growth law (SI Eq. 42).

    Parameters
    ----------
    scenario
        The scenario to run.
    sources
        Auxin sources solved by finite elements (see :mod:`coupling._fem`); each has
        ``fields`` ``(K_i, n_dofs)``, ``beta``, ``A_star``, ``coefficients(ctx)`` and the
        hooks ``advance(t, dt)`` / ``accept()`` for sources with a transport state.
        Built from the scenario when ``transport.model = "fem"``.
    """

    def __init__(self, scenario: Scenario, sources=None, growth_field=None):
        sc = scenario
        self.sc = sc
        n = sc.rod.nodes
        self.S = np.linspace(0.0, sc.rod.length, n)
        self.frames = FrameIntegrator(self.S, order=sc.rod.magnus_order)
        self.base_r = np.asarray(sc.rod.base.position, float)
        self._base_R0 = sc.rod.base_frame(0.0)
        if sources is None and sc.transport.model == "fem":
            from ._fem import build_sources

            sources, growth_field = build_sources(sc, self.S)
        self.sources = list(sources or [])
        fem_types = {src.stimulus_type for src in self.sources}
        self._fem_types = fem_types
        specs = self._law_specs()
        # contact events (SI Sec. 8G): closed-form touch waiting for the first pole contact
        self.pending = [st for st in specs if getattr(st, "from_contact", False)]
        self.laws = [make_law(st, sc) for st in specs if not getattr(st, "from_contact", False)]
        self.growth_field = growth_field
        self.xi = sc.growth.autotropism
        self.g = sc.mechanics.g
        self.vertical = -self.g
        self.tip_growth = sc.growth.model == "tip"
        self.frozen = np.zeros(n, dtype=bool)
        self.khat = self._pole_limit([st for st in sc.stimulus
                                      if not getattr(st, "from_contact", False)])
        # mechanics (SI Secs. 1, 6): equilibrium under self-weight and corner contact
        mech = sc.mechanics
        self.G = mech.self_weight
        self.corners = [Corner(point=tuple(ob.point)) for ob in sc.obstacle
                        if ob.type == "corner"]
        self.pole_obstacles = [Pole(point=tuple(ob.point), radius=ob.radius,
                                    axis=tuple(-self.g)) for ob in sc.obstacle
                               if ob.type == "pole"]
        self.equilibrium = None
        if self.G > 0 or self.corners:
            self.equilibrium = Equilibrium(self.S, K=disk_stiffness(mech.poisson),
                                           radius=sc.rod.radius)
        self._eq_guess = None
        self.eq_log: list[tuple] = []
        self.events: list[dict] = []
        self.t = 0.0
        self.state = self.initial_state()

    def _pole_limit(self, specs) -> float | None:
        """The smallest pole-limited curvature khat of the touch stimuli (SI Sec. 8F)."""
        from ._laws import pole_limited_curvature

        k = [pole_limited_curvature(self.sc.rod.radius, st.pole_radius, st.omega, st.U)
             for st in specs if st.type == "thigmotropism" and st.pole_radius is not None]
        return min(k, default=None)

    def _law_specs(self):
        """Stimuli carried by closed-form laws (the others are FEM auxin sources)."""
        return [st for st in self.sc.stimulus if st.type not in self._fem_types]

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
        return uhat, gamma

    @property
    def uhat(self) -> np.ndarray:
        return self.curvature_and_stretch(self.t, self.state)[0]

    @property
    def gamma(self) -> np.ndarray:
        return self.curvature_and_stretch(self.t, self.state)[1]

    def configuration(self, t: float, uhat: np.ndarray, gamma: np.ndarray):
        """Equilibrium curvature and shape at time ``t``: without loads ``u = uhat``; with
        self-weight or a corner, the Kirchhoff equilibrium (SI Eqs. 8-13, 51, 56), warm
        started from the previous solve."""
        R0 = self.sc.rod.base_frame(t, self._base_R0) if self.sc.rod.base_moves else self._base_R0
        if self.equilibrium is None:
            return uhat, self.frames(uhat, gamma, base_R=R0, base_r=self.base_r)
        try:
            st = self.equilibrium.solve(uhat, gamma, self.G, self.g, R0, self.base_r,
                                        self.corners, guess=self._eq_guess)
        except RodError as err:
            raise SimulationError(f"equilibrium failed at t = {t:.6g}: {err}") from None
        if self._eq_guess is not None:
            # quasi-static: a step moves the rod a little; a jump means a snap-through or
            # a solver that changed branch, which must not pass silently
            jump = float(np.abs(st.shape.r - self._eq_guess.shape.r).max())
            if jump > _JUMP * st.shape.length:
                raise SimulationError(f"the equilibrium jumped by {jump:.3g} at t = {t:.6g} "
                                      "(a snap-through, or another branch): reduce time.dt "
                                      "to follow it")
        self._eq_guess = st
        self._eq_last = st
        return st.u, st.shape

    def _log_equilibrium(self, t: float) -> None:
        st = self._eq_last
        c = st.contact
        self.eq_log.append((t, st.residual, st.iterations, c.S if c else math.nan,
                            c.force if c else math.nan))

    def _waiting(self) -> bool:
        def until(x):
            return getattr(getattr(x, "spec", None), "until", None) == "contact"

        return bool(self.pending or any(until(x) for x in self.laws)
                    or any(until(src) or not src.active for src in self._axial()))

    def _axial(self):
        return [src for src in self.sources if hasattr(src, "activate")]

    def _check_events(self, ctx) -> None:
        """First contact with a pole (SI Sec. 8G): stimuli with ``until = "contact"`` stop,
        those with ``from_contact`` start about the contact point, and the stem below it
        holds its shape."""
        if not self.pole_obstacles or self.events or not self._waiting():
            return
        prox = proximity(ctx.shape, self.pole_obstacles, ctx.gamma, radius=self.sc.rod.radius)
        hit = [p for p in prox if p.gap <= 0.0]
        if not hit:
            return
        p = min(hit, key=lambda q: q.gap)
        t = ctx.t
        self.events.append({"t": float(t), "type": "contact", "S": float(p.S),
                            "psi": float(p.psi), "point": [float(x) for x in p.point]})
        self.laws = [law for law in self.laws
                     if getattr(getattr(law, "spec", None), "until", None) != "contact"]
        for st in self.pending:
            spec = dataclasses.replace(st, contact=float(p.S), angle=float(p.psi),
                                       from_contact=False)
            self.laws.append(make_law(spec, self.sc))
        self.pending = []
        for src in self._axial():
            if getattr(src.spec, "until", None) == "contact":
                src.deactivate()
            elif not src.active:
                src.activate(float(p.S), float(p.psi), t, ctx)
        self.khat = self._pole_limit([st for st in self.sc.stimulus])
        self.frozen |= self.S < p.S

    def rates(self, t: float, y: dict, accepted: bool = False) -> dict[str, np.ndarray]:
        """Time derivative of the state at time ``t`` (SI Eqs. 18, 21-22, 42, 50).

        ``accepted``: ``y`` is the accepted state at ``t`` (the first stage of a step), so
        delayed signals record it in their history.
        """
        uhat, gamma = self.curvature_and_stretch(t, y)
        u, shape = self.configuration(t, uhat, gamma)
        ctx = Context(t=t, shape=shape, u=u, uhat=uhat, gamma=gamma, accepted=accepted)
        if accepted:
            if self.equilibrium is not None:
                self._log_equilibrium(t)
            self._check_events(ctx)
        du = np.zeros_like(uhat)
        for law in self.laws:
            du += law.rate(ctx)
        d = {"uhat": du}
        if "B" in y:
            sources = [(src.beta, src.coefficients(ctx), src.A_star) for src in self.sources]
            d["B"] = self.growth_field.rate(y["B"], sources, self.xi)
            if self.xi:
                # SI Eq. 22: the growth fields relax their own curvature (SI Eq. 21); the
                # closed-form part takes the rest of - xi u
                du[:, :2] -= self.xi * (u[:, :2] - (uhat[:, :2] - y["uhat"][:, :2]))
        elif self.xi:
            du[:, :2] -= self.xi * u[:, :2]
        if self.khat is not None:
            for v in d.values():
                v[self.frozen] = 0.0
        if self.tip_growth:
            d["gamma"] = tip_growth_rate(self.sc.growth, shape)
        return d

    def _project(self) -> None:
        """Pole-limited curvature (SI Sec. 8F): freeze each node that reaches ``khat``,
        its curvature scaled back onto ``khat`` (in fem mode by adding a linear field to
        its growth field, which changes the curvature and not the stretch)."""
        if self.khat is None:
            return
        uh, _ = self.curvature_and_stretch(self.t, self.state)
        k = np.hypot(uh[:, 0], uh[:, 1])
        hit = (k >= self.khat) & ~self.frozen
        if hit.any():
            excess = uh[hit, :2] * (self.khat / k[hit] - 1.0)[:, None]
            if "B" in self.state:
                self.state["B"][hit] += self.growth_field.linear(excess)
            else:
                self.state["uhat"][hit, :2] += excess
            self.frozen |= hit

    def step(self, dt: float) -> None:
        t, y = self.t, self.state
        for src in self.sources:
            src.advance(t, dt)
        k1 = self.rates(t, y, accepted=True)
        if self.sc.time.scheme == "euler":
            new = {key: y[key] + dt * k1[key] for key in y}
        else:
            y1 = {key: y[key] + dt * k1[key] for key in y}
            k2 = self.rates(t + dt, y1)
            new = {key: y[key] + 0.5 * dt * (k1[key] + k2[key]) for key in y}
        for key, v in new.items():
            if not np.all(np.isfinite(v)):
                raise SimulationError(f"the state ({key}) became non-finite at "
                                      f"t = {t + dt:.6g}; reduce time.dt")
        if self.tip_growth and np.any(new["gamma"] <= 0):
            raise SimulationError(f"the growth stretch reached zero at t = {t + dt:.6g} "
                                  "(SI Eq. 42 gives negative growth here)")
        for src in self.sources:
            src.accept()
        self.t, self.state = t + dt, new
        self._project()

    # -- observation --------------------------------------------------------------------

    def tissue_fields(self, shape, u, uhat, gamma, stations) -> dict[str, np.ndarray]:
        """Nodal fields on the sections of the rod nodes ``stations``, ``(k, n_dofs)``
        each: ``g`` and one ``auxin_<type>`` per FEM stimulus (contract: tissue.pvd)."""
        ctx = Context(t=self.t, shape=shape, u=u, uhat=uhat, gamma=gamma)
        out = {"g": self.growth_field.field(self.state["B"][stations])}
        for src in self.sources:
            key = f"auxin_{src.stimulus_type}"
            out[key] = out.get(key, 0.0) + src.field(ctx, stations)
        return out

    def observe(self):
        uhat, gamma = self.curvature_and_stretch(self.t, self.state)
        u, shape = self.configuration(self.t, uhat, gamma)
        kappa, tau = frenet(self.S, u, gamma)
        m = metrics(shape, u, gamma, vertical=self.vertical)
        return shape, u, uhat, gamma, kappa, tau, m

    def run(self, outdir: str | Path | None = None, progress: bool | None = None) -> Result:
        sc = self.sc
        times = output_times(sc.time.end, sc.time.output_interval)
        writer = RunWriter(outdir, sc) if outdir is not None else None
        bar = Progress(sc.time.end, enabled=progress, label=sc.name)
        frames = _Frames()

        def emit():
            shape, u, uhat, gamma, kappa, tau, m = self.observe()
            frames.t.append(self.t)
            frames.rows.append((shape, u.copy(), uhat.copy(), gamma.copy(), kappa, tau, m))
            if writer is not None:
                writer.write(self.t, shape, u, uhat, gamma, kappa, tau, m)
                if self.equilibrium is not None:
                    writer.write_mechanics(self.t, self._eq_last)
                writer.write_events(self.events)
                if self.sources and writer.tissue_due():
                    st = writer.stations_of(shape)
                    writer.write_tissue(self.t, self.growth_field.section_mesh, shape, st,
                                        self.tissue_fields(shape, u, uhat, gamma, st))

        self._project()
        try:
            emit()
            for t_next in times[1:]:
                # equal sub-steps no longer than time.dt that land on the output time
                n_sub = max(1, math.ceil((t_next - self.t) / sc.time.dt - 1e-9))
                h = (t_next - self.t) / n_sub
                for _ in range(n_sub):
                    self.step(h)
                    bar.update(self.t)
                self.t = float(t_next)
                emit()
        finally:
            bar.close()
            if writer is not None:
                writer.close()
        res = _collect(sc, self.S, frames, Path(outdir) if outdir is not None else None)
        if self.equilibrium is not None:
            if self.state is not None:
                self.configuration(self.t, *self.curvature_and_stretch(self.t, self.state))
                self._log_equilibrium(self.t)
            log = np.array(self.eq_log, dtype=float).reshape(-1, 5)
            res.equilibrium = {k: log[:, i] for i, k in enumerate(
                ("t", "residual", "iterations", "contact_S", "contact_force"))}
        res.events = list(self.events)
        return res


def output_times(end: float, every: float) -> np.ndarray:
    """``0, every, 2 every, ...`` up to ``end``, with ``end`` itself always included."""
    k = int(math.floor(end / every * (1 + 1e-12)))
    t = every * np.arange(k + 1)
    if end - t[-1] > 1e-9 * every:
        t = np.append(t, end)
    else:
        t[-1] = end
    return t


def _collect(sc: Scenario, S: np.ndarray, frames: _Frames, outdir: Path | None) -> Result:
    rows = frames.rows
    ms = [row[6] for row in rows]
    return Result(
        scenario=sc,
        t=np.array(frames.t),
        S=S,
        s=np.array([row[0].s for row in rows]),
        r=np.array([row[0].r for row in rows]),
        R=np.array([row[0].R for row in rows]),
        u=np.array([row[1] for row in rows]),
        uhat=np.array([row[2] for row in rows]),
        gamma=np.array([row[3] for row in rows]),
        kappa=np.array([row[4] for row in rows]),
        tau=np.array([row[5] for row in rows]),
        metrics={k: np.array([getattr(m, k) for m in ms])
                 for k in ("length", "alignment", "curvature", "torsion")},
        outdir=outdir,
    )


def simulate(scenario: Scenario, outdir: str | Path | None = None,
             progress: bool | None = None) -> Result:
    """Run a scenario to ``time.end``; write the contract's outputs to ``outdir`` if given.

    Parameters
    ----------
    scenario
        A validated :class:`~coupling.Scenario` (see :func:`~coupling.load_scenario`).
    outdir
        Run folder for ``scenario.toml``, ``tip.csv``, ``metrics.csv`` and ``rod.pvd``.
    progress
        Show a progress bar (default: only on a terminal, for runs longer than 2 s).
    """
    return Simulation(scenario).run(outdir, progress=progress)


def run(source, overrides=None, outdir: str | Path | None = None,
        progress: bool | None = None) -> Result:
    """Load (file, preset name or table, with overrides) and run: ``run("fig5-Q1-C2.5")``."""
    return simulate(load_scenario(source, overrides), outdir, progress)
