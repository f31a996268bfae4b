"""``tropism.fit``: a fit file in, a :class:`FitResult` out; each series fitted on its own,
the starts, profile sides or series spread over Dask workers."""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from .._dask import check_scheduler, check_workers, close_quietly, local_client
from .._progress import tqdm_auto
from ._data import Data
from ._engine import fit_least_squares
from ._model import ScenarioModel, prepare
from ._outputs import FitResult, SeriesFit, prepare_fit_folder
from ._problem import _fd_jacobian
from ._spec import FitSpec, load_fit
from ._stats import FitStats

__all__ = ["fit", "fit_series"]


@dataclass
class _SeriesTask:
    spec: FitSpec
    label: str
    band: bool


def _engine_kwargs(spec: FitSpec) -> dict:
    o = spec.options
    return dict(loss=o.loss, f_scale=o.f_scale, starts=o.starts, sampler=o.sampler,
                seed=o.seed, profile=o.profile, profile_test=o.profile_test,
                confidence=o.confidence, corr_max=o.corr_max, errors=o.errors,
                options={"max_nfev": o.max_nfev} if o.max_nfev else None)


# relative = true: every datum is measured from the first time's rows, so their noise is
# shared by all the data, which the intervals (independent errors) do not count. Measured
# (synthetic tip angles, iid noise): C's intervals covered 0.54-0.82 where absolute data
# covered 0.94, the shortfall growing with n.
_RELATIVE = ("relative = true: the reference rows' noise is shared by every datum, and the "
             "intervals, which assume independent errors, do not count it: they are too "
             "narrow (in synthetic tests C's covered 0.54-0.82, more data worse); fit the "
             "absolute values with a free offset (e.g. the initial curvature) for intervals "
             "to trust")


def fit_series(spec: FitSpec, data: Data, map=None, band: bool = True,
               on_eval=None) -> SeriesFit:
    """Fit one series of ``spec`` (``map`` spreads the starts and profile sides)."""
    t0 = time.perf_counter()
    model, y, sigma, times, blocks = prepare(spec, data)
    model.on_eval = on_eval
    stats = fit_least_squares(model, y, spec.params, sigma=sigma, map=map, times=times,
                              blocks=blocks, **_engine_kwargs(spec))
    kind = spec.observable.kind
    if spec.observable.relative:
        stats.warnings.append(_RELATIVE)
    if kind == "shape":  # R^2 against the spread of the points about their centroid
        p = data.values
        sst = float(np.sum((p - p.mean(axis=0)) ** 2))
        stats.r2 = 1.0 - stats.ssr / sst if sst > 0 else math.nan
    comp = {"tip_angle": np.full(y.size, ""), "shape": np.full(y.size, "distance"),
            "tip": np.repeat(np.array(["x", "y", "z"]), data.t.size)}[kind]
    tt = np.tile(data.t, 3) if kind == "tip" else data.t
    out = SeriesFit(label=data.label, stats=stats, scenario=model.scenario(stats.x), t=tt,
                    component=comp, points=data.values if kind == "shape" else None,
                    time_grid=model.plan.describe())
    out.curve = _curve(model, stats, spec.params, spec.options.confidence,
                       band and kind != "shape")
    out.seconds = time.perf_counter() - t0
    return out


def _curve(model: ScenarioModel, stats: FitStats, params, confidence: float,
           band: bool) -> dict:
    """The model at every output time at the optimum and, with ``band``, its pointwise
    band ``q sqrt(diag(G C G^T))`` (``q`` the normal quantile of ``confidence``): ``G``
    the forward-difference derivative of the curve in the internal coordinates (steps as
    scipy's ``2-point``), ``C`` the fit's internal covariance (under its ``errors``
    model; for a rank-deficient fit the pseudo-inverse's, valid for the identified
    combinations the curve depends on)."""
    from scipy import stats as st

    res = model.run(stats.x)
    stats.warnings.extend(f"the fitted scenario is under-resolved: {msg}"
                          for msg in model.resolution)
    y0 = model.curve(res)
    out = {"t": res.t * model.observable.time_scale, "y": y0}
    if not band or not np.all(np.isfinite(stats.cov_internal)):
        return out
    z = np.array([q.to_internal(v) for q, v in zip(params, stats.x, strict=True)])
    lo, hi = np.array([q.bounds_internal for q in params], dtype=float).T

    def curve(zz):
        return model.curve(model.run([p.from_internal(v)
                                      for p, v in zip(params, zz, strict=True)])).ravel()

    G = _fd_jacobian(curve, z, y0.ravel(), lo, hi, math.sqrt(np.finfo(float).eps))
    var = np.einsum("ij,jk,ik->i", G, stats.cov_internal, G)
    q = st.norm.ppf(0.5 + confidence / 2)
    out["band"] = (q * np.sqrt(np.maximum(var, 0.0))).reshape(y0.shape)
    return out


