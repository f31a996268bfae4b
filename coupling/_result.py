"""The result of a run: the stem at every output time (:class:`Result`), and the frames
the time loop reports to its observers (:class:`Frame`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rod import Metrics, RodShape

from ._specs import Scenario

__all__ = ["Frame", "Result", "collect"]

METRICS = ("length", "alignment", "curvature", "torsion")


@dataclass(frozen=True)
class Frame:
    """The stem at one output time.

    Attributes
    ----------
    t
        Time.
    shape
        Centreline and frames (:class:`rod.RodShape`).
    u, uhat
        Curvature and intrinsic curvature in the local frame, ``(n, 3)``.
    gamma
        Growth stretch, ``(n,)``.
    kappa, tau
        Frenet curvature and torsion (SI Eqs. 6-7), ``(n,)``.
    metrics
        The SI Sec. 5 metrics (:class:`rod.Metrics`).
    """

    t: float
    shape: RodShape
    u: np.ndarray
    uhat: np.ndarray
    gamma: np.ndarray
    kappa: np.ndarray
    tau: np.ndarray
    metrics: Metrics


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
    warnings
        Resolution warnings of the run (:class:`~coupling.ResolutionWarning`), one line
        each: a step or a segment beyond what the schemes resolve, and the fix.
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
    warnings: list = field(default_factory=list)

    @property
    def tip(self) -> np.ndarray:
        """Tip positions, ``(m, 3)``."""
        return self.r[:, -1]

    def shape(self, i: int) -> RodShape:
        """The rod at output time ``i``."""
        return RodShape(S=self.S, s=self.s[i], r=self.r[i], R=self.R[i])


def collect(sc: Scenario, S: np.ndarray, frames: list[Frame],
            outdir: Path | None = None) -> Result:
    """Stack output frames into a :class:`Result`."""
    return Result(
        scenario=sc,
        t=np.array([f.t for f in frames]),
        S=S,
        s=np.array([f.shape.s for f in frames]),
        r=np.array([f.shape.r for f in frames]),
        R=np.array([f.shape.R for f in frames]),
        u=np.array([f.u for f in frames]),
        uhat=np.array([f.uhat for f in frames]),
        gamma=np.array([f.gamma for f in frames]),
        kappa=np.array([f.kappa for f in frames]),
        tau=np.array([f.tau for f in frames]),
        metrics={k: np.array([getattr(f.metrics, k) for f in frames]) for k in METRICS},
        outdir=outdir,
    )
