"""What a fit hands back: :class:`FitResult`, its summary, ``fit.json``, ``fitted.toml``,
``residuals.csv``, ``series.csv`` and the figures."""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coupling import Scenario

from .._scenario_io import scenario_to_toml
from .._vtk import atomic_write_text
from ._spec import FitSpec
from ._stats import FitStats, _num

__all__ = ["FIT_FILES", "FitResult", "SeriesFit", "prepare_fit_folder", "safe_label",
           "series_files"]

# what a fit writes into its folder (removed before a fit that overwrites it), and the
# folder of its series' fitted scenarios (fitted/*.toml)
FIT_FILES = ("fit.json", "fitted.toml", "residuals.csv", "series.csv", "summary.txt",
             "fit.png", "params.png")
FITTED = "fitted"


def prepare_fit_folder(out: str | Path, overwrite: bool = False, clear: bool = True) -> Path:
    """Make ``out`` ready for a fit's outputs, as :func:`tropism._run_folder.
    prepare_run_folder` does for a run: refuse a folder holding a previous fit (its
    ``fit.json``) unless ``overwrite``; then, with ``clear``, remove that fit's outputs
    (:data:`FIT_FILES`, ``fitted/*.toml``), so that none of them is left beside the new
    fit's (a fit of one series after one of several left its series.csv, params.png and
    fitted/). ``clear = False`` only checks: before a fit starts, whose outputs are
    written when it ends (an interrupted fit leaves the previous one whole).

    Raises
    ------
    FitError
        Naming the folder: not a folder, or a previous fit's without ``overwrite``.
    """
    from .._options import check_not_empty
    from ._params import FitError

    if not isinstance(overwrite, bool | np.bool_):  # (a string such as "no" is true)
        raise FitError("overwrite", f"must be True or False, got {overwrite!r}")
    overwrite = bool(overwrite)
    if not isinstance(out, str | os.PathLike):
        raise FitError("outdir", f"must be a folder name, got {out!r}")
    check_not_empty(out, "outdir", "name the fit folder (or None for the fit file's)",
                    FitError)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FitError(str(out), "exists and is not a folder")
    previous = (out / "fit.json").exists()
    if previous and not overwrite:
        raise FitError(str(out), "holds a previous fit (fit.json): rerun with --overwrite "
                                 "(fit(..., overwrite=True)) to replace it, or choose "
                                 "another folder")
    if previous and clear:
        for name in FIT_FILES:
            (out / name).unlink(missing_ok=True)
        if (out / FITTED).is_dir():
            for f in (out / FITTED).glob("*.toml"):
                f.unlink(missing_ok=True)
            with contextlib.suppress(OSError):  # (unless it holds other files)
                (out / FITTED).rmdir()
    return out


@dataclass
class SeriesFit:
    """The fit of one series.

    ``t`` ``(n,)`` is each datum's time in data units and ``component`` its label
    (``"x"``, ``"y"``, ``"z"`` for tips, ``"distance"`` for shapes, ``""`` for angles),
    in the order of ``stats.data``. ``curve`` holds the model at every output time at
    the optimum (``t`` in data units, ``y``) and, when computed, its pointwise 95%
    ``band`` (delta method). ``error`` is set, and ``stats`` is ``None``, when the
    series could not be fitted (every start failed).
    """

    label: str
    stats: FitStats | None
    scenario: Scenario | None
    t: np.ndarray
    component: np.ndarray
    points: np.ndarray | None = None  # (n, 3) shape: the digitised points
    curve: dict = field(default_factory=dict)
    time_grid: str = ""  # how the output times meet the data's
    error: str = ""
    seconds: float = 0.0


def safe_label(label: str) -> str:
    """A file name for a series label (characters other than ASCII letters, digits,
    ``.``, ``-``, ``_`` replaced by ``_``, a leading ``.`` too: no hidden file, no
    ``..``); not unique: :func:`series_files` makes the names of a fit's series
    distinct."""
    name = re.sub(r"[^A-Za-z0-9._-]", "_", label) or "series"
    return "_" + name[1:] if name.startswith(".") else name


