"""What each stimulus presents to the stem: the signals the laws and the FEM sources read.

- gravity: its components in every cross-section, ``f = (g.d1, g.d2)`` (SI Sec. 4B);
- light: the unit vector ``e`` from the tip towards the light (a point, a plane wave or a
  moving arc, SI Sec. 8C) and the intensity ``I(t)``, giving the tip signal
  ``sigma(t) = I(t) (e.d1, e.d2)`` (SI Eq. 37);
- the internal oscillator: its phase ``theta(t) = theta0 + omega t + alpha sin(omega_hat t)``
  (SI Eqs. 43-44);
- touch: ``exp(-decay t)`` times the direction ``(cos psi_c, sin psi_c)`` of the contact
  (SI Eqs. 57-58, 61).

A signal carried along the stem reaches a point after the transport delay; the
:class:`DelayLine` keeps its history (constant before ``t = 0``, SI Sec. 8C).

Every stimulus may also have a *latency* (perception and signalling take time, which no
SI law has; :class:`Latency`): a stimulus that starts at ``t0`` (``0``, or the contact
time of a touch that waits for one) gets no response before ``t0 + latency``, and after
that the response is to the stimulus as it was ``latency`` earlier. Before its start
there was no stimulus, so nothing responds (unlike the transport delay's constant
history, which describes auxin already on its way at ``t = 0``).
"""

from __future__ import annotations

import math

import numpy as np

from rod import RodShape

from ._errors import SimulationError
from ._limits import unit
from ._stimulus_specs import Nutation, Phototropism, Thigmotropism

__all__ = [
    "BREAKPOINT_SNAP",
    "DelayLine",
    "Latency",
    "LightSignal",
    "gravity_in_sections",
    "oscillator_phase",
    "source_arclength",
    "touch_amplitude",
]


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

    def sample_at(self, tq: float, t_now: float, v_now: np.ndarray) -> np.ndarray:
        """The value ``(dim,)`` at one time ``tq <= t_now`` (as :meth:`sample`, for a
        signal with many components, e.g. one per node, read at a single delayed time)."""
        n = self._n
        if n and self._t[n - 1] >= t_now:
            n -= 1
        if n == 0 or tq >= t_now:
            return np.array(v_now, dtype=float)
        ts = self._t[:n]
        if tq <= ts[0]:
            return self._v[0].copy()
        i = int(np.searchsorted(ts, tq, side="right"))  # ts[i-1] <= tq < ts[i] (or t_now)
        t1, v1 = (ts[i], self._v[i]) if i < n else (t_now, v_now)
        w = (tq - ts[i - 1]) / (t1 - ts[i - 1])
        return (1.0 - w) * self._v[i - 1] + w * np.asarray(v1, dtype=float)


# A rate that switches on within this fraction of time.dt of a step's end counts as
# switching on there (the loop lands steps on switch times; float times carry round-off).
BREAKPOINT_SNAP = 1e-6


class Latency:
    """The perception lag of one stimulus.

    Parameters
    ----------
    latency
        Lag ``>= 0`` between a stimulus and the start of the response to it.
    t0
        When the stimulus starts (``0``; the contact time of a touch that waits for one).
    tol
        Times within ``tol`` of the start count as the start (``BREAKPOINT_SNAP dt``).

    The response at ``t`` is to the stimulus at :meth:`time` ``= t - latency``, and there
    is none while :meth:`responding` is false (``t < t0 + latency``). The response jumps
    on at :attr:`start`: the time loop lands a step there, and a stage at the end of a
    step reads the rate's left limit (``left = True``), one at its start the right one, so
    that the time scheme keeps its order.
    """

    def __init__(self, latency: float, t0: float = 0.0, tol: float = 0.0):
        self.latency = float(latency)
        self.t0 = float(t0)
        self.tol = float(tol)

    def __bool__(self) -> bool:
        return self.latency > 0.0

    @property
    def start(self) -> float:
        """When the response starts, ``t0 + latency``."""
        return self.t0 + self.latency

    def responding(self, t: float, left: bool = False) -> bool:
        """Whether the response has started at time ``t`` (``left``: just before ``t``)."""
        return t > self.start + self.tol if left else t >= self.start - self.tol

    def time(self, t):
        """The time of the stimulus a response at ``t`` answers, ``t - latency``."""
        return t - self.latency


def gravity_in_sections(g: np.ndarray, shape: RodShape) -> np.ndarray:
    """``f = (g . d1, g . d2)`` at every node, ``(n, 2)`` (SI Sec. 4B)."""
    return np.einsum("k,nki->ni", g, shape.R[:, :, :2])


def source_arclength(S: np.ndarray, s: np.ndarray, S_c: float) -> float:
    """Current arc length ``s_c`` of the material point ``S_c`` (linear between nodes)."""
    return float(np.interp(S_c, S, s))


class LightSignal:
    """The light a phototropic stem sees (SI Sec. 8C, Eq. 37).

    Parameters
    ----------
    spec
        The phototropism spec: its ``light`` (point, plane wave or arc) and ``intensity``.
    radius
        Stem radius: a tip closer than this to a point light has reached it (an error).
    """

    def __init__(self, spec: Phototropism, radius: float):
        self.spec = spec
        self.radius = radius

    def intensity(self, t: float) -> float:
        """``I(t)``: ``1``, or ``max(0, sin omega t)`` for the day-night cycle."""
        if self.spec.intensity == "day-night":
            return max(0.0, math.sin(self.spec.light.omega * t))
        return 1.0

    def direction(self, t: float, tip: np.ndarray) -> np.ndarray:
        """Unit vector ``e`` from the tip towards the light, ``(3,)``."""
        light = self.spec.light
        p = light.position_at(t)
        if p is None:
            return unit(light.direction)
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


def oscillator_phase(spec: Nutation, t):
    """``theta(t) = theta0 + omega t + alpha sin(omega_hat t)`` (SI Eqs. 43-44), held at
    ``theta(0)`` for negative times (constant history); ``t`` a float or an array."""
    t = np.maximum(t, 0.0)
    return spec.theta0 + spec.omega * t + spec.alpha * np.sin(spec.omega_hat * t)


def touch_amplitude(spec: Thigmotropism, t: float) -> float:
    """The touch signal's decay ``exp(-decay t)`` (SI Eq. 61)."""
    return math.exp(-spec.decay * t)
