"""A fit in words: the parameter table, the goodness of fit and which intervals to trust."""

from __future__ import annotations

import math

from ._stats import FitStats

__all__ = ["stats_text", "population_text", "trust_text"]


def _g(v, w: int = 11) -> str:
    return f"{'-':>{w}}" if v is None or not math.isfinite(v) else f"{v:>{w}.5g}"


def trust_text(s: FitStats) -> str:
    """Which intervals a statistician should use for this fit.

    The lag-1 autocorrelation of ``n`` independent residuals lies within ``2/sqrt(n)`` of
    0 about 95% of the time; beyond it the independent-error intervals are too narrow.
    """
    rho, n = s.autocorr, s.n
    m = s.n_serial or n
    profiled = any(pe.profile is not None for pe in s.params.values())
    ci = ("ci95 (profile likelihood)" if profiled else
          "ci95 (here the Wald interval: the profiles were not computed)")
    band = 2.0 / math.sqrt(m)
    if not math.isfinite(rho):  # (fewer than 3 times in every series, or no spread)
        text = ("the residuals' independence cannot be checked (no lag-1 autocorrelation: "
                "fewer than 3 distinct times in every series, or residuals without spread): "
                f"{ci} assume independent errors")
    elif abs(rho) <= band:
        text = (f"the residuals look independent (lag-1 autocorrelation {rho:.2f}, within "
                f"2/sqrt({m}) = {band:.2f} of 0): use {ci}"
                + ("; the standard errors give the Wald intervals, close to it when the "
                   "model is nearly linear in the parameters" if profiled else ""))
    elif rho < 0:
        text = (f"the residuals alternate (lag-1 autocorrelation {rho:.2f}, beyond "
                f"2/sqrt({m}) = {band:.2f}): a negative correlation makes the independent-"
                f"error intervals if anything too wide; use {ci}, and look at the "
                "residuals for a pattern the model misses")
    elif s.errors == "iid":
        text = (f"the residuals are autocorrelated (lag-1 {rho:.2f} > 2/sqrt({m}) = "
                f"{band:.2f}): stderr and ci95 assume independent errors and are too "
                f"narrow, ~{math.sqrt(s.inflation):.2g}x for AR(1) errors (n_eff = "
                f"{s.n_eff:.3g} of n = {n}); errors = 'ar1' reports the inflated ones, "
                "themselves only an order of magnitude when the misfit is systematic; for "
                "a population, fit replicate series separately and use their spread")
    else:
        text = (f"the residuals are autocorrelated (lag-1 {rho:.2f}): stderr and ci95 are "
                f"inflated for AR(1) errors (x{math.sqrt(s.inflation):.3g}, n_eff = "
                f"{s.n_eff:.3g} of n = {n}); approximate (it assumes a stationary AR(1) "
                "misfit); for a population, fit replicate series separately and use "
                "their spread")
    text += _sigma_check(s)
    if any(w.startswith("relative = true:") for w in s.warnings):  # (tropism._fit._run)
        text += ("; but relative = true: the reference rows' shared noise is not in these "
                 "intervals, which are too narrow (see the warning)")
    if not s.identifiable:
        text += "; some parameters are not identifiable (see their reasons): their " \
                "intervals are bounds, not estimates"
    return text


# With a sigma column the intervals take the noise as known: a chi-square beyond this
# tail probability on either side says the sigmas do not describe the scatter.
_SIGMA_P = 1e-3


def _sigma_check(s: FitStats) -> str:
    """With ``sigma`` given: whether the residuals' chi-square agrees with it (chi-square
    on ``dof`` degrees of freedom), else what that does to the intervals."""
    if s.reduced_chi2 is None or s.chi2 is None or s.dof < 1 or not math.isfinite(s.chi2):
        return ""
    from scipy import stats

    high, low = float(stats.chi2.sf(s.chi2, s.dof)), float(stats.chi2.cdf(s.chi2, s.dof))
    if high < _SIGMA_P:
        return (f"; but the residuals are larger than the sigma column says (reduced chi^2 "
                f"{s.reduced_chi2:.3g}, P = {high:.2g} under those sigmas): the intervals, "
                f"which take sigma as known, are too narrow, ~{math.sqrt(s.reduced_chi2):.2g}x "
                "for a misstated scale; check the sigmas, or leave them out to estimate "
                "the noise from the residuals")
    if low < _SIGMA_P:
        return (f"; but the residuals are smaller than the sigma column says (reduced chi^2 "
                f"{s.reduced_chi2:.3g}, P = {low:.2g} under those sigmas): the intervals, "
                "which take sigma as known, are too wide (the sigmas overstate the noise, "
                "or the model reproduces the data)")
    return ""


