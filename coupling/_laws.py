"""Closed-form (D = 0) curvature laws of SI Sec. 4 and Eqs. 57-62.

Each law turns the current configuration into the rate ``d uhat / dt`` at every node,
``(n, 3)``; several stimuli add (SI Eq. 50). Laws carried by axial auxin transport use
the delay ``(l - s)/U`` or ``|s - s_c|/U`` in *current* arc length, with the signal held
at its ``t = 0`` value for earlier times (constant history, SI Sec. 8C).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rod import RodShape

from ._errors import SimulationError
from ._scenario import (
    Gravitropism,
    Growth,
    Nutation,
    Phototropism,
    Scenario,
    Thigmotropism,
)

__all__ = [
    "Context",
    "DelayLine",
    "GravitropismLaw",
    "PhototropismLaw",
    "NutationLaw",
    "ThigmotropismLaw",
    "gravity_in_sections",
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


class DelayLine:
    """History of a vector signal ``sigma(t)``, sampled at delayed times by linear
    interpolation (second order, as the time schemes), constant before the first entry.
    """

    def __init__(self, dim: int, horizon: float):
        self.dim = dim
        self.horizon = horizon  # longest delay that will be asked for (grown if needed)
        self._t = np.empty(256)
        self._v = np.empty((256, dim))
        self._n = 0

    def push(self, t: float, value: np.ndarray) -> None:
        if self._n == self._t.size:
            keep = self._window_start(t)
            # drop what no delay can reach any more, else grow
            if keep > self._n // 2:
                self._t[: self._n - keep] = self._t[keep : self._n]
                self._v[: self._n - keep] = self._v[keep : self._n]
                self._n -= keep
            else:
                self._t = np.concatenate([self._t, np.empty(self._t.size)])
                self._v = np.concatenate([self._v, np.empty_like(self._v)])
        if self._n and t <= self._t[self._n - 1]:
            self._n -= 1  # replaced (a re-evaluation at the same time)
        self._t[self._n] = t
        self._v[self._n] = value
        self._n += 1

    def _window_start(self, t_now: float) -> int:
        i = int(np.searchsorted(self._t[: self._n], t_now - self.horizon)) - 1
        return max(i, 0)

    def sample(self, tq: np.ndarray, t_now: float, v_now: np.ndarray) -> np.ndarray:
        """Values ``(m, dim)`` at times ``tq <= t_now``, with ``v_now`` the value at ``t_now``."""
        n = self._n
        if n and self._t[n - 1] >= t_now:
            n -= 1
        i0 = self._window_start(t_now) if n else 0
        i0 = min(i0, n)
        ts = np.empty(n - i0 + 1)
        ts[:-1] = self._t[i0:n]
        ts[-1] = t_now
        vs = np.empty((n - i0 + 1, self.dim))
        vs[:-1] = self._v[i0:n]
        vs[-1] = v_now
        return np.stack([np.interp(tq, ts, vs[:, k]) for k in range(self.dim)], axis=-1)


def gravity_in_sections(g: np.ndarray, shape: RodShape) -> np.ndarray:
    """``f = (g . d1, g . d2)`` at every node, ``(n, 2)`` (SI Sec. 4B)."""
    return np.einsum("k,nki->ni", g, shape.R[:, :, :2])


class GravitropismLaw:
    """SI Eqs. 33-34: ``d uhat1/dt = C f2``, ``d uhat2/dt = -C f1``, ``f_i = g . d_i``."""

    def __init__(self, spec: Gravitropism, sc: Scenario):
        self.C = spec.C
        self.g = sc.mechanics.g

    def rate(self, ctx: Context) -> np.ndarray:
        f = gravity_in_sections(self.g, ctx.shape)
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

    def __init__(self, spec: Phototropism, sc: Scenario):
        self.spec = spec
        self.C, self.U, self.Q = spec.C, spec.U, spec.Q
        self.radius = sc.rod.radius
        # longest delay ever asked for: the current length over U (grown with the rod)
        self.delay = DelayLine(2, horizon=2.0 * sc.rod.length / spec.U)

    def intensity(self, t: float) -> float:
        if self.spec.intensity == "day-night":
            return max(0.0, math.sin(self.spec.light.omega * t))
        return 1.0

    def direction(self, t: float, tip: np.ndarray) -> np.ndarray:
        """Unit vector from the tip towards the light, ``(3,)``."""
        light = self.spec.light
        p = light.position_at(t)
        if p is None:
            d = np.asarray(light.direction, float)
            return d / np.linalg.norm(d)
        d = p - tip
        dist = float(np.linalg.norm(d))
        if dist <= self.radius:
            raise SimulationError(f"the tip reached the light at t = {t:.6g} "
                                  f"(distance {dist:.3g} <= stem radius)")
        return d / dist

    def signal(self, t: float, shape: RodShape) -> np.ndarray:
        """``sigma(t) = I(t) (e . d1, e . d2)`` at the tip, ``(2,)``."""
        e = self.direction(t, shape.r[-1])
        return self.intensity(t) * (e @ shape.R[-1][:, :2])

    def rate(self, ctx: Context) -> np.ndarray:
        s = ctx.shape.s
        dist = s[-1] - s
        self.delay.horizon = max(self.delay.horizon, 1.01 * s[-1] / self.U)
        now = self.signal(ctx.t, ctx.shape)
        if ctx.accepted:
            self.delay.push(ctx.t, now)
        sig = self.delay.sample(ctx.t - dist / self.U, ctx.t, now)
        amp = self.C * np.exp(-self.Q * dist / self.U)
        out = np.zeros((s.size, 3))
        out[:, 0] = -amp * sig[:, 1]
        out[:, 1] = amp * sig[:, 0]
        return out


def _source_arclength(S: np.ndarray, s: np.ndarray, S_c: float) -> float:
    return float(np.interp(S_c, S, s))


class NutationLaw:
    """SI Eqs. 43-44 with ``theta(t) = theta0 + omega t + alpha sin(omega_hat t)``:

    ``d uhat1/dt = C sin(theta(t - |s - s_c|/U)) exp(-Q |s - s_c| / U)``,
    ``d uhat2/dt = -C cos(theta(t - |s - s_c|/U)) exp(-Q |s - s_c| / U)``,

    ``s_c`` the current arc length of the material source point ``S_c``; the oscillator
    is held at ``theta(0)`` for negative times (constant history).
    """

    def __init__(self, spec: Nutation, sc: Scenario):
        self.spec = spec
        self.S_c = sc.rod.length if spec.source is None else spec.source

    def theta(self, t):
        sp = self.spec
        t = np.maximum(t, 0.0)
        return sp.theta0 + sp.omega * t + sp.alpha * np.sin(sp.omega_hat * t)

    def rate(self, ctx: Context) -> np.ndarray:
        sp = self.spec
        s = ctx.shape.s
        dist = np.abs(s - _source_arclength(ctx.shape.S, s, self.S_c))
        th = self.theta(ctx.t - dist / sp.U)
        amp = sp.C * np.exp(-sp.Q * dist / sp.U)
        out = np.zeros((s.size, 3))
        out[:, 0] = amp * np.sin(th)
        out[:, 1] = -amp * np.cos(th)
        return out


def pole_limited_curvature(a: float, c: float, omega: float, U: float) -> float:
    """Curvature ``khat = cos^2(phi)/(a + c)`` of the helix wound on a pole (SI Sec. 8F),
    with ``sin(2 phi) = omega (a + c)/U`` fixing its pitch through the torsion ``omega/U``."""
    phi = 0.5 * math.asin(omega * (a + c) / U)
    return math.cos(phi) ** 2 / (a + c)


class ThigmotropismLaw:
    """SI Eqs. 57-58 about a contact at ``S_c`` with angle ``psi_c`` (from Eq. 47):

    ``d uhat1/dt = -C e^{-beta t} exp(-Q|s - s_c|/U) sin(psi_c + omega |s - s_c|/U)``,
    ``d uhat2/dt = +C e^{-beta t} exp(-Q|s - s_c|/U) cos(psi_c + omega |s - s_c|/U)``,

    ``beta`` the decay of SI Eq. 61. With ``pole_radius`` the curvature is frozen, node by
    node, when it reaches the pole-limited ``khat`` (SI Sec. 8F).
    """

    def __init__(self, spec: Thigmotropism, sc: Scenario):
        self.spec = spec
        self.khat = None
        if spec.pole_radius is not None:
            self.khat = pole_limited_curvature(sc.rod.radius, spec.pole_radius, spec.omega,
                                               spec.U)

    def rate(self, ctx: Context) -> np.ndarray:
        sp = self.spec
        s = ctx.shape.s
        dist = np.abs(s - _source_arclength(ctx.shape.S, s, sp.contact))
        phase = sp.angle + sp.omega * dist / sp.U
        amp = sp.C * math.exp(-sp.decay * ctx.t) * np.exp(-sp.Q * dist / sp.U)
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


def make_law(spec, sc: Scenario):
    """The closed-form law of one stimulus spec."""
    return _LAWS[type(spec)](spec, sc)