def _digest(label: str, digits: int) -> str:
    return hashlib.sha256(label.encode("utf-8", "surrogatepass")).hexdigest()[:digits]


def series_files(labels) -> dict[str, str]:
    """A distinct file name (no ``.toml``) for each series label, deterministic for a
    given set of labels: :func:`safe_label`'s name (the label itself when it is a plain
    file name: ASCII letters, digits, ``.``, ``-``, ``_``) unless it clashes, ignoring
    case (as on a case-insensitive file system), with another label's; then the name
    plus ``-`` and the first 8 hex digits of the SHA-256 of the label (UTF-8), except
    for a plain label clashing only with cleaned ones, which keeps its own name:
    ``"a,b"`` and ``a_b`` -> ``a_b-1eb7c54d``, ``a_b``; ``é`` and ``ü`` -> ``_-4a99557e``,
    ``_-607474ca``. Should two names still clash (a label spelt as another's hashed
    name), the hashed ones take the whole digest (64 hex digits)."""
    labels = list(labels)
    base = {lb: safe_label(lb) for lb in labels}
    plain = {lb for lb in labels if base[lb] == lb}

    def counts(names) -> dict[str, int]:
        out: dict[str, int] = {}
        for name in names:
            out[name.casefold()] = out.get(name.casefold(), 0) + 1
        return out

    every, plains = counts(base.values()), counts(base[lb] for lb in plain)
    hashed = {lb for lb in labels
              if (plains if lb in plain else every)[base[lb].casefold()] > 1}
    names = {lb: f"{base[lb]}-{_digest(lb, 8)}" if lb in hashed else base[lb]
             for lb in labels}
    seen = counts(names.values())
    for lb in labels:
        if seen[names[lb].casefold()] > 1 and lb not in plain:
            names[lb] = f"{base[lb]}-{_digest(lb, 64)}"
    return names


