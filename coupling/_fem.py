"""FEM mode: auxin fields solved by finite elements on the stem's cross-sections.

``build_sources`` turns a scenario with ``transport.model = "fem"`` into auxin sources
for the time loop and the :class:`~coupling._growth.GrowthField` they feed. Gravitropism
solves the steady drift problem SI Eq. 27 on the section for any ``D`` (via
``tissue.DriftResponse``, precomputed once over the directions ``f`` and interpolated);
its growth sensitivity is derived from ``C``, ``beta = C I1 Q^2 / (k (C_in - C_out))``
(SI Sec. 4B), so that ``C`` means the same in both modes and the closed form
``d uhat1/dt = C f2`` is recovered wherever ``M2 = k f2 (C_in - C_out)/Q^2`` holds.

Each source has ``stimulus_type``, ``fields`` ``(K, n_dofs)``, ``beta``, ``A_star``,
``coefficients(ctx) -> (n, K)`` (the auxin at every rod node as a combination of
``fields``), ``field(ctx) -> (n, n_dofs)`` for output, and the step hooks
``advance(t, dt)`` / ``accept()``.
"""

from __future__ import annotations

import math

import numpy as np

from ._errors import ScenarioError
from ._growth import GrowthField
from ._scenario import Gravitropism, Scenario

__all__ = ["build_section", "build_sources", "DriftSource", "section_defaults"]


def _inradius(sc: Scenario) -> float:
    sec = sc.rod.section
    if sec.shape == "ellipse":
        return min(sec.a, sec.b)
    return sc.rod.radius


def section_defaults(sc: Scenario, spec: Gravitropism, inradius: float | None = None):
    """``(r0, Q)`` of a gravitropism spec with its defaults filled in."""
    a = _inradius(sc) if inradius is None else inradius
    r0 = 0.5 * a if spec.r0 is None else spec.r0
    Q = 40.0 * spec.k / a if spec.Q is None else spec.Q
    return r0, Q


def build_section(sc: Scenario):
    """The cross-section mesh of a fem run: mesh-aligned ring at the gravitropic source
    radius and layers graded towards the wall (where the drift layer of width D/k sits)."""
    import tissue

    spec = sc.rod.section
    grav = [st for st in sc.stimulus if isinstance(st, Gravitropism)]
    a = _inradius(sc)
    h = sc.transport.h if sc.transport.h is not None else a / 20.0
    ring, wall = None, None
    if grav and spec.shape != "mesh":
        r0, _ = section_defaults(sc, grav[0])
        ring = r0
        k = grav[0].k
        D = sc.transport.diffusivity_section
        wall = min(h, max(D, k * h / 40.0) / (2.0 * k))
    try:
        if spec.shape == "mesh":
            return tissue.from_mesh(spec.mesh)
        if spec.shape == "ellipse":
            return tissue.ellipse(spec.a, spec.b, h, ring=ring, wall_layer=wall)
        return tissue.disk(sc.rod.radius, h, ring=ring, wall_layer=wall)
    except tissue.TissueError as err:
        raise ScenarioError(f"rod.section.{err.key}", err.detail) from None


class DriftSource:
    """Gravitropic auxin from the steady drift problem on the section (SI Eq. 27)."""

    stimulus_type = "gravitropism"

    def __init__(self, spec: Gravitropism, sc: Scenario, section):
        import tissue

        r0, Q = section_defaults(sc, spec, section.inradius)
        dC = spec.C_in - spec.C_out
        try:
            params = tissue.DriftParams(k=spec.k, Q=Q, r0=r0, C_in=spec.C_in,
                                        C_out=spec.C_out, D=sc.transport.diffusivity_section)
            self.response = tissue.DriftResponse(section, params, n_rho=sc.transport.n_rho)
        except tissue.TissueError as err:
            raise ScenarioError(f"stimulus.{err.key}", err.detail) from None
        self.params = params
        self.fields = self.response.fields
        self.beta = spec.C * section.I1 * Q**2 / (spec.k * dC)
        self.A_star = dC / (Q * section.area) if spec.A_star is None else spec.A_star
        self.g = sc.mechanics.g

    def _f(self, ctx) -> np.ndarray:
        """``f = (g . d1, g . d2)`` at every node, ``(n, 2)``."""
        return np.einsum("k,nki->ni", self.g, ctx.shape.R[:, :, :2])

    def coefficients(self, ctx) -> np.ndarray:
        return self.response.weights(self._f(ctx))

    def field(self, ctx, nodes=slice(None)) -> np.ndarray:
        """Auxin on the sections of the rod ``nodes``, ``(k, n_dofs)``."""
        return self.response.field(self._f(ctx)[nodes])

    def advance(self, t: float, dt: float) -> None:
        pass

    def accept(self) -> None:
        pass


def build_sources(sc: Scenario, S: np.ndarray):
    """Auxin sources of a fem-mode scenario and the growth field over their fields.

    Stimuli without a FEM model here are left to their closed-form laws (the time loop
    runs both side by side; SI Eq. 50: the rates add).
    """
    section = build_section(sc)
    sources = []
    for st in sc.stimulus:
        if isinstance(st, Gravitropism):
            sources.append(DriftSource(st, sc, section))
    if not math.isfinite(sum(src.beta for src in sources)):
        raise ScenarioError("stimulus", "the derived growth sensitivity is not finite")
    gf = GrowthField(section, [src.fields for src in sources])
    return sources, gf
