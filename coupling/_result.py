"""The result of a run: the stem at every output time (:class:`Result`), and the frames
the time loop reports to its observers (:class:`Frame`).

A result describes itself as an ``xarray.Dataset`` (:meth:`Result.to_xarray`) and as a
tidy ``pandas.DataFrame`` (:meth:`Result.to_dataframe`); both libraries are imported only
when asked for (the ``export`` extra).
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rod import Metrics, RodShape

from ._specs import Scenario
from ._tables import scenario_toml

if TYPE_CHECKING:  # pragma: no cover - for the hints only
    import pandas
    import xarray

__all__ = ["Frame", "Result", "collect", "output_times", "short_number"]

METRICS = ("length", "alignment", "curvature", "torsion")

# Values below this in magnitude print as 0: the quantities are nondimensional and O(1),
# so anything this small is round-off (an in-plane tip's z = 1e-15, say).
_TINY = 1e-9


def short_number(v: float, digits: int = 4) -> str:
    """``v`` to ``digits`` significant digits, round-off (``|v| < 1e-9``) as ``0``."""
    v = float(v)
    if not np.isfinite(v):
        return str(v)
    if abs(v) < _TINY:
        return "0"
    return f"{v:.{digits}g}"


def _point(p, digits: int = 2) -> str:
    return "(" + ", ".join(short_number(x, digits) for x in p) + ")"


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("tropism")
    except PackageNotFoundError:  # pragma: no cover - a source tree, not installed
        return "0+unknown"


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

    def __repr__(self) -> str:
        return (f"Frame(t={short_number(self.t)}, {self.shape.S.size} nodes, "
                f"tip {_point(self.shape.r[-1])})")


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
        With loads: per accepted step and at the end, the columns of
        :data:`~coupling.EQUILIBRIUM_LOG` (``t, residual, iterations, contact_S,
        contact_force``, ...; ``nan`` without contact), each ``(steps + 1,)``; ``None``
        without loads. A run folder's ``equilibrium.csv`` holds the same log.
    events
        Contact events: ``{"t", "type", "S", "psi", "point", "obstacle"}`` dicts.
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

    # -- a short description ------------------------------------------------------------

    @property
    def _mode(self) -> str:
        tr = self.scenario.transport
        if tr.model != "fem":
            return "closed-form"
        return f"fem (D = {short_number(tr.D, 3)})"

    def __repr__(self) -> str:
        m = len(self.t)
        if m == 0:
            return f"Result({self.scenario.name!r}, no output times)"
        span = f"[{short_number(self.t[0])}, {short_number(self.t[-1])}]"
        end = self.scenario.time.end
        stopped = "" if self.t[-1] >= end - 1e-9 * max(1.0, end) else \
            f" (stopped; time.end = {short_number(end)})"
        return (f"Result({self.scenario.name!r}, {m} times in {span}{stopped}, "
                f"{self.S.size} nodes, {self._mode}; tip at t={short_number(self.t[-1])}: "
                f"{_point(self.tip[-1])})")

    def _repr_html_(self) -> str:
        sc = self.scenario
        rows = [("scenario", sc.name), ("description", sc.description),
                ("transport", self._mode),
                ("stimuli", ", ".join(st.type for st in sc.stimulus) or "none"),
                ("output times", f"{len(self.t)} in [{short_number(self.t[0])}, "
                                 f"{short_number(self.t[-1])}]" if len(self.t) else "none"),
                ("nodes", f"{self.S.size}, S in [0, {short_number(self.S[-1])}]")]
        if len(self.t):
            rows.append((f"tip at t = {short_number(self.t[-1])}", _point(self.tip[-1], 4)))
            rows += [(k, short_number(v[-1])) for k, v in self.metrics.items()]
        if self.outdir is not None:
            rows.append(("run folder", str(self.outdir)))
        body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                       f"<td style='text-align:left'>{html.escape(str(v))}</td></tr>"
                       for k, v in rows if v != "")
        return f"<table><caption>tropism Result</caption>{body}</table>"

    # -- export -------------------------------------------------------------------------

    def to_xarray(self) -> xarray.Dataset:
        """The run as an ``xarray.Dataset`` (needs the ``export`` extra).

        Returns
        -------
        xarray.Dataset
            Dimensions ``t`` (output times, ``m``), ``S`` (nodes, ``n``) and ``xyz`` (3).
            Variables ``r, d1, d2, d3`` ``(t, S, xyz)`` in global coordinates; ``u, uhat``
            ``(t, S, xyz)`` with the components in the local frame ``(d1, d2, d3)``
            along ``xyz``; ``s, gamma, kappa, tau`` ``(t, S)``; the SI Sec. 5 metrics
            ``length, alignment, curvature, torsion`` ``(t,)``. With loads also the
            equilibrium log on a dimension ``step``: ``equilibrium_t`` and the other
            columns of :data:`~coupling.EQUILIBRIUM_LOG` (``residual, iterations,
            contact_S, contact_force``, ...). Attributes: ``scenario`` (the
            resolved scenario's TOML text: loading it gives the same scenario), ``name``,
            ``description``, ``transport``, ``version`` (of tropism) and ``events``
            (JSON). Every quantity is nondimensional (lengths in units of the initial
            length's scale, see the scenario).
        """
        import xarray as xr

        tS, tSx = ("t", "S"), ("t", "S", "xyz")
        local = "components in the local frame (d1, d2, d3) along xyz"

        def var(dims, values, long_name, **attrs):
            return xr.Variable(dims, np.asarray(values), {"long_name": long_name, **attrs})

        data = {
            "r": var(tSx, self.r, "centreline position"),
            "d1": var(tSx, self.R[..., 0], "director d1"),
            "d2": var(tSx, self.R[..., 1], "director d2"),
            "d3": var(tSx, self.R[..., 2], "director d3 (tangent)"),
            "u": var(tSx, self.u, "curvature (Darboux vector)", note=local),
            "uhat": var(tSx, self.uhat, "intrinsic curvature", note=local),
            "s": var(tS, self.s, "current arc length"),
            "gamma": var(tS, self.gamma, "growth stretch ds/dS"),
            "kappa": var(tS, self.kappa, "Frenet curvature (SI Eq. 6)"),
            "tau": var(tS, self.tau, "Frenet torsion (SI Eq. 7)"),
        }
        for k in METRICS:
            data[k] = var(("t",), self.metrics[k], f"{k} (SI Sec. 5)")
        if self.equilibrium is not None:
            for k, v in self.equilibrium.items():
                name = "equilibrium_t" if k == "t" else k
                data[name] = var(("step",), v, f"equilibrium log: {k}")
        coords = {
            "t": ("t", np.asarray(self.t), {"long_name": "time"}),
            "S": ("S", np.asarray(self.S), {"long_name": "material arc length"}),
            "xyz": ("xyz", np.array(["x", "y", "z"]), {"long_name": "component"}),
        }
        sc = self.scenario
        attrs = {
            "title": f"tropism run {sc.name}",
            "name": sc.name,
            "description": sc.description,
            "transport": self._mode,
            "version": _version(),
            "scenario": scenario_toml(sc),
            "events": json.dumps(self.events),
            "units": "nondimensional (SI conventions)",
        }
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def to_dataframe(self) -> pandas.DataFrame:
        """A tidy table, one row per output time (needs the ``export`` extra).

        Returns
        -------
        pandas.DataFrame
            ``m`` rows, columns ``t``, the tip ``x, y, z``, its tangent ``d3x, d3y,
            d3z`` and the SI Sec. 5 metrics ``length, alignment, curvature, torsion``
            (the columns of ``tip.csv`` and ``metrics.csv``); ``attrs["name"]`` the
            scenario's name.
        """
        import pandas as pd

        d3 = self.R[:, -1, :, 2]
        cols = {"t": self.t, "x": self.tip[:, 0], "y": self.tip[:, 1], "z": self.tip[:, 2],
                "d3x": d3[:, 0], "d3y": d3[:, 1], "d3z": d3[:, 2]}
        cols.update({k: self.metrics[k] for k in METRICS})
        df = pd.DataFrame(cols)
        df.attrs["name"] = self.scenario.name
        return df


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


def output_times(end: float, every: float) -> np.ndarray:
    """``0, every, 2 every, ...`` up to ``end``, with ``end`` itself always included."""
    k = int(math.floor(end / every * (1 + 1e-12)))
    t = every * np.arange(k + 1)
    # the last multiple of ``every`` is ``end`` when within 1e-9 of the spacing (round-off
    # of ``k every``); the spacing is ``end`` itself when ``every > end``, so that the
    # start is never taken for the end (time.end = 10, output_every = 1e10 ran nothing)
    if end - t[-1] > 1e-9 * min(every, end):
        t = np.append(t, end)
    else:
        t[-1] = end
    return t


def notify(observers, name: str, *args) -> None:
    """Call ``name(*args)`` on every observer that has it (the time loop's and the
    compiled path's; see :class:`coupling.Observer`)."""
    for ob in observers:
        f = getattr(ob, name, None)
        if f is not None:
            f(*args)
