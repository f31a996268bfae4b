"""The fit's figures: data with error bars, the model and its 95% band, the residuals
below (``fit.png``); with series an overlay and the parameters' distribution across series
(``params.png``). matplotlib is imported here only; each function returns the figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_figures", "fit_figure", "series_figure", "params_figure"]


def write_figures(result, out: Path) -> list[Path]:
    """``fit.png`` (and ``params.png`` with series) into ``out``; nothing without
    matplotlib (the numbers are in the other outputs)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:  # pragma: no cover - depends on the install
        return []
    files = []
    if result.spec.has_series:
        figs = {"fit.png": series_figure(result), "params.png": params_figure(result)}
    else:
        figs = {"fit.png": fit_figure(result)}
    for name, fig in figs.items():
        fig.savefig(out / name, dpi=110)
        files.append(out / name)
    return files


def _figure(w: float, h: float, rows: int, cols: int, ratios=(3, 1)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, sharex="col",
                        gridspec_kw={"height_ratios": list(ratios)[:rows]})
    return fig, axes


def _ylabel(result, comp: str = "") -> str:
    obs = result.spec.observable
    if obs.kind == "tip_angle":
        return "tip angle change (deg)" if obs.relative else "tip angle (deg)"
    return f"tip {comp}" + (" change" if obs.relative else "")


