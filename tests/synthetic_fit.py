"""Synthetic data for the fit tests: a horizontal shoot under gravitropism and autotropism
(cheap: few nodes, coarse steps), its tip angle with Gaussian noise, and fit files.

The shoot lies along x with ``d1 = +z`` and gravity ``-z``; ``C > 0`` turns its tip up,
so the angle from ``zero = x`` towards ``towards = +z`` rises from 0 towards ~90 deg,
approached with an overshoot set by ``xi`` (growth.autotropism).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import tomli_w

from tropism import load_scenario, simulate
from tropism._fit._observables import tip_angle

ZERO, TOWARDS = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]

SHOOT = {
    "name": "synthetic-shoot",
    "rod": {"length": 1.0, "radius": 0.02, "nodes": 21,
            "base": {"position": [0.0, 0.0, 0.0], "d3": [1.0, 0.0, 0.0],
                     "d1": [0.0, 0.0, 1.0]}},
    "time": {"end": 4.0, "dt": 0.2, "output_every": 0.2},
    "growth": {"autotropism": 0.5},
    "mechanics": {"gravity": [0.0, 0.0, -1.0]},
    "stimulus": [{"type": "gravitropism", "C": 1.0}],
}


def shoot(**changes) -> dict:
    """A copy of :data:`SHOOT` with dotted-key changes (``{"rod.nodes": 11}``)."""
    from tropism import apply_overrides

    return apply_overrides(copy.deepcopy(SHOOT), changes)


def run_angle(table: dict, truth: dict) -> tuple[np.ndarray, np.ndarray]:
    """Output times and tip angle (deg) of ``table`` with ``truth`` set."""
    res = simulate(load_scenario(table, truth), progress=False)
    return res.t, tip_angle(res, ZERO, TOWARDS)


def write_csv(path: Path, columns: dict) -> Path:
    """A CSV with a header from equal-length columns (strings written as they are)."""
    names = list(columns)
    n = len(next(iter(columns.values())))
    lines = [",".join(names)]
    for i in range(n):
        lines.append(",".join(v[i] if isinstance(v[i], str) else repr(float(v[i]))
                              for v in (columns[k] for k in names)))
    path.write_text("\n".join(lines) + "\n")
    return path


def angle_data(rng, table: dict, truth: dict, noise: float, replicates: int = 1):
    """``(t, y)``: the model's tip angle at every output time with N(0, noise^2) added,
    each time ``replicates`` times."""
    t, a = run_angle(table, truth)
    t = np.repeat(t, replicates)
    return t, np.repeat(a, replicates) + rng.normal(0.0, noise, t.size)


def write_fit(folder: Path, table: dict, params: list[dict], data: str = "data.csv",
              observable: dict | None = None, options: dict | None = None,
              extra: dict | None = None) -> Path:
    """``scenario.toml`` and ``fit.toml`` in ``folder`` (the data file is the caller's)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scenario.toml").write_text(tomli_w.dumps(table))
    obs = {"kind": "tip_angle", "zero": ZERO, "towards": TOWARDS}
    if (observable or {}).get("kind", "tip_angle") != "tip_angle":
        obs = {}
    fit = {"scenario": "scenario.toml", "data": data,
           "observable": {**obs, **(observable or {})},
           "param": params, "options": {"starts": 1, **(options or {})}, **(extra or {})}
    path = folder / "fit.toml"
    path.write_text(tomli_w.dumps(fit))
    return path
