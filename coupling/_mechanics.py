"""The stem's shape at a time, from its intrinsic curvature and stretch (SI Secs. 1, 6).

At every time the rod is in equilibrium (the elastic time scale is far shorter than
growth). Without loads ``u = uhat`` and the shape follows by integrating SI Eqs. 3-4 from
the clamped base; with self-weight (SI Eq. 56) or obstacles (the canopy block of SI Sec.
6, Eq. 51, and poles, SI Secs. 8F-8G, all solid: frictionless unilateral contact) the
Kirchhoff equilibrium is solved (:class:`rod.Equilibrium`), warm-started from the
previous solve. The base may rotate (SI Eqs. 53-55).
"""

from __future__ import annotations

import math

import numpy as np

from rod import (
    Corner,
    Equilibrium,
    FrameIntegrator,
    Pole,
    RodError,
    RodShape,
    disk_stiffness,
)

from ._errors import SimulationError
from ._specs import Scenario

__all__ = ["StemMechanics", "EQUILIBRIUM_LOG", "contact_summary", "obstacle"]

# Largest move of any rod point between two equilibrium solves, relative to the length,
# before the run stops: a quasi-static step at the presets' dt moves the tip < 2 %.
_JUMP = 0.25
# Points checked for passing through a pole between two solves: the nodes, and between
# them enough points that none is farther than the pole's reach (a + c) from the next,
# at most this many a segment (a reach of 1/64 of the node spacing is a needle).
_PASSAGE_POINTS = 64

EQUILIBRIUM_LOG = ("t", "residual", "iterations", "contact_S", "contact_force",
                   "contact_count", "contact_S_min", "contact_S_max", "contact_total",
                   "winding")


class StemMechanics:
    """Curvature and shape of the stem for given ``uhat`` and ``gamma`` at a time.

    Parameters
    ----------
    scenario
        The scenario: rod (grid, base and its rotation), mechanics (self-weight,
        gravity, stiffness) and the obstacles (corners, poles).
    S
        Material grid ``(n,)``.
    """

    def __init__(self, scenario: Scenario, S: np.ndarray):
        sc = scenario
        self.sc = sc
        self.S = np.asarray(S, float)
        self.frames = FrameIntegrator(S, order=sc.rod.magnus_order)
        self.base_r = np.asarray(sc.rod.base.position, float)
        self._base_R0 = sc.rod.base_frame(0.0)
        mech = sc.mechanics
        self.G = mech.self_weight
        self.g = mech.g
        self.obstacles = [obstacle(ob) for ob in sc.obstacle]
        self.poles = [i for i, ob in enumerate(sc.obstacle) if ob.type == "pole"]
        self.equilibrium = None
        if sc.loaded:
            self.equilibrium = Equilibrium(S, K=disk_stiffness(mech.poisson),
                                           radius=sc.rod.radius)
        self._guess = None
        self.last = None  # the last equilibrium state
        self.log: list[tuple] = []

    @property
    def loaded(self) -> bool:
        """Whether the equilibrium is solved (self-weight or obstacles), else ``u = uhat``."""
        return self.equilibrium is not None

    def base_frame(self, t: float) -> np.ndarray:
        """The clamped base frame at time ``t`` (SI Eqs. 53-55), ``(3, 3)``."""
        if self.sc.rod.base_moves:
            return self.sc.rod.base_frame(t, self._base_R0)
        return self._base_R0

    def configuration(self, t: float, uhat: np.ndarray, gamma: np.ndarray, *,
                      lazy: bool = False) -> tuple[np.ndarray, RodShape]:
        """Equilibrium curvature ``(n, 3)`` and shape at time ``t``: without loads
        ``u = uhat``; with self-weight or obstacles, the Kirchhoff equilibrium (SI Eqs.
        8-13, 51, 56), warm started from the previous solve. ``lazy``: without loads, the
        frames are integrated when first read (:class:`rod.LazyRodShape`)."""
        R0 = self.base_frame(t)
        if self.equilibrium is None:
            return uhat, self.frames(uhat, gamma, base_R=R0, base_r=self.base_r, lazy=lazy)
        try:
            st = self.equilibrium.solve(uhat, gamma, self.G, self.g, R0, self.base_r,
                                        self.obstacles, guess=self._guess)
        except RodError as err:
            raise SimulationError(f"equilibrium failed at t = {t:.6g}: {err}") from None
        if self._guess is not None:
            # quasi-static: a step moves the rod a little; a jump means a snap-through or
            # a solver that changed branch, which must not pass silently
            jump = float(np.abs(st.shape.r - self._guess.shape.r).max())
            if jump > _JUMP * st.shape.length:
                raise SimulationError(f"the equilibrium jumped by {jump:.3g} at t = {t:.6g} "
                                      "(a snap-through, or another branch): reduce time.dt "
                                      "to follow it")
            self._check_passage(t, self._guess.shape.r, st.shape.r)
        self._guess = st
        self.last = st
        return st.u, st.shape

    def _check_passage(self, t: float, r0: np.ndarray, r1: np.ndarray) -> None:
        """Stop the run if the stem passed through a pole between two solves: a step
        long enough to carry it from one side to the other finds an equilibrium beyond
        the pole that never touched it (both shapes clear of it), which must not pass
        silently (:meth:`rod.Pole.passage`)."""
        if not self.poles:
            return
        radius = self.sc.rod.radius
        seg = max(float(np.linalg.norm(np.diff(r, axis=0), axis=1).max()) for r in (r0, r1))
        move = float(np.linalg.norm(r1 - r0, axis=1).max())
        for i in self.poles:
            pole = self.obstacles[i]
            # every point checked stays within seg + move of a node of r0, and a distance
            # from the axis changes no faster than the point: far from the pole, no path
            # can reach it (the common case: 24 us a solve, 77 us near the pole)
            if float(pole.axis_distance(r0).min()) > pole.radius + radius + seg + move:
                continue
            m = int(min(_PASSAGE_POINTS, max(1, math.ceil(seg / (pole.radius + radius)))))
            p0, p1 = _between(r0, m), _between(r1, m)
            hit = pole.passage(p0, p1, radius)
            if hit is not None:
                k, depth = hit
                moved = float(np.linalg.norm(p1[k] - p0[k]))
                S = _between(self.S[:, None], m)
                raise SimulationError(
                    f"the stem passed through obstacle.{i} (a pole of radius "
                    f"{pole.radius:.3g}) between two equilibria, to t = {t:.6g}: the point "
                    f"at S = {float(S[k, 0]):.3g} moved {moved:.3g}, {depth:.3g} deep into "
                    "the pole's reach. Either the step was too long to meet the pole "
                    "(reduce time.dt), or the solve left the equilibrium held on the pole "
                    "(which ends here, or was lost) for one beyond it: a snap past the "
                    "pole that the quasi-static model does not follow (a smaller time.dt "
                    "then stops at the same time)")

    def record(self, t: float) -> None:
        """Log the last equilibrium at time ``t``: :data:`EQUILIBRIUM_LOG`."""
        self.log.append((t, *contact_summary(self.last)))

    def log_table(self) -> dict[str, np.ndarray]:
        """The log as columns :data:`EQUILIBRIUM_LOG`, each ``(entries,)``."""
        log = np.array(self.log, dtype=float).reshape(-1, len(EQUILIBRIUM_LOG))
        return {k: log[:, i] for i, k in enumerate(EQUILIBRIUM_LOG)}


