"""Contact events: the first touch of a pole switches stimuli on and off (SI Sec. 8G).

At the first contact of the stem with a pole, stimuli with ``until = "contact"`` stop
(the nutation that found the pole), those with ``from_contact = true`` start about the
detected contact point ``S_c`` and angle ``psi_c`` (thigmotropism), and the stem below
``S_c`` holds its shape. With a ``pole_radius`` the touch curvature is limited to the
pole's ``khat`` (SI Sec. 8F, :func:`~coupling.pole_limited_curvature`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rod import Pole, proximity

from ._laws import Context, make_law, pole_limited_curvature
from ._specs import Scenario

__all__ = ["ContactEvents", "pole_limit"]


def _until_contact(x) -> bool:
    return getattr(getattr(x, "spec", x), "until", None) == "contact"


def _from_contact(spec) -> bool:
    return getattr(spec, "from_contact", False)


def pole_limit(sc: Scenario, specs) -> float | None:
    """The smallest pole-limited curvature ``khat`` of the touch stimuli among ``specs``
    (SI Sec. 8F), or ``None`` when none has a ``pole_radius``."""
    k = [pole_limited_curvature(sc.rod.radius, st.pole_radius, st.omega, st.U)
         for st in specs if st.type == "thigmotropism" and st.pole_radius is not None]
    return min(k, default=None)


class ContactEvents:
    """Watches for the first pole contact and switches the stimuli when it happens.

    Parameters
    ----------
    scenario
        The scenario (its poles, stimuli and rod radius).
    S
        Material grid ``(n,)``.
    specs
        The stimuli carried by closed-form laws (the others are FEM sources).

    Attributes
    ----------
    events
        ``{"t", "type", "S", "psi", "point"}`` per event (one at most today).
    frozen
        ``(n,)`` bool: nodes whose curvature no longer evolves (below ``S_c``, or at the
        pole-limited ``khat``).
    khat
        The pole-limited curvature in force, or ``None``.
    """

    def __init__(self, scenario: Scenario, S: np.ndarray, specs):
        sc = scenario
        self.sc = sc
        self.S = S
        self.poles = [Pole(point=tuple(ob.point), radius=ob.radius,
                           axis=tuple(-sc.mechanics.g)) for ob in sc.obstacle
                      if ob.type == "pole"]
        self.pending = [st for st in specs if _from_contact(st)]
        self.events: list[dict] = []
        self.frozen = np.zeros(S.size, dtype=bool)
        self.khat = pole_limit(sc, [st for st in sc.stimulus if not _from_contact(st)])

    def initial_laws(self, specs) -> list:
        """The closed-form laws in force from ``t = 0`` (all but those waiting)."""
        return [make_law(st, self.sc) for st in specs if not _from_contact(st)]

    def waiting(self, laws, sources) -> bool:
        """Whether any stimulus waits for a contact event."""
        return bool(self.pending or any(_until_contact(x) for x in laws)
                    or any(src.waiting for src in sources))

    def check(self, ctx: Context, laws: list, sources) -> list:
        """Look for the first contact in the accepted configuration ``ctx``; on contact,
        record it, switch the stimuli and return the new closed-form laws (else
        ``laws`` unchanged)."""
        if not self.poles or self.events or not self.waiting(laws, sources):
            return laws
        prox = proximity(ctx.shape, self.poles, ctx.gamma, radius=self.sc.rod.radius)
        hit = [p for p in prox if p.gap <= 0.0]
        if not hit:
            return laws
        p = min(hit, key=lambda q: q.gap)
        t = ctx.t
        self.events.append({"t": float(t), "type": "contact", "S": float(p.S),
                            "psi": float(p.psi), "point": [float(x) for x in p.point]})
        laws = [law for law in laws if not _until_contact(law)]
        for st in self.pending:
            spec = dataclasses.replace(st, contact=float(p.S), angle=float(p.psi),
                                       from_contact=False)
            laws.append(make_law(spec, self.sc, t0=t))
        self.pending = []
        for src in sources:
            src.on_contact(float(p.S), float(p.psi), t, ctx)
        self.khat = pole_limit(self.sc, self.sc.stimulus)
        self.frozen |= self.S < p.S
        return laws
