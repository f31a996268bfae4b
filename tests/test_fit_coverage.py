"""Coverage of the 95% intervals of ``tropism fit`` over replicated synthetic data sets:
the scenario's tip angle with known C and xi plus Gaussian noise, each replicate fitted
through the fit file's spec, the model wrapper and the engine (``fit_series``).

The default run checks the Wald intervals (the profiles cost ~10x more model runs);
the profile-likelihood intervals are checked in a ``slow`` test. The rates are printed.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from tropism._fit import load_fit
from tropism._fit._data import Data
from tropism._fit._run import fit_series

from .synthetic_fit import run_angle, shoot, write_csv, write_fit

# Coverage over R replicates: the binomial standard error of a 95% rate is
# sqrt(0.95 * 0.05 / R) ~ 2.2% for R = 100; the accepted range [0.90, 0.99] is about
# -2.3 and +1.8 of those standard errors (a calibrated method falls outside ~1% of the
# time).
N_REPLICATES = 100
COVERAGE_RANGE = (0.90, 0.99)
TRUTH = {"stimulus.0.C": 1.2, "growth.autotropism": 0.6}
NOISE = 1.0  # degrees
# The cheapest scenario that still bends and overshoots: 11 nodes, steps of 0.4, data at
# the 11 output times, twice each (n = 22).
TABLE = shoot(**{"rod.nodes": 11, "time.dt": 0.4, "time.output_every": 0.4})


def _coverage(tmp_path, profile: bool, replicates: int, seed: int):
    t, a = run_angle(TABLE, TRUTH)
    t, a = np.repeat(t, 2), np.repeat(a, 2)
    write_csv(tmp_path / "data.csv", {"t": t, "value": a})
    spec = load_fit(write_fit(tmp_path, TABLE, [
        {"key": "stimulus.0.C", "bounds": [0.1, 5.0], "start": 1.0},
        {"key": "growth.autotropism", "bounds": [0.0, 3.0], "start": 0.5}],
        options={"profile": profile}))
    rng = np.random.default_rng(seed)
    hits = {"wald": np.zeros(2), "profile": np.zeros(2)}
    truth = np.array(list(TRUTH.values()))
    t0 = time.perf_counter()
    for _ in range(replicates):
        y = a + rng.normal(0.0, NOISE, a.size)
        data = Data(label="", t=t, values=y[:, None], sigma=None, line=np.arange(t.size))
        s = fit_series(dataclasses.replace(spec, series={"": data}), data, band=False).stats
        for i, k in enumerate(TRUTH):
            lo, hi = s.params[k].wald95
            hits["wald"][i] += lo <= truth[i] <= hi
            lo, hi = s.params[k].ci95
            hits["profile"][i] += lo <= truth[i] <= hi
    rates = {k: v / replicates for k, v in hits.items()}
    print(f"\ncoverage over {replicates} replicates ({time.perf_counter() - t0:.0f} s): "
          + "; ".join(f"{kind} " + ", ".join(f"{k} {r:.2f}" for k, r in zip(TRUTH, v,
                                                                          strict=True))
                      for kind, v in rates.items() if profile or kind == "wald"))
    return rates


def test_wald_intervals_cover_the_truth(tmp_path):
    """Over 100 replicates (n = 22, noise 1 deg, the noise variance estimated) the Wald
    95% intervals of C and xi each cover the truth 90-99% of the time."""
    rates = _coverage(tmp_path, profile=False, replicates=N_REPLICATES, seed=2020)
    lo, hi = COVERAGE_RANGE
    assert np.all((rates["wald"] >= lo) & (rates["wald"] <= hi)), rates


@pytest.mark.slow
def test_profile_intervals_cover_the_truth(tmp_path):
    """The same with the profile-likelihood intervals (and the Wald ones again)."""
    rates = _coverage(tmp_path, profile=True, replicates=N_REPLICATES, seed=2020)
    lo, hi = COVERAGE_RANGE
    for kind in ("profile", "wald"):
        assert np.all((rates[kind] >= lo) & (rates[kind] <= hi)), rates