@dataclass
class FitResult:
    """The fits of a fit file's series.

    Attributes
    ----------
    spec
        The validated fit file (:class:`~tropism._fit._spec.FitSpec`).
    fits
        One :class:`SeriesFit` per series label (``""`` when the data have no
        ``series`` column), each with its :class:`~tropism._fit.FitStats` and fitted
        :class:`~coupling.Scenario`.
    seconds
        Wall time of the fit.
    """

    spec: FitSpec
    fits: dict[str, SeriesFit]
    seconds: float = 0.0
    workers: int = 1

    # -- access -------------------------------------------------------------------------

    @property
    def stats(self) -> FitStats:
        """The :class:`FitStats` of a single-series fit."""
        return self._single().stats

    @property
    def scenario(self) -> Scenario:
        """The fitted scenario of a single-series fit."""
        return self._single().scenario

    def _single(self) -> SeriesFit:
        if len(self.fits) != 1:
            raise AttributeError("several series: use fits[LABEL]")
        return next(iter(self.fits.values()))

    def values(self) -> dict[str, float]:
        """The estimates of a single-series fit, by key."""
        return self.stats.values()

    def _ok(self) -> list[SeriesFit]:
        return [f for f in self.fits.values() if f.stats is not None]

    def population(self) -> dict:
        """Two-stage summary over the series: for each key the mean of the per-series
        estimates, their SD, the standard error of the mean ``SD/sqrt(k)`` and its
        ``t_{k-1}`` interval; the pooled goodness of fit (sums of SSR, n, dof, AIC, BIC
        over the independent fits); the correlation of the estimates across series."""
        from scipy import stats as st

        ok = self._ok()
        keys = self.spec.keys
        X = np.array([[f.stats.values()[k] for k in keys] for f in ok]).reshape(-1, len(keys))
        k = X.shape[0]
        params = {}
        for j, key in enumerate(keys):
            x = X[:, j]
            sd = float(x.std(ddof=1)) if k > 1 else math.nan
            se = sd / math.sqrt(k) if k > 1 else math.nan
            q = st.t.ppf(0.5 + self.spec.options.confidence / 2, k - 1) if k > 1 else math.nan
            mean = float(x.mean()) if k else math.nan
            params[key] = {"value": _num(mean), "stderr": _num(se),
                           "ci95": [_num(mean - q * se), _num(mean + q * se)],
                           "identifiable": all(f.stats.params[key].identifiable for f in ok),
                           "sd": _num(sd), "median": _num(np.median(x)) if k else None,
                           "n_series": k}
        ssr = sum(f.stats.ssr for f in ok)
        sst = sum(f.stats.ssr / (1 - f.stats.r2) for f in ok if f.stats.r2 < 1)
        n = sum(f.stats.n for f in ok)
        corr = np.corrcoef(X.T) if k > 2 else np.full((len(keys),) * 2, np.nan)
        return {"params": params, "r2": _num(1 - ssr / sst) if sst > 0 else None,
                "rmse": _num(math.sqrt(ssr / n)) if n else None, "n": n,
                "dof": sum(f.stats.dof for f in ok),
                "aic": _num(sum(f.stats.aic for f in ok)),
                "bic": _num(sum(f.stats.bic for f in ok)),
                "nfev": sum(f.stats.nfev_total for f in ok),
                "converged": len(ok) == len(self.fits) and all(f.stats.converged for f in ok),
                "correlation": [[_num(c) for c in row] for row in np.atleast_2d(corr)],
                "autocorr": _num(np.mean([f.stats.autocorr for f in ok])) if ok else None,
                "errors": self.spec.options.errors,
                "n_series": len(self.fits), "n_failed": len(self.fits) - len(ok),
                "population": "two-stage: each series fitted on its own; value, stderr, "
                              "ci95 are the mean of the per-series estimates, its standard "
                              "error SD/sqrt(k) and t(k-1) interval; r2, rmse pooled; n, "
                              "dof, aic, bic, nfev summed"}

    def to_json(self) -> dict:
        """``fit.json``: the contract's block (with details) for one series; with several,
        the two-stage population block and ``"series": {LABEL: {...}}``."""
        spec = self.spec
        meta = {"name": spec.name, "scenario": spec.scenario,
                "data": str(spec.data_path) if spec.data_path else None,
                "observable": {"kind": spec.observable.kind, "zero": spec.observable.zero,
                               "towards": spec.observable.towards,
                               "relative": spec.observable.relative,
                               "time_scale": spec.observable.time_scale},
                "options": {k: (list(v) if isinstance(v, tuple) else v)
                            for k, v in spec.options.__dict__.items()},
                "seconds": round(self.seconds, 3)}
        if not spec.has_series:
            f = self._single()
            return {**f.stats.to_json(detail=True), **meta, "time_grid": f.time_grid,
                    "trust": trust(f.stats)}
        series = {}
        files = series_files(self.fits)
        for label, f in self.fits.items():
            series[label] = ({**f.stats.to_json(detail=True), "trust": trust(f.stats),
                              "fitted": f"fitted/{files[label]}.toml"}
                             if f.stats is not None else {"error": f.error})
        return {**self.population(), **meta, "series": series}

    # -- text ---------------------------------------------------------------------------

    def summary(self) -> str:
        """The fit as text: the parameters with their intervals, the goodness of fit, the
        residuals' autocorrelation and which intervals to trust."""
        from ._report import population_text, stats_text

        spec = self.spec
        head = (f"fit {spec.name}: {spec.observable.kind} of {spec.data_path}, "
                f"{len(self.fits)} series, {len(spec.params)} parameters, errors = "
                f"{spec.options.errors}, {self.seconds:.1f} s")
        if not spec.has_series:
            return head + "\n" + stats_text(self.stats, spec.options.profile)
        return head + "\n" + population_text(self)

    # -- files --------------------------------------------------------------------------

    def write(self, outdir: str | Path | None = None, figures: bool = True,
              overwrite: bool = False) -> Path:
        """Write the outputs into ``outdir`` (default the fit file's ``output``, else
        ``runs/fit-<name>``); return the folder. A folder holding a previous fit (its
        ``fit.json``) is refused unless ``overwrite``, which first removes that fit's
        outputs (:func:`prepare_fit_folder`)."""
        out = outdir if outdir is not None else self.spec.output
        prepare_fit_folder(out, overwrite)  # (refuses "", which Path makes ".")
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "fit.json", json.dumps(self.to_json(), indent=1,
                                                       allow_nan=False) + "\n")
        if self.spec.has_series:
            (out / "fitted").mkdir(exist_ok=True)
            files = series_files(self.fits)
            for label, f in self.fits.items():
                if f.scenario is not None:
                    atomic_write_text(out / "fitted" / f"{files[label]}.toml",
                                      self._fitted_toml(f))
            atomic_write_text(out / "series.csv", self._series_csv())
        else:
            atomic_write_text(out / "fitted.toml", self._fitted_toml(self._single()))
        atomic_write_text(out / "residuals.csv", self._residuals_csv())
        atomic_write_text(out / "summary.txt", self.summary() + "\n")
        if figures:
            from ._figures import write_figures

            write_figures(self, out)
        return out

    def _fitted_toml(self, f: SeriesFit) -> str:
        vals = ", ".join(f"{k} = {v:.8g}" for k, v in f.stats.values().items())
        head = (f"# fitted by tropism fit ({_comment(self.spec.name)}"
                + (f", series {_comment(f.label)}" if f.label else "") + f"): {vals}\n"
                "# 'tropism run' on this file reproduces the fitted curve at the data times\n")
        return head + scenario_to_toml(f.scenario)

    def _residuals_csv(self) -> str:
        kind = self.spec.observable.kind
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        extra = {"tip_angle": [], "tip": ["component"],
                 "shape": ["component", "x", "y", "z"]}[kind]
        w.writerow(["series", "t", "data", "model", "residual", *extra])
        for label, f in self.fits.items():
            if f.stats is None:
                continue
            s = f.stats
            for i in range(s.n):
                row = [label, repr(float(f.t[i])), repr(float(s.data[i])),
                       repr(float(s.model[i])), repr(float(s.residuals[i]))]
                if kind != "tip_angle":
                    row.append(f.component[i])
                if kind == "shape":
                    row.extend(repr(float(v)) for v in f.points[i])
                w.writerow(row)
        return buf.getvalue()

    def _series_csv(self) -> str:
        keys = self.spec.keys
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["series", *[c for k in keys for c in (k, f"{k}_stderr")], "r2", "rmse",
                    "n", "aic", "autocorr", "identifiable", "converged", "error"])
        for label, f in self.fits.items():
            if f.stats is None:
                w.writerow([label, *[""] * (2 * len(keys) + 6), "false", f.error])
                continue
            s = f.stats
            w.writerow([label, *[repr(float(v)) for k in keys
                                 for v in (s.params[k].value, s.params[k].stderr)],
                        repr(s.r2), repr(s.rmse), s.n, repr(s.aic), repr(s.autocorr),
                        str(s.identifiable).lower(), str(s.converged).lower(), ""])
        return buf.getvalue()


def _comment(text: str) -> str:
    """``text`` for a TOML comment: control characters, which TOML does not allow in one
    (a series label from the data file may hold them), escaped as JSON does."""
    return "".join(c if c == "\t" or c.isprintable() else json.dumps(c)[1:-1]
                   for c in text)


def trust(s: FitStats) -> str:
    """Which of the reported intervals to believe, from the residuals' autocorrelation."""
    from ._report import trust_text

    return trust_text(s)