def _run_task(task: _SeriesTask) -> SeriesFit:
    """One series, sequentially (a top-level function: Dask pickles it). A series whose
    every start fails is a result, not a crash of the others."""
    from ._params import FitError

    data = task.spec.series[task.label]
    try:
        return fit_series(task.spec, data, band=task.band)
    except FitError as err:
        if err.key != "fit":
            raise
        return SeriesFit(label=task.label, stats=None, scenario=None, t=data.t,
                         component=np.full(data.t.size, ""), error=str(err))


def _client(scheduler: str | None, workers: int):
    """The fit's Dask client (:func:`tropism._dask.local_client`, as the sweep's)."""
    from ._params import FitError

    return local_client(scheduler, workers, "tropism._fit",
                        FitError("workers", "needs dask: pip install 'tropism[sweep]'"),
                        FitError)


def _bar(enabled: bool | None, unit: str, total: int | None, desc: str):
    tqdm = tqdm_auto()
    on = sys.stderr.isatty() if enabled is None else bool(enabled)
    return tqdm(total=total, unit=unit, desc=desc, disable=not on, dynamic_ncols=True,
                leave=True)


def fit(source: str | os.PathLike | dict | FitSpec, outdir: str | os.PathLike | None = None,
        *, workers: int = 1, scheduler: str | None = None, progress: bool | None = None,
        base: str | os.PathLike | None = None, overwrite: bool = False) -> FitResult:
    """Fit a scenario's parameters to data, as a fit file says.

    Parameters
    ----------
    source
        A fit file (``FIT.toml``), its table (paths relative to ``base``), or a
        :class:`~tropism._fit._spec.FitSpec` from :func:`load_fit`.
    outdir
        Write the outputs there (``fit.json``, ``fitted.toml``, ``residuals.csv``,
        ``fit.png``; with series also ``series.csv``, ``fitted/LABEL.toml`` and
        ``params.png``); default: write nothing (see :meth:`FitResult.write`). A folder
        holding a previous fit (``fit.json``) is refused before the fit starts unless
        ``overwrite``, which replaces that fit's outputs when the new ones are written.
    workers, scheduler
        ``workers > 1`` starts that many local Dask worker processes (at most
        :func:`tropism._dask.max_local_workers`), ``scheduler`` uses an existing Dask
        scheduler (its address; a malformed one, or one where none answers within
        Dask's connect timeout, is a :class:`FitError` naming ``scheduler``): the starts
        and profile sides of a single series, or the series of a file with several, then
        run there.
    progress
        A progress bar (model evaluations, or series): default only on a terminal.

    Returns
    -------
    FitResult
        The fit of every series, their fitted scenarios and the outputs' writers.
    """
    from ._params import FitError

    check_scheduler(scheduler, FitError)  # (before the fit file is read)
    check_workers(workers, scheduler, FitError)
    spec = source if isinstance(source, FitSpec) else load_fit(source, base=base)
    if outdir is not None:  # (refused now, not after the fit's minutes)
        prepare_fit_folder(outdir, overwrite, clear=False)
    t0 = time.perf_counter()
    dask = workers > 1 or bool(scheduler)
    labels = list(spec.series)
    client = cluster = None
    if dask:
        client, cluster = _client(scheduler, workers)
    try:
        if len(labels) == 1:
            fits = {labels[0]: _fit_one(spec, labels[0], client, progress)}
        else:
            fits = _fit_many(spec, labels, client, progress)
    except KeyboardInterrupt:
        if client is not None:  # stop the workers without Dask's shutdown tracebacks
            close_quietly(client, cluster, {})
            client = cluster = None
        raise
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    result = FitResult(spec=spec, fits=fits, seconds=time.perf_counter() - t0,
                       workers=workers if not scheduler else -1)
    if outdir is not None:
        result.write(outdir, overwrite=overwrite)
    return result


def _fit_one(spec: FitSpec, label: str, client, progress) -> SeriesFit:
    if client is None:
        with _bar(progress, "run", None, f"fit {spec.name}") as bar:
            return fit_series(spec, spec.series[label], band=spec.options.band,
                              on_eval=lambda: bar.update(1))
    from dask.distributed import as_completed

    bar = _bar(progress, "task", None, f"fit {spec.name} (starts, profile sides)")

    def mapper(f, xs):
        futs = client.map(f, list(xs), pure=False)
        for _ in as_completed(futs):
            bar.update(1)
        return client.gather(futs)

    try:
        return fit_series(spec, spec.series[label], map=mapper, band=spec.options.band)
    finally:
        bar.close()


def _fit_many(spec: FitSpec, labels: list[str], client, progress) -> dict[str, SeriesFit]:
    tasks = [_SeriesTask(dataclasses.replace(spec, series={lb: spec.series[lb]}), lb, False)
             for lb in labels]
    out: dict[str, SeriesFit] = {}
    with _bar(progress, "series", len(tasks), f"fit {spec.name}") as bar:
        if client is None:
            for task in tasks:
                out[task.label] = _run_task(task)
                bar.update(1)
        else:
            from dask.distributed import as_completed

            futs = client.map(_run_task, tasks, pure=False)
            for fut in as_completed(futs):
                sf = fut.result()
                out[sf.label] = sf
                bar.update(1)
    return {lb: out[lb] for lb in labels}

