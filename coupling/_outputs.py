"""Run outputs of the contract: ``scenario.toml``, ``tip.csv``, ``metrics.csv``, ``rod.pvd``.

Rows are flushed and VTK files written atomically as the run goes, so that a run that is
killed keeps every output time it finished.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from rod import Metrics, RodShape

from ._scenario import Scenario, scenario_to_toml
from ._vtk import atomic_write_text, write_pvd, write_vtp_polyline

__all__ = ["RunWriter", "Progress", "load_run", "stem_grid", "write_tissue"]


class RunWriter:
    """Writes one run folder incrementally."""

    def __init__(self, outdir: str | Path, scenario: Scenario):
        self.outdir = Path(outdir)
        self.outdir.mkdir(parents=True, exist_ok=True)
        self.vtk = scenario.output.vtk
        atomic_write_text(self.outdir / "scenario.toml", scenario_to_toml(scenario))
        self._tip = open(self.outdir / "tip.csv", "w", buffering=1)
        self._tip.write("t,x,y,z,d3x,d3y,d3z\n")
        self._met = open(self.outdir / "metrics.csv", "w", buffering=1)
        self._met.write("t,length,alignment,curvature,torsion\n")
        self._pvd: list[tuple[float, str]] = []
        self._mech = None
        self._n_events = 0
        self._tissue_pvd: list[tuple[float, str]] = []
        self.tissue = scenario.output.tissue and scenario.transport.model == "fem"
        self.stations = scenario.output.tissue_stations
        self._tissue_calls = 0
        # at most output.tissue_frames 3D frames over the run (they are large)
        from ._simulate import output_times

        n_out = len(output_times(scenario.time.end, scenario.time.output_interval))
        self.tissue_every = max(1, math.ceil(n_out / scenario.output.tissue_frames))
        self.radius = scenario.rod.radius
        if self.vtk:
            (self.outdir / "rod").mkdir(exist_ok=True)

    def write(self, t: float, shape: RodShape, u: np.ndarray, uhat: np.ndarray,
              gamma: np.ndarray, kappa: np.ndarray, tau: np.ndarray, m: Metrics) -> None:
        r, d3 = shape.r[-1], shape.R[-1][:, 2]
        self._tip.write(",".join(f"{v:.12g}" for v in (t, *r, *d3)) + "\n")
        self._met.write(",".join(f"{v:.12g}" for v in
                                 (t, m.length, m.alignment, m.curvature, m.torsion)) + "\n")
        if self.vtk:
            k = len(self._pvd)
            name = f"rod/rod_{k:05d}.vtp"
            write_vtp_polyline(
                self.outdir / name,
                shape.r,
                {
                    "S": shape.S,
                    "s": shape.s,
                    "u": u,
                    "uhat": uhat,
                    "gamma": gamma,
                    "kappa": kappa,
                    "tau": tau,
                    "d1": shape.R[:, :, 0],
                    "d2": shape.R[:, :, 1],
                    "d3": shape.R[:, :, 2],
                    "radius": np.full(shape.S.size, self.radius),
                },
                field_data={"TimeValue": t},
            )
            self._pvd.append((t, name))
            write_pvd(self.outdir / "rod.pvd", self._pvd)

    def tissue_due(self) -> bool:
        """Whether this output time gets a tissue frame (every ``tissue_every``-th)."""
        if not self.tissue:
            return False
        self._tissue_calls += 1
        return (self._tissue_calls - 1) % self.tissue_every == 0

    def stations_of(self, shape: RodShape) -> np.ndarray:
        n = shape.S.size
        return np.unique(np.linspace(0, n - 1, min(n, self.stations)).round().astype(int))

    def write_tissue(self, t: float, section, shape: RodShape, stations: np.ndarray,
                     fields: dict) -> None:
        """``tissue.pvd`` and ``tissue/tissue_NNNNN.vtu``: the 3D stem in its current shape
        with ``fields`` ``(len(stations), n_dofs)`` on the sections of ``stations``."""
        (self.outdir / "tissue").mkdir(exist_ok=True)
        name = f"tissue/tissue_{len(self._tissue_pvd):05d}.vtu"
        write_tissue(self.outdir / name, np.stack([section.x1, section.x2], 1),
                     section.mesh.t.T, shape, stations, fields)
        self._tissue_pvd.append((t, name))
        write_pvd(self.outdir / "tissue.pvd", self._tissue_pvd)

    def write_mechanics(self, t: float, st) -> None:
        """``mechanics.csv``: equilibrium residual, Newton iterations and the contact."""
        if self._mech is None:
            self._mech = open(self.outdir / "mechanics.csv", "w", buffering=1)
            self._mech.write("t,residual,iterations,contact_S,contact_force\n")
        c = st.contact
        row = (t, st.residual, st.iterations, c.S if c else float("nan"),
               c.force if c else float("nan"))
        self._mech.write(",".join(f"{v:.12g}" for v in row) + "\n")

    def write_events(self, events: list) -> None:
        """``events.json``: contact events so far (rewritten when one is added)."""
        if len(events) != self._n_events:
            import json

            atomic_write_text(self.outdir / "events.json", json.dumps(events, indent=1))
            self._n_events = len(events)

    def close(self) -> None:
        self._tip.close()
        self._met.close()
        if self._mech is not None:
            self._mech.close()


def stem_grid(section_points: np.ndarray, triangles: np.ndarray, shape: RodShape,
              stations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 3D stem in its current shape as prisms between cross-sections.

    Parameters
    ----------
    section_points
        Section node coordinates ``(n_sec, 2)`` in the principal axes ``(x1, x2)``.
    triangles
        Section triangles ``(m, 3)``.
    shape
        The rod; the section at node ``j`` sits at ``r_j + x1 d1_j + x2 d2_j``.
    stations
        Indices of the rod nodes that carry a section, increasing, ``(k,)``.

    Returns
    -------
    points, wedges
        ``(k n_sec, 3)`` and ``(( k - 1) m, 6)`` (VTK wedge order: a triangle, then the same
        triangle on the next section).
    """
    x = np.asarray(section_points, float)
    r = shape.r[stations]
    R = shape.R[stations]
    pts = (r[:, None, :] + x[None, :, 0, None] * R[:, None, :, 0]
           + x[None, :, 1, None] * R[:, None, :, 1]).reshape(-1, 3)
    n_sec = x.shape[0]
    k = len(stations)
    # positive VTK wedge volumes need each base triangle counter-clockwise about the
    # direction towards its top face (d3 = d1 x d2): orient every triangle so
    tri = np.array(triangles, np.int64)
    e1 = x[tri[:, 1]] - x[tri[:, 0]]
    e2 = x[tri[:, 2]] - x[tri[:, 0]]
    ccw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0
    tri[~ccw] = tri[~ccw][:, ::-1]
    base = (np.arange(k - 1) * n_sec)[:, None, None]
    wedges = np.concatenate([tri[None] + base, tri[None] + base + n_sec], axis=2)
    return pts, wedges.reshape(-1, 6)