def stats_text(s: FitStats, profile: bool = True) -> str:
    """The parameter table and the goodness of fit of one series."""
    w = max(12, *(len(k) for k in s.keys))
    ci = "ci95 (profile)" if profile else "ci95 (Wald)"
    lines = [f"  {'key':<{w}} {'value':>11} {'stderr':>11}  {ci:<25} {'SE if AR1':>10}  "
             "identifiable"]
    for k, pe in s.params.items():
        interval = f"[{_g(pe.ci95[0]).strip()}, {_g(pe.ci95[1]).strip()}]"
        lines.append(f"  {k:<{w}} {_g(pe.value)} {_g(pe.stderr)}  {interval:<25} "
                     f"{_g(pe.stderr_ar1, 10)}  "
                     + ("yes" if pe.identifiable else f"no: {pe.reason}"))
    lines.append(f"  R^2 {s.r2:.6g}  RMSE {s.rmse:.4g}  n {s.n}  dof {s.dof}  AIC {s.aic:.5g}"
                 f"  BIC {s.bic:.5g}  model runs {s.nfev_total}  converged "
                 f"{'yes' if s.converged else 'no: ' + s.message}")
    if s.reduced_chi2 is not None:
        lines.append(f"  chi^2 {s.chi2:.5g}, reduced {s.reduced_chi2:.4g} (near 1 when the "
                     "model and the sigmas are right)")
    if math.isfinite(s.autocorr):
        lines.append(f"  residual lag-1 autocorrelation {s.autocorr:.3f}: n_eff = n (1 - rho)/"
                     f"(1 + rho) = {s.n_eff:.3g}, AR(1) SE factor "
                     f"{math.sqrt(s.inflation):.3g}")
    else:
        lines.append("  residual lag-1 autocorrelation: none (fewer than 3 distinct times in "
                     "every series, or residuals without spread)")
    lines.append(f"  trust: {trust_text(s)}")
    for wmsg in s.warnings:
        lines.append(f"  warning: {wmsg}")
    return "\n".join(lines)


def population_text(res) -> str:
    """The two-stage summary over series and a line per series' trouble."""
    pop = res.population()
    w = max(12, *(len(k) for k in res.spec.keys))
    k = next(iter(pop["params"].values()))["n_series"] if pop["params"] else 0
    lines = [f"  over {k} fitted series (of {pop['n_series']}; mean of the estimates, SD "
             "across series, SE = SD/sqrt(k), t interval of the mean):",
             f"  {'key':<{w}} {'mean':>11} {'SD':>11} {'SE':>11}  ci95 of the mean"]
    for key, d in pop["params"].items():
        lo, hi = d["ci95"]
        lines.append(f"  {key:<{w}} {_g(d['value'])} {_g(d['sd'])} {_g(d['stderr'])}  "
                     f"[{_g(lo).strip()}, {_g(hi).strip()}]")
    r2 = [f.stats.r2 for f in res.fits.values() if f.stats is not None]
    if r2:
        lines.append(f"  per-series R^2 from {min(r2):.4g} to {max(r2):.4g} (median "
                     f"{sorted(r2)[len(r2) // 2]:.4g}); pooled RMSE {pop['rmse']:.4g}; "
                     f"mean lag-1 autocorrelation {pop['autocorr']:.3g}")
    bad = [(lb, f) for lb, f in res.fits.items() if f.stats is None or not f.stats.converged
           or not f.stats.identifiable]
    for lb, f in bad[:10]:
        why = f.error if f.stats is None else ("not converged" if not f.stats.converged
                                              else "not identifiable")
        lines.append(f"  series {lb}: {why}")
    if len(bad) > 10:
        lines.append(f"  ... and {len(bad) - 10} more series not converged or not "
                     "identifiable (series.csv)")
    lines.append("  trust: the spread across series is the honest uncertainty of a "
                 "population value (each series' own intervals rest on its residuals' "
                 "independence: see fit.json series.*.trust)")
    return "\n".join(lines)
