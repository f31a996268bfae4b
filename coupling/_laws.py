"""Closed-form (D = 0) curvature laws of SI Sec. 4 and Eqs. 57-62.

Each law turns the current configuration into the rate ``d uhat / dt`` at every node,
``(n, 3)``; several stimuli add (SI Eq. 50). A stimulus with a ``latency`` responds from
``t0 + latency`` on, to the stimulus as it was ``latency`` earlier
(:class:`~coupling.Latency`; ``t0`` its start). Laws carried by axial auxin transport use
the delay ``(l - s)/U`` or ``|s - s_c|/U`` in *current* arc length, with the signal held
at its ``t = 0`` value for earlier times (constant history, SI Sec. 8C).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rod import RodShape, helix_on_pole

from ._signals import (
    BREAKPOINT_SNAP,
    DelayLine,
    Latency,
    LightSignal,
    gravity_in_sections,
    oscillator_phase,
    source_arclength,
    touch_amplitude,
)
from ._specs import Growth, Scenario
from ._stimulus_specs import Gravitropism, Nutation, Phototropism, Thigmotropism

__all__ = [
    "Context",
    "GravitropismLaw",
    "PhototropismLaw",
    "NutationLaw",
    "ThigmotropismLaw",
    "make_law",
    "pole_limited_curvature",
    "tip_growth_rate",
]


@dataclass(frozen=True)
class Context:
    """What a law may read: time, configuration and curvatures at that time."""

    t: float
    shape: RodShape
    u: np.ndarray  # (n, 3) actual curvature
    uhat: np.ndarray  # (n, 3) intrinsic curvature
    gamma: np.ndarray  # (n,)
    accepted: bool = False  # the accepted state at t (first stage of a step)
    left: bool = False  # a stage at the end of a step: rates that jump at t read t^-


class GravitropismLaw:
    """SI Eqs. 33-34: ``d uhat1/dt = C f2``, ``d uhat2/dt = -C f1``, ``f_i = g . d_i``."""

    def __init__(self, spec: Gravitropism, sc: Scenario, t0: float = 0.0):
        self.spec = spec
        self.C = spec.C
        self.g = sc.mechanics.g
        self.lag = Latency(spec.latency, t0, BREAKPOINT_SNAP * sc.time.dt)
        # with a latency, f at every node is read ``latency`` back: its history
        self.history = DelayLine(2 * sc.rod.nodes, 1.5 * spec.latency) if self.lag else None

    def rate(self, ctx: Context) -> np.ndarray:
        f = gravity_in_sections(self.g, ctx.shape)
        if self.lag:
            if ctx.accepted:
                self.history.push(ctx.t, f.ravel())
            if not self.lag.responding(ctx.t, ctx.left):
                return np.zeros((f.shape[0], 3))
            f = self.history.sample_at(self.lag.time(ctx.t), ctx.t, f.ravel()).reshape(f.shape)
        out = np.zeros((f.shape[0], 3))
        out[:, 0] = self.C * f[:, 1]
        out[:, 1] = -self.C * f[:, 0]
        return out


class PhototropismLaw:
    """SI Eq. 39 and its companion for ``uhat2``:

    ``d uhat1/dt = -C exp(-Q(l-s)/U) sigma2(t - (l-s)/U)``,
    ``d uhat2/dt = +C exp(-Q(l-s)/U) sigma1(t - (l-s)/U)``,

    with the tip signal ``sigma_i(t) = I(t) e(t) . d_i(l, t)``, ``e`` the unit vector from
    the tip to the light (point, plane wave or moving arc) and ``I`` the intensity
    (``1``, or ``max(0, sin omega t)`` for the day-night cycle, SI Sec. 8C).
    """

    def __init__(self, spec: Phototropism, sc: Scenario, t0: float = 0.0):
        self.spec = spec
        self.C, self.U, self.Q = spec.C, spec.U, spec.Q
        self.light = LightSignal(spec, sc.rod.radius)
        self.lag = Latency(spec.latency, t0, BREAKPOINT_SNAP * sc.time.dt)
        # longest delay ever asked for: the current length over U (grown with the rod),
        # plus the latency
        self.delay = DelayLine(2, horizon=2.0 * sc.rod.length / spec.U + spec.latency)

    def rate(self, ctx: Context) -> np.ndarray:
        s = ctx.shape.s
        dist = s[-1] - s
        self.delay.horizon = max(self.delay.horizon, 1.01 * s[-1] / self.U + self.lag.latency)
        now = self.light.signal(ctx.t, ctx.shape)
        if ctx.accepted:
            self.delay.push(ctx.t, now)
        if self.lag and not self.lag.responding(ctx.t, ctx.left):
            return np.zeros((s.size, 3))
        sig = self.delay.sample(self.lag.time(ctx.t) - dist / self.U, ctx.t, now)
        amp = self.C * np.exp(-self.Q * dist / self.U)
        out = np.zeros((s.size, 3))
        out[:, 0] = -amp * sig[:, 1]
        out[:, 1] = amp * sig[:, 0]
        return out


class NutationLaw:
    """SI Eqs. 43-44 with ``theta(t) = theta0 + omega t + alpha sin(omega_hat t)``:

    ``d uhat1/dt = C sin(theta(t - |s - s_c|/U)) exp(-Q |s - s_c| / U)``,
    ``d uhat2/dt = -C cos(theta(t - |s - s_c|/U)) exp(-Q |s - s_c| / U)``,

    ``s_c`` the current arc length of the material source point ``S_c``; the oscillator
    is held at ``theta(0)`` for negative times (constant history).
    """

    def __init__(self, spec: Nutation, sc: Scenario, t0: float = 0.0):
        self.spec = spec
        self.S_c = sc.rod.length if spec.source is None else spec.source
        self.lag = Latency(spec.latency, t0, BREAKPOINT_SNAP * sc.time.dt)

    def rate(self, ctx: Context) -> np.ndarray:
        sp = self.spec
        s = ctx.shape.s
        dist = np.abs(s - source_arclength(ctx.shape.S, s, self.S_c))
        if self.lag and not self.lag.responding(ctx.t, ctx.left):
            return np.zeros((s.size, 3))
        th = oscillator_phase(sp, self.lag.time(ctx.t) - dist / sp.U)
        amp = sp.C * np.exp(-sp.Q * dist / sp.U)
        out = np.zeros((s.size, 3))
        out[:, 0] = amp * np.sin(th)
        out[:, 1] = -amp * np.cos(th)
        return out


def pole_limited_curvature(a: float, c: float, omega: float, U: float) -> float:
    """Curvature ``khat = cos^2(phi)/(a + c)`` of the helix wound on a pole (SI Sec. 8F).

    A helix of radius ``rho = a + c`` and angle ``phi`` (tangent against the pole's
    cross-section) has curvature ``cos^2(phi)/rho`` and torsion ``sin(2 phi)/(2 rho)``;
    its torsion being the touch's ``omega/U`` (SI Eq. 60) fixes
    ``sin(2 phi) = 2 omega (a + c)/U``. (The SI prints ``sin(2 phi) = omega (a + c)/U``,
    a factor 2 short: with it the frozen helix has radius ``rho/(1 + 3 sin^2 phi)``,
    inside the pole; tests/test_laws.py measures both.) The curvature of
    :func:`rod.helix_on_pole`, which derives it."""
    return helix_on_pole(a, c, omega, U)[0]


class ThigmotropismLaw:
    """SI Eqs. 57-58 about a contact at ``S_c`` with angle ``psi_c`` (from Eq. 47):

    ``d uhat1/dt = -C e^{-beta t} exp(-Q|s - s_c|/U) sin(psi_c + omega |s - s_c|/U)``,
    ``d uhat2/dt = +C e^{-beta t} exp(-Q|s - s_c|/U) cos(psi_c + omega |s - s_c|/U)``,

    ``beta`` the decay of SI Eq. 61. With ``pole_radius`` the curvature is frozen, node by
    node, when it reaches the pole-limited ``khat`` (SI Sec. 8F).
    """

    def __init__(self, spec: Thigmotropism, sc: Scenario, t0: float = 0.0):
        self.spec = spec
        self.lag = Latency(spec.latency, t0, BREAKPOINT_SNAP * sc.time.dt)
        self.khat = None
        if spec.pole_radius is not None:
            self.khat = pole_limited_curvature(sc.rod.radius, spec.pole_radius, spec.omega,
                                               spec.U)

    def rate(self, ctx: Context) -> np.ndarray:
        sp = self.spec
        s = ctx.shape.s
        dist = np.abs(s - source_arclength(ctx.shape.S, s, sp.contact))
        if self.lag and not self.lag.responding(ctx.t, ctx.left):
            return np.zeros((s.size, 3))
        phase = sp.angle + sp.omega * dist / sp.U
        amp = sp.C * touch_amplitude(sp, self.lag.time(ctx.t)) * np.exp(-sp.Q * dist / sp.U)
        out = np.zeros((s.size, 3))
        out[:, 0] = -amp * np.sin(phase)
        out[:, 1] = amp * np.cos(phase)
        return out


def tip_growth_rate(g: Growth, shape: RodShape) -> np.ndarray:
    """SI Eq. 42 as printed: ``d gamma/dt = beta [exp(-Q(l-s)/U) (delta_C/Q - 1) - A_star]``.

    (Integrating SI Eq. 41 over a section gives the mean auxin
    ``delta_C/Q (1 - exp(-Q(l-s)/U))`` instead, growth focused at the base; the printed
    form is the one the SI describes as "growth focused at the tip" and is kept.)
    """
    dist = shape.s[-1] - shape.s
    return g.beta * (np.exp(-g.Q * dist / g.U) * (g.delta_C / g.Q - 1.0) - g.A_star)


_LAWS = {
    Gravitropism: GravitropismLaw,
    Phototropism: PhototropismLaw,
    Nutation: NutationLaw,
    Thigmotropism: ThigmotropismLaw,
}


def make_law(spec, sc: Scenario, t0: float = 0.0):
    """The closed-form law of one stimulus spec, the stimulus starting at ``t0``."""
    return _LAWS[type(spec)](spec, sc, t0)
