"""What diffusion changes: gravitropism, phototropism, nutation and thigmotropism in FEM
mode over the Peclet numbers that matter, against the zero-diffusion closed form.

Sweeps (run with ``tropism``'s Dask sweep, 2 local workers by default) of the diffusivity:

- gravitropism (a horizontal stem turning up): the section Peclet number ``k a / D``, at
  the default transport length ``k/(Q a) = 1/40`` and at the SI's physical point
  ``k/(Q a) = 10`` (k ~ V ~ 3e-4 cm/s, Q ~ 3e-4 /s, a ~ 0.1 cm: SI Sec. 4A);
- phototropism (Fig. 5), nutation (Fig. 8A), thigmotropism (Fig. 8D): the ratio of the
  transit time over a bending length to the section's diffusion time, ``a^2 U / (D l)``
  (``l = U/Q``), and for phototropism also the axial Peclet number ``U l / D``.

For each point: the curvature response relative to D = 0 (mean curvature at a fixed
time; for nutation the radius of the tip pattern), the largest tip-trajectory
difference, and the time to reorient (first passage of the tip through 45 degrees from
the horizontal for gravitropism; for phototropism the time from which the tip stays
within 5 degrees of the light).
Writes ``diffusion_study.md`` and ``diffusion_study.png`` (the response ratios against
the Peclet numbers, the SI's physical estimate marked) into ``--outdir``.

Checks: the FEM at the smallest diffusivity reproduces the closed form (the D -> 0 limit)
and the response falls monotonically with D; the rest are findings.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np
from _common import Check, parser, report

A = 0.02  # stem radius of the presets (L = 1)
SI_GRAV = {"k/(Qa)": 10.0, "ka/D": 30.0}  # SI Sec. 4A: V a / D with k ~ V, Q ~ V / l
SI_AXIAL = {"a2U/(Dl)": 3.0, "Ul/D": 300.0}  # a = 0.1, l = 1 cm, U = 3e-4, D = 1e-6

GRAV_BASE = """
name = "grav-horizontal"
[rod]
nodes = 61
base = {{ d3 = [1.0, 0.0, 0.0], d1 = [0.0, 1.0, 0.0] }}
[time]
end = {end}
dt = 0.02
output_every = 0.05
[mechanics]
gravity = [0.0, -1.0, 0.0]
[[stimulus]]
type = "gravitropism"
C = 1.0
"""


def _sweep(study_dir: Path, name: str, scenario: str, common: dict, points: list[dict],
           workers: int, scheduler: str | None):
    from tropism.sweep import Sweep, run_sweep

    sw = Sweep(scenario=scenario, output=study_dir / name, common=common,
               points=tuple(points))
    table = run_sweep(sw, scheduler=scheduler, workers=workers, progress=False)
    rows: dict[str, list[dict]] = {}
    with open(table) as fh:
        for r in csv.DictReader(fh):
            rows.setdefault(r["point"], []).append(r)
    return [rows.get(f"p{i:04d}", []) for i in range(len(points))]


def _arrays(rows):
    if not rows or rows[0]["status"] != "done":
        err = rows[0]["error"] if rows else "missing"
        raise RuntimeError(err)
    f = {k: np.array([float(r[k]) for r in rows]) for k in
         ("t", "x", "y", "z", "d3x", "d3y", "d3z", "curvature")}
    f["tip"] = np.stack([f["x"], f["y"], f["z"]], 1)
    f["d3"] = np.stack([f["d3x"], f["d3y"], f["d3z"]], 1)
    return f


def _first_time(t, ok):
    i = np.nonzero(ok)[0]
    return float(t[i[0]]) if i.size else math.nan


def _reorient_grav(f):
    return _first_time(f["t"], f["d3"][:, 1] >= math.sin(math.radians(45)))


def _settled(t, ok):
    """First output time after which ``ok`` holds to the end (nan if it never settles)."""
    bad = np.nonzero(~ok)[0]
    if bad.size == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < t.size else math.nan


def _reorient_light(f, light=(1.0, 1.0, 0.0)):
    """Settling time: from then on the tip points within 5 degrees of the light."""
    e = np.asarray(light) - f["tip"]
    e /= np.linalg.norm(e, axis=1)[:, None]
    return _settled(f["t"], np.einsum("ij,ij->i", e, f["d3"]) >= math.cos(math.radians(5)))


def _response(f, ref, t_probe):
    i = int(np.argmin(np.abs(f["t"] - t_probe)))
    return float(f["curvature"][i] / ref["curvature"][i])


def run_study(outdir: Path, quick: bool, workers: int = 2, scheduler: str | None = None):
    study = outdir / "sweeps"
    study.mkdir(parents=True, exist_ok=True)
    results = {}
    # -- gravitropism --------------------------------------------------------------------
    end = 1.5 if quick else 3.0
    (study / "grav.toml").write_text(GRAV_BASE.format(end=end))
    pes = [math.inf, 100.0, 10.0, 1.0] if quick else [math.inf, 1000.0, 100.0, 30.0, 10.0,
                                                       3.0, 1.0]
    grav = {}
    for label, kq in (("default k/(Qa) = 1/40", 1 / 40), ("SI point k/(Qa) = 10", 10.0)):
        Q = 1.0 / (kq * A)
        pts = [{"transport.model": "closed-form"}]
        pts += [{"transport.model": "fem", "transport.D": 0.0 if math.isinf(pe) else A / pe,
                 "stimulus.0.Q": Q} for pe in pes]
        rows = _sweep(study, f"grav-{kq:g}", str(study / "grav.toml"), {"output.vtk": False},
                      pts, workers, scheduler)
        ref = _arrays(rows[0])
        grav[label] = []
        for pe, r in zip(pes, rows[1:], strict=True):
            f = _arrays(r)
            grav[label].append({"Pe": pe, "response": _response(f, ref, 0.2),
                                "tip": float(np.abs(f["tip"] - ref["tip"]).max()),
                                "reorient": _reorient_grav(f),
                                "reorient_cf": _reorient_grav(ref)})
    results["gravitropism"] = grav
    # -- axial stimuli -------------------------------------------------------------------
    ratios = [math.inf, 30.0, 3.0, 0.3] if quick else [math.inf, 300.0, 100.0, 30.0, 10.0,
                                                        3.0, 1.0, 0.3]
    cases = [("phototropism", "fig5-Q1-C2.5", 1.0, 1.0, 4.0 if quick else 10.0, 1.0),
             ("nutation", "fig8a-nutation", 5.0, 5.0, math.pi if quick else 2 * math.pi, 1.0),
             ("thigmotropism", "fig8d-s7-thigmotropism", 1.0, 3.0, 1.0, 0.5)]
    for stim, preset, U, Q, t_end, t_probe in cases:
        l = U / Q
        pts = [{"transport.model": "closed-form"}]
        pts += [{"transport.model": "fem", "transport.D_section":
                 0.0 if math.isinf(r) else A * A * U / (l * r), "transport.D_axial": 0.0}
                for r in ratios]
        if stim == "phototropism":
            pts += [{"transport.model": "fem", "transport.D_section": 0.0,
                     "transport.D_axial": U * l / pe} for pe in (1e4, 300.0, 30.0)]
        rows = _sweep(study, stim, preset, {"time.end": t_end, "output.vtk": False}, pts,
                      workers, scheduler)
        ref = _arrays(rows[0])
        out = []
        for p, r in zip(pts[1:], rows[1:], strict=True):
            f = _arrays(r)
            if "transport.D_axial" in p and p["transport.D_axial"] > 0:
                kind, val = "Ul/D", U * l / p["transport.D_axial"]
            else:
                d = p["transport.D_section"]
                kind, val = "a2U/(Dl)", math.inf if d == 0 else A * A * U / (l * d)
            row = {"kind": kind, "value": val, "response": _response(f, ref, t_probe),
                   "tip": float(np.abs(f["tip"] - ref["tip"]).max())}
            if stim == "nutation":
                # the response is the tip pattern's radius (the initial curvature, which
                # centres it, would dominate the mean curvature)
                q = f["tip"][:, :2] - f["tip"][:, :2].mean(0)
                qr = ref["tip"][:, :2] - ref["tip"][:, :2].mean(0)
                row["response"] = float(np.linalg.norm(q, axis=1).max()
                                        / np.linalg.norm(qr, axis=1).max())
            if stim == "phototropism":
                row["reorient"] = _reorient_light(f)
                row["reorient_cf"] = _reorient_light(ref)
            out.append(row)
        results[stim] = out
    return results


def _fmt(x):
    return "inf" if math.isinf(x) else ("n/a" if math.isnan(x) else f"{x:.3g}")


def tables(results) -> list[str]:
    lines = ["## Gravitropism: a horizontal stem turning up (C = 1, L = 1, a = 0.02)", "",
             "| transport length | k a / D | response (mean curvature at t = 0.2, fem/closed) "
             "| max tip difference / L | time to 45 deg (closed form) |",
             "|---|---|---|---|---|"]
    for label, rows in results["gravitropism"].items():
        for r in rows:
            lines.append(f"| {label} | {_fmt(r['Pe'])} | {r['response']:.3f} | {r['tip']:.2e} | "
                         f"{_fmt(r['reorient'])} ({_fmt(r['reorient_cf'])}) |")
    for stim in ("phototropism", "nutation", "thigmotropism"):
        what = {"phototropism": "mean curvature at t = 1", "nutation": "tip-pattern radius",
                "thigmotropism": "mean curvature at t = 0.5"}[stim]
        lines += ["", f"## {stim.capitalize()}", "",
                  f"| Peclet | value | response ({what}, fem/closed) | max tip difference / L "
                  "| time to reorient |",
                  "|---|---|---|---|---|"]
        for r in results[stim]:
            extra = ""
            if "reorient" in r:
                extra = f"within 5 deg of the light from t = {_fmt(r['reorient'])} " \
                        f"(closed {_fmt(r['reorient_cf'])})"
            lines.append(f"| {r['kind']} | {_fmt(r['value'])} | {r['response']:.3f} | "
                         f"{r['tip']:.2e} | {extra} |")
    return lines


def _panel(ax, series, x_inf, si, xlabel, title):
    """Response against a Peclet number, one line per series; ``inf`` drawn at ``x_inf``."""
    for label, xs, ys in series:
        ax.semilogx([x if math.isfinite(x) else x_inf for x in xs], ys, "o-", label=label)
    name, value = si
    ax.axvline(value, color="k", ls=":", label=f"SI estimate {name} = {value:g}")
    ax.set_xlabel(f"{xlabel}  ({x_inf:g} = D = 0)")
    ax.set_ylabel("curvature response, fem / closed form")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


def figure(results, path: Path):
    from tropism.plot import _mpl

    plt = _mpl()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    grav = [(label, [r["Pe"] for r in rows], [r["response"] for r in rows])
            for label, rows in results["gravitropism"].items()]
    _panel(a1, grav, 1e5, ("k a/D", SI_GRAV["ka/D"]), "k a / D", "gravitropism (section drift)")
    axial = []
    for stim in ("phototropism", "nutation", "thigmotropism"):
        rows = [r for r in results[stim] if r["kind"] == "a2U/(Dl)"]
        axial.append((stim, [r["value"] for r in rows], [r["response"] for r in rows]))
    _panel(a2, axial, 1e4, ("a^2U/(Dl)", SI_AXIAL["a2U/(Dl)"]), "a^2 U / (D l)",
           "transport along the stem (section diffusion)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = parser(__doc__)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", default=None)
    args = p.parse_args(argv)
    outdir = args.outdir or Path("out/diffusion_study")
    t0 = time.perf_counter()
    results = run_study(outdir, args.quick, args.workers, args.scheduler)
    elapsed = time.perf_counter() - t0
    lines = tables(results)
    lines += ["", f"_{elapsed:.0f} s with {args.workers} local Dask workers_"]
    print("\n".join(lines))
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "diffusion_study.md").write_text("\n".join(lines) + "\n")
    figure(results, outdir / "diffusion_study.png")
    checks = []
    g = results["gravitropism"]["default k/(Qa) = 1/40"]
    checks.append(Check("gravitropism D = 0: fem vs closed, max |tip| / L", g[0]["tip"], 1e-6))
    for label, rows in results["gravitropism"].items():
        resp = [r["response"] for r in rows]
        checks.append(Check(f"gravitropism ({label}): response falls with D",
                            max(0.0, float(np.max(np.diff(resp)))), 1e-6))
    for stim in ("phototropism", "nutation", "thigmotropism"):
        rows = [r for r in results[stim] if r["kind"] == "a2U/(Dl)"]
        checks.append(Check(f"{stim} D = 0: fem vs closed, max |tip| / L", rows[0]["tip"],
                            1e-3))
        resp = [r["response"] for r in rows]
        checks.append(Check(f"{stim}: response falls with section diffusion",
                            max(0.0, float(np.max(np.diff(resp)))), 1e-3))
    for stim in ("phototropism", "nutation", "thigmotropism"):
        at_si = min((r for r in results[stim] if r["kind"] == "a2U/(Dl)"),
                    key=lambda r: abs(math.log(r["value"] / SI_AXIAL["a2U/(Dl)"]))
                    if math.isfinite(r["value"]) else math.inf)
        checks.append(Check(f"FINDING {stim} at a^2U/(Dl) = {_fmt(at_si['value'])}: "
                            "response fem/closed", at_si["response"], math.inf))
    at = min(results["gravitropism"]["SI point k/(Qa) = 10"],
             key=lambda r: abs(math.log(r["Pe"] / SI_GRAV["ka/D"])) if math.isfinite(r["Pe"])
             else math.inf)
    checks.append(Check(f"FINDING gravitropism at the SI point (ka/D = {_fmt(at['Pe'])}): "
                        "response fem/closed", at["response"], math.inf))
    return report("Diffusion study", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