def _between(x: np.ndarray, m: int) -> np.ndarray:
    """Rows of ``x`` ``(n, k)`` and ``m - 1`` evenly spaced between each two, ``((n - 1) m
    + 1, k)``: each segment at the fractions ``j/m``, then the last row."""
    f = np.arange(m) / m
    inner = x[:-1, None] + f[None, :, None] * np.diff(x, axis=0)[:, None]
    return np.concatenate([inner.reshape(-1, x.shape[1]), x[-1:]])


def obstacle(spec):
    """The :mod:`rod` obstacle of an obstacle spec (a resolved one: a pole has its axis)."""
    if spec.type == "corner":
        return Corner(point=tuple(spec.point), faces=True)
    return Pole(point=tuple(spec.point), radius=spec.radius, axis=tuple(spec.axis),
                length=spec.length)


def contact_summary(st) -> tuple:
    """``residual, iterations`` and the contact of an equilibrium state: the strongest
    contact's ``S`` and force, then over all obstacles the count of contacts, their ``S``
    range, the total force, and the winding angle about the pole wound most (``nan``
    where there is no contact)."""
    c = st.contact
    sets = [cs for cs in (getattr(st, "contacts", None) or ()) if cs.count]
    if sets:
        count = sum(cs.count for cs in sets)
        S_min = min(float(cs.S.min()) for cs in sets)
        S_max = max(float(cs.S.max()) for cs in sets)
        total = sum(float(cs.force.sum()) for cs in sets)
        winding = max((cs.winding for cs in sets), key=abs)
    else:
        count, S_min, S_max, total, winding = 0, math.nan, math.nan, 0.0, math.nan
    return (st.residual, st.iterations, c.S if c else math.nan, c.force if c else math.nan,
            count, S_min, S_max, total, winding)