def write_tissue(path, section_points, triangles, shape: RodShape, stations,
                 fields: dict[str, np.ndarray]) -> None:
    """``tissue_NNNNN.vtu``: the 3D stem with point data ``fields[name]``, given on the
    sections of the station nodes, ``(len(stations), n_sec)``."""
    from ._vtk import write_vtu

    pts, wedges = stem_grid(section_points, triangles, shape, stations)
    data = {name: np.asarray(v).reshape(-1) for name, v in fields.items()}
    write_vtu(path, pts, wedges, "wedge", data, compact=True)


class Progress:
    """A one-line progress bar on a terminal; silent when not a terminal or the run is
    shorter than ``after`` seconds."""

    def __init__(self, total: float, enabled: bool | None = None, after: float = 2.0,
                 label: str = ""):
        self.total = total
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.after = after
        self.label = label
        self.t0 = time.perf_counter()
        self._last = 0.0
        self._shown = False

    def update(self, t: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        el = now - self.t0
        if el < self.after or now - self._last < 0.2:
            return
        self._last = now
        frac = min(max(t / self.total, 0.0), 1.0)
        eta = el * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t = {t:.4g}/"
                         f"{self.total:.4g}  {el:.0f}s elapsed, ~{eta:.0f}s left ")
        sys.stderr.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def load_run(outdir: str | Path):
    """Read a run folder back into a :class:`~coupling.Result` (from ``scenario.toml``,
    ``metrics.csv`` and the ``rod.pvd`` series; needs ``output.vtk = true``)."""
    from ._errors import ScenarioError
    from ._scenario import load_scenario
    from ._simulate import Result
    from ._vtk import read_pvd, read_vtk_arrays

    outdir = Path(outdir)
    if not (outdir / "scenario.toml").is_file():
        raise ScenarioError("", f"{str(outdir)!r} is not a run folder (no scenario.toml)")
    if not (outdir / "rod.pvd").is_file():
        raise ScenarioError("", f"{str(outdir)!r} has no rod.pvd (run with output.vtk = true)")
    sc = load_scenario(outdir / "scenario.toml")
    entries = read_pvd(outdir / "rod.pvd")
    frames = [read_vtk_arrays(outdir / f) for _, f in entries]
    t = np.array([e[0] for e in entries])
    data = {k: np.array([d[k] for _, d in frames]) for k in frames[0][1]}
    R = np.stack([data["d1"], data["d2"], data["d3"]], axis=-1)
    met = np.genfromtxt(outdir / "metrics.csv", delimiter=",", names=True, ndmin=1)
    m = len(t)
    return Result(
        scenario=sc, t=t, S=data["S"][0], s=data["s"], r=np.array([p for p, _ in frames]),
        R=R, u=data["u"], uhat=data["uhat"], gamma=data["gamma"], kappa=data["kappa"],
        tau=data["tau"],
        metrics={k: np.asarray(met[k])[:m] for k in ("length", "alignment", "curvature",
                                                      "torsion")},
        outdir=outdir,
    )
