"""The stimuli's specs: one frozen dataclass per ``[[stimulus]]`` type (gravitropism,
phototropism, nutation, thigmotropism, with the laws' SI equations in their docstrings),
the :class:`Light` a phototropic stimulus sees, and the :data:`STIMULI` table by type.

Split from :mod:`coupling._specs` (the other tables and the whole scenario) to keep each
module under ~450 lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._errors import ScenarioError
from ._fields import Vec3, _nonzero3, nonnegative, one_of, positive, spec_field

__all__ = [
    "Light",
    "Gravitropism",
    "Phototropism",
    "Nutation",
    "Thigmotropism",
    "Stimulus",
    "STIMULI",
]


def _latency():
    """The ``latency`` field every stimulus carries (one ``Field`` per class)."""
    return spec_field(0.0, check=nonnegative, doc="lag before the response starts: none "
                      "before t = latency (counted from the stimulus' start), then the "
                      "response to the stimulus as it was latency earlier")


@dataclass(frozen=True)
class Light:
    """A light: a point ``position``, a plane wave from ``direction`` (unit vector towards
    the light), or ``path = "arc"``: ``p(t) = (R cos wt, Y, R sin wt)`` (SI Sec. 8C)."""

    position: Vec3 | None = spec_field(None, length=3, doc="a point light at this position")
    direction: Vec3 | None = spec_field(None, length=3, check=_nonzero3, direction=True,
                                        doc="a light at infinity: unit vector towards it")
    path: str | None = spec_field(None, check=one_of("arc"),
                                  doc="'arc': a light moving on p(t) = (R cos wt, Y, R sin wt)",
                                  si="Sec. 8C")
    R: float | None = spec_field(None, check=positive, doc="radius of the arc")
    Y: float | None = spec_field(None, doc="height (y) of the arc")
    omega: float | None = spec_field(None, doc="angular speed of the path / day-night cycle")

    def __post_init__(self):
        given = [k for k in ("position", "direction", "path") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ScenarioError("", "give exactly one of 'position', 'direction', 'path'"
                                f" (got {given or 'none'})")
        if self.path == "arc":
            for k in ("R", "Y", "omega"):
                if getattr(self, k) is None:
                    raise ScenarioError(k, "missing required key for path = 'arc'")
        else:
            for k in ("R", "Y"):
                if getattr(self, k) is not None:
                    raise ScenarioError(k, "only used with path = 'arc'")

    def position_at(self, t: float) -> np.ndarray | None:
        if self.position is not None:
            return np.asarray(self.position, float)
        if self.path == "arc":
            w = self.omega * t
            return np.array([self.R * math.cos(w), self.Y, self.R * math.sin(w)])
        return None


@dataclass(frozen=True)
class Gravitropism:
    """SI Eqs. 33-34: ``d uhat1/dt = C f2``, ``d uhat2/dt = -C f1``.

    In fem mode the auxin solves SI Eq. 27 on the section with drift ``k``, turnover
    ``Q``, ring source ``C_in`` at ``r0`` (default half the inradius) and central sink
    ``C_out``; the growth sensitivity is derived so that ``C`` keeps its meaning,
    ``beta = C I1 Q^2 / (k (C_in - C_out))`` (SI Sec. 4B), and ``A_star`` defaults to the
    mean auxin ``(C_in - C_out)/(Q area)`` (no axial growth, SI Eq. 35). The default
    ``Q = 40 k / a`` puts the transport length ``k/Q`` at a twentieth of the distance
    from the source to the wall, where the closed form holds (validation/section.py).
    """

    C: float = spec_field(doc="C_grav", si="Eqs. 33-34")
    k: float = spec_field(1.0, check=positive, doc="fem: drift rate", si="Eq. 27")
    Q: float | None = spec_field(None, check=positive, doc="fem: turnover (default 40 k/a)",
                                 si="Eq. 27",
                                 computed="40 k/a")
    C_in: float = spec_field(1.0, doc="fem: ring source per section", si="Eq. 27")
    C_out: float = spec_field(0.5, check=nonnegative, doc="fem: central sink per section",
                              si="Eq. 27")
    r0: float | None = spec_field(None, check=positive, doc="fem: ring radius (default a/2)",
                                  si="Eq. 27",
                                  computed="a/2")
    A_star: float | None = spec_field(None, doc="fem: growth threshold (default mean auxin)",
                                      si="Eqs. 18, 35",
                                      computed="the mean auxin")
    latency: float = _latency()
    type: str = spec_field("gravitropism", doc="'gravitropism'")

    def __post_init__(self):
        if not self.C_in > self.C_out:
            raise ScenarioError("C_in", f"must exceed C_out = {self.C_out} (net auxin "
                                        f"C_in - C_out > 0 drives the response)")


@dataclass(frozen=True)
class Phototropism:
    """SI Eq. 39 with the transport delay ``(l - s)/U``; intensity ``I(t)`` (SI Sec. 8C)."""

    C: float = spec_field(doc="C_photo", si="Eq. 39")
    U: float = spec_field(check=positive, doc="axial auxin speed", si="Eqs. 36, 39")
    light: Light = spec_field(doc="`[stimulus.light]`: position, direction or path", si="Eq. 37")
    Q: float = spec_field(0.0, check=nonnegative, doc="turnover", si="Eq. 39")
    intensity: str = spec_field("constant", check=one_of("constant", "day-night"),
                                doc="'constant' or 'day-night': I = max(0, sin omega t)",
                                si="Sec. 8C")
    latency: float = _latency()
    type: str = spec_field("phototropism", doc="'phototropism'")

    def __post_init__(self):
        if self.intensity == "day-night" and self.light.omega is None:
            raise ScenarioError("light.omega", "needed by intensity = 'day-night' "
                                               "(I = max(0, sin omega t))")


@dataclass(frozen=True)
class Nutation:
    """SI Eqs. 43-44, ``theta(t) = theta0 + omega t + alpha sin(omega_hat t)``."""

    C: float = spec_field(doc="C_circ", si="Eqs. 43-44")
    U: float = spec_field(check=positive, doc="axial auxin speed", si="Eqs. 43-44")
    Q: float = spec_field(0.0, check=nonnegative, doc="turnover", si="Eqs. 43-44")
    source: float | None = spec_field(None, check=nonnegative,
                                      doc="S_c, material position of the oscillator (default tip)",
                                      si="Sec. 4D",
                                      computed="the tip, rod.length")
    theta0: float = spec_field(0.0, doc="initial phase of the oscillator", si="Eqs. 43-44")
    omega: float = spec_field(1.0, doc="angular speed of the oscillator", si="Eqs. 43-44")
    alpha: float = spec_field(0.0,
                              doc="amplitude of the non-uniform part of the phase",
                              si="Eqs. 43-44")
    omega_hat: float = spec_field(0.0, doc="angular speed of the non-uniform part", si="Eqs. 43-44")
    until: str | None = spec_field(None, check=one_of("contact"),
                                   doc="'contact': switched off at the first pole contact",
                                   si="Sec. 8G")
    latency: float = _latency()
    type: str = spec_field("nutation", doc="'nutation'")


@dataclass(frozen=True)
class Thigmotropism:
    """SI Eqs. 57-58 about the contact ``S_c`` at angle ``psi_c``, signal ``exp(-decay t)``
    (SI Eq. 61).

    How the stem wraps a pole, ``wrap``:

    - ``"contact"`` (the default when the scenario has a pole): the curvature keeps
      evolving and the solid pole's reaction keeps the stem outside it;
    - ``"freeze"`` (the default with a ``pole_radius`` and no pole obstacle): the SI's
      rule, Sec. 8F: the curvature of a node is frozen once it reaches the pole-limited
      ``khat`` (:func:`~coupling.pole_limited_curvature`).
    """

    C: float = spec_field(doc="C_thig", si="Eqs. 57-58")
    U: float = spec_field(check=positive, doc="axial auxin speed", si="Eqs. 57-58")
    Q: float = spec_field(0.0, check=nonnegative, doc="turnover", si="Eqs. 57-58")
    omega: float = spec_field(0.0, doc="rotational auxin speed in the section", si="Eqs. 45-46")
    contact: float = spec_field(0.0, check=nonnegative, doc="S_c", si="Eqs. 57-58")
    angle: float = spec_field(math.pi / 2, doc="psi_c", si="Eqs. 57-58")
    pole_radius: float | None = spec_field(None, check=positive, doc="c", si="Sec. 8F")
    decay: float = spec_field(0.0, check=nonnegative, doc="beta of SI Eq. 61")
    from_contact: bool = spec_field(False, doc="switched on at the first pole contact, with "
                                    "contact and angle taken from it; the stem below S_c "
                                    "then holds its shape (SI Sec. 8G)", si="Sec. 8G")
    wrap: str | None = spec_field(None, check=one_of("contact", "freeze"),
                                  doc="'contact': a solid pole limits the wrap; 'freeze': "
                                      "the curvature freezes at khat (SI Sec. 8F)")
    latency: float = _latency()
    type: str = spec_field("thigmotropism", doc="'thigmotropism'")


Stimulus = Gravitropism | Phototropism | Nutation | Thigmotropism
STIMULI = {
    "gravitropism": Gravitropism,
    "phototropism": Phototropism,
    "nutation": Nutation,
    "thigmotropism": Thigmotropism,
}