def fit_figure(result):
    """One series: data (error bars: sigma, or the fitted residual scale when sigma is
    estimated), the model at every output time and its pointwise 95% band (delta method
    on the parameter covariance), the residuals against time below."""
    f = result._single()
    s = f.stats
    kind = result.spec.observable.kind
    if kind == "shape":
        return _shape_figure(result, f)
    comps = [""] if kind == "tip_angle" else ["x", "y", "z"]
    fig, axes = _figure(4.8 * len(comps) + 1.0, 5.6, 2, len(comps))
    err = s.sigma if s.sigma is not None else np.full(s.n, s.sigma_hat)
    every = max(1, s.n // (60 * len(comps)))
    for j, c in enumerate(comps):
        sel = f.component == c
        top, bot = axes[0, j], axes[1, j]
        top.errorbar(f.t[sel], s.data[sel], yerr=err[sel], fmt="o", ms=2.5, lw=0.6,
                     mfc="none", mew=0.6, color="0.45", errorevery=every, zorder=1,
                     label="data" + (
                         " +- sigma" if s.sigma is not None else " +- s (fitted scale)"))
        t, y = f.curve["t"], f.curve["y"]
        yc = y if kind == "tip_angle" else y[:, j]
        top.plot(t, yc, color="C0", lw=1.4, label="model", zorder=3)
        if "band" in f.curve:
            b = f.curve["band"] if kind == "tip_angle" else f.curve["band"][:, j]
            top.fill_between(t, yc - b, yc + b, color="C0", alpha=0.3, lw=0, zorder=2,
                             label="95% band (parameters)")
        top.set_ylabel(_ylabel(result, c))
        bot.axhline(0.0, color="0.5", lw=0.8)
        bot.plot(f.t[sel], s.residuals[sel], ".", ms=3, color="C3")
        bot.set_ylabel("residual")
        bot.set_xlabel("t (data units)")
        if j == 0:
            top.legend(fontsize=8, loc="best")
            top.set_title(f"{result.spec.name}: R^2 {s.r2:.5g}, RMSE {s.rmse:.3g}",
                          fontsize=10, loc="left")
            rho = f"{s.autocorr:.2f}" if np.isfinite(s.autocorr) else \
                "none (< 3 times, or no spread)"
            bot.set_title(f"lag-1 autocorrelation {rho}", fontsize=8, loc="left")
    return fig


def _plane(points: np.ndarray) -> tuple[int, int]:
    """The two coordinates along which the points spread most."""
    a, b = np.argsort(np.ptp(points, axis=0))[::-1][:2]
    return int(min(a, b)), int(max(a, b))


def _shape_figure(result, f):
    s = f.stats
    fig, axes = _figure(10.0, 4.8, 1, 2, ratios=(1,))
    ax, rx = axes[0]
    i, j = _plane(f.points)
    names = "xyz"
    ts = np.unique(f.t)
    model_t = f.curve["t"]
    for n, t in enumerate(ts):
        col = f"C{n % 10}"
        sel = f.t == t
        ax.plot(f.points[sel, i], f.points[sel, j], "o", ms=3, color=col, label=f"t = {t:g}")
        r = f.curve["y"][int(np.argmin(np.abs(model_t - t)))]
        ax.plot(r[:, i], r[:, j], "-", color=col, lw=1.4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(names[i])
    ax.set_ylabel(names[j])
    ax.legend(fontsize=7)
    ax.set_title(f"{result.spec.name}: points (dots), model centrelines (lines)", fontsize=9,
                 loc="left")
    rx.plot(f.t, -s.residuals, ".", ms=4, color="C3")
    rx.set_xlabel("t (data units)")
    rx.set_ylabel("distance to the model centreline")
    rx.set_title(f"R^2 {s.r2:.4g}, RMS distance {s.rmse:.3g}", fontsize=9, loc="left")
    return fig


def series_figure(result):
    """Several series: each series' data (dots) and fitted model (line) overlaid, the
    residuals of all below (the first component for tips; distances for shapes)."""
    kind = result.spec.observable.kind
    fig, axes = _figure(9.0, 6.0, 2, 1)
    top, bot = axes[:, 0]
    comp = {"tip_angle": "", "tip": "x", "shape": "distance"}[kind]
    fits = [f for f in result.fits.values() if f.stats is not None]
    alpha = 0.8 if len(fits) <= 10 else max(0.15, 3.0 / len(fits))
    for n, f in enumerate(fits):
        col = f"C{n % 10}"
        sel = f.component == comp
        if kind != "shape":
            top.plot(f.t[sel], f.stats.data[sel], ".", ms=1.5, color=col, alpha=alpha)
            y = f.curve["y"] if kind == "tip_angle" else f.curve["y"][:, 0]
            top.plot(f.curve["t"], y, "-", lw=0.8, color=col, alpha=min(1, 2 * alpha))
        else:
            top.plot(f.t, f.stats.model, ".", ms=2, color=col, alpha=alpha)
        bot.plot(f.t[sel], f.stats.residuals[sel], ".", ms=1.5, color=col, alpha=alpha)
    top.set_ylabel(_ylabel(result, comp) if kind != "shape" else "point distance")
    bot.axhline(0.0, color="0.3", lw=0.8)
    bot.set_ylabel("residual")
    bot.set_xlabel("t (data units)")
    top.set_title(f"{result.spec.name}: {len(fits)} series, data (dots) and fits (lines)",
                  fontsize=10, loc="left")
    return fig


def params_figure(result):
    """The distribution of each parameter's estimate across series: a histogram with the
    mean and its 95% interval (two-stage), and the median per-series standard error as a
    bar for scale."""
    pop = result.population()
    keys = result.spec.keys
    fits = [f for f in result.fits.values() if f.stats is not None]
    from matplotlib.figure import Figure

    cols = min(len(keys), 3)
    rows = -(-len(keys) // cols)
    fig = Figure(figsize=(4.0 * cols, 3.2 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel())
    for ax, key in zip(axes, keys, strict=False):
        x = np.array([f.stats.values()[key] for f in fits])
        se = np.array([f.stats.params[key].stderr for f in fits])
        ax.hist(x, bins=max(5, min(40, len(x) // 4)), color="C0", alpha=0.75)
        d = pop["params"][key]
        if d["value"] is not None:
            ax.axvline(d["value"], color="k", lw=1.2, label="mean")
        if d["ci95"][0] is not None:
            ax.axvspan(*d["ci95"], color="k", alpha=0.15, lw=0, label="95% CI of the mean")
        med = np.median(se[np.isfinite(se)]) if np.any(np.isfinite(se)) else np.nan
        if np.isfinite(med) and d["value"] is not None:
            y = ax.get_ylim()[1] * 0.9
            ax.plot([d["value"] - med, d["value"] + med], [y, y], "-", color="C3", lw=3,
                    label="+- median per-series SE")
        ax.set_xlabel(key)
        ax.set_ylabel("series")
        sd = d["sd"]
        ax.set_title(f"SD across series {sd:.3g}" if sd is not None else "", fontsize=9)
    axes[0].legend(fontsize=7)
    for ax in axes[len(keys):]:
        ax.set_visible(False)
    return fig
