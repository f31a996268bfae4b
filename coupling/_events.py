"""Contact events: the first touch of a pole switches stimuli on and off (SI Sec. 8G).

Poles are solid (the equilibrium keeps the stem outside them). The first time the stem
touches one, stimuli with ``until = "contact"`` stop (the nutation that found the pole),
those with ``from_contact = true`` start about the contact point ``S_c`` and angle
``psi_c`` found by the mechanics (thigmotropism), and the stem below ``S_c`` holds its
shape and its length: neither its curvature nor its growth evolves any more (SI Sec. 8G
evolves only ``S > S_c``). That hold is for the rest of the run, even if the stem should
leave the pole (the SI is silent there; the touch that started the wrap is one event).

The onset is located in time: while the stem approaches a pole, its clearance ``c(t)``
(:func:`rod.clearance`) is extrapolated from the last two accepted steps, and the
predicted contact time is a breakpoint the loop lands a step on (a secant iteration
along the run), until the clearance is below ``ONSET_TOL (a + c)``.

With ``wrap = "freeze"`` a touch stimulus also limits the curvature to the pole's
``khat`` (SI Sec. 8F, :func:`~coupling.pole_limited_curvature`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from rod import clearance, proximity

from ._laws import Context, make_law, pole_limited_curvature
from ._specs import Scenario

__all__ = ["ContactEvents", "ONSET_TOL", "pole_limit"]

# The stem counts as touching a pole when its clearance is below this fraction of a + c:
# far below the resolution of the shape, far above the equilibrium's gap tolerance.
ONSET_TOL = 1e-6
# The loop lands a step at this fraction of the way to the predicted contact time.
_AIM = 0.9


def _until_contact(x) -> bool:
    return getattr(getattr(x, "spec", x), "until", None) == "contact"


def _from_contact(spec) -> bool:
    return getattr(spec, "from_contact", False)


def pole_limit(sc: Scenario, specs) -> float | None:
    """The smallest pole-limited curvature ``khat`` of the touch stimuli among ``specs``
    that wrap by freezing (SI Sec. 8F), or ``None``."""
    k = [pole_limited_curvature(sc.rod.radius, st.pole_radius, st.omega, st.U)
         for st in specs if st.type == "thigmotropism" and st.wrap == "freeze"]
    return min(k, default=None)


class ContactEvents:
    """Watches for the first pole contact and switches the stimuli when it happens.

    Parameters
    ----------
    scenario
        The scenario (its poles, stimuli and rod radius), resolved.
    S
        Material grid ``(n,)``.
    specs
        The stimuli carried by closed-form laws (the others are FEM sources).
    poles
        The :class:`rod.Pole` obstacles of the mechanics, in the scenario's order.

    Attributes
    ----------
    events
        ``{"t", "type", "S", "psi", "point", "obstacle"}`` per event (one at most today).
    frozen
        ``(n,)`` bool: nodes whose curvature no longer evolves (below ``S_c``, or at the
        pole-limited ``khat``).
    held
        ``(n,)`` bool: nodes below ``S_c`` after the event, whose length is held too.
    khat
        The pole-limited curvature in force, or ``None``.
    """

    def __init__(self, scenario: Scenario, S: np.ndarray, specs, poles=()):
        sc = scenario
        self.sc = sc
        self.S = S
        self.poles = list(poles)
        self.pending = [st for st in specs if _from_contact(st)]
        self.events: list[dict] = []
        self.frozen = np.zeros(S.size, dtype=bool)
        self.held = np.zeros(S.size, dtype=bool)
        self.held_gamma = None
        self.khat = pole_limit(sc, [st for st in sc.stimulus if not _from_contact(st)])
        reach = min((p.radius for p in self.poles), default=0.0) + sc.rod.radius
        self.tol = ONSET_TOL * reach
        self._seen: list[tuple[float, float]] = []  # (t, clearance) of the last checks
        self.onset: float | None = None  # the predicted contact time

    def initial_laws(self, specs) -> list:
        """The closed-form laws in force from ``t = 0`` (all but those waiting)."""
        return [make_law(st, self.sc) for st in specs if not _from_contact(st)]

    def waiting(self, laws, sources) -> bool:
        """Whether any stimulus waits for a contact event."""
        return bool(self.pending or any(_until_contact(x) for x in laws)
                    or any(src.waiting for src in sources))

    def check(self, ctx: Context, laws: list, sources, state=None) -> list:
        """Look for the first contact in the accepted configuration ``ctx`` (``state``: its
        equilibrium, whose contact sets say what touches); on contact, record it, switch
        the stimuli and return the new closed-form laws (else ``laws`` unchanged)."""
        self.onset = None
        if not self.poles or self.events or not self.waiting(laws, sources):
            return laws
        radius = self.sc.rod.radius
        gap = clearance(ctx.shape, self.poles, ctx.gamma, radius)
        touched = self._touched(state)
        if touched is None and gap > self.tol:
            self._predict(ctx.t, gap)
            return laws
        if touched is not None:
            j, S_c, psi, point = touched
        else:
            prox = proximity(ctx.shape, self.poles, ctx.gamma, radius=radius)
            j = int(np.argmin([p.gap for p in prox]))
            S_c, psi, point = prox[j].S, prox[j].psi, prox[j].point
        t = ctx.t
        self.events.append({"t": float(t), "type": "contact", "S": float(S_c),
                            "psi": float(psi), "point": [float(x) for x in point],
                            "obstacle": self._obstacle_index(j)})
        laws = [law for law in laws if not _until_contact(law)]
        for st in self.pending:
            spec = dataclasses.replace(st, contact=float(S_c), angle=float(psi),
                                       from_contact=False)
            laws.append(make_law(spec, self.sc, t0=t))
        self.pending = []
        for src in sources:
            src.on_contact(float(S_c), float(psi), t, ctx)
        self.khat = pole_limit(self.sc, self.sc.stimulus)
        self.held = self.S < S_c
        self.held_gamma = np.array(ctx.gamma[self.held], dtype=float)
        self.frozen |= self.held
        return laws

    def _obstacle_index(self, j: int) -> int:
        """Index in the scenario's obstacles of the ``j``-th pole."""
        return [i for i, ob in enumerate(self.sc.obstacle) if ob.type == "pole"][j]

    def _touched(self, state):
        """``(pole, S, psi, point)`` of the strongest contact on a pole in the
        equilibrium ``state``, or ``None``."""
        sets = getattr(state, "contacts", None) if state is not None else None
        if not sets:
            return None
        pole_index = [i for i, ob in enumerate(self.sc.obstacle) if ob.type == "pole"]
        best = None
        for j, i in enumerate(pole_index):
            cs = sets[i] if i < len(sets) else None
            if cs is None or not cs.count:
                continue
            k = int(np.argmax(cs.force))
            if best is None or cs.force[k] > best[0]:
                best = (float(cs.force[k]), j, float(cs.S[k]), float(cs.psi[k]), cs.point[k])
        return None if best is None else best[1:]

    def _predict(self, t: float, gap: float) -> None:
        """Predict the contact time from the clearance at the last accepted checks: the
        root of the quadratic through the last three (the clearance of an approaching
        stem is smooth; a chord through two overshoots where it accelerates), else of
        the chord through the last two; approaching poles only."""
        self._seen = [*self._seen[-2:], (t, gap)] if self._seen else [(t, gap)]
        if len(self._seen) < 2 or not gap < self._seen[-2][1]:
            return
        (t1, g1), (t2, g2) = self._seen[-2:]
        slope = (g2 - g1) / (t2 - t1)
        t_hit = t2 - g2 / slope
        if len(self._seen) == 3:
            t0, g0 = self._seen[0]
            curv = (slope - (g1 - g0) / (t1 - t0)) / (t2 - t0)  # g'' / 2
            # g(t2 + x) = g2 + b x + curv x^2 with b the slope at t2
            b = slope + curv * (t2 - t1)
            disc = b * b - 4.0 * curv * g2
            if curv != 0.0 and disc >= 0.0:
                # the root nearest ahead, in the form free of cancellation
                x = -2.0 * g2 / (b - math.copysign(math.sqrt(disc), b))
                if x > 0.0:
                    t_hit = t2 + x
        if math.isfinite(t_hit) and t_hit > t2:
            # aim a little short, so that the steps close in on the contact from outside
            # (each prediction from nearer points is better: a few short steps in all)
            self.onset = t_hit if g2 < 10.0 * self.tol else t2 + _AIM * (t_hit - t2)
