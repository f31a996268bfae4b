"""Fitting a stimulus' latency: the model a fit evaluates is continuous in it (no steps
at multiples of dt), so the finite-difference Jacobian and the profile work; a profile
over latency on synthetic data closes, refined to the threshold, and is smooth.

The loop lands a step on the switch-on time ``t = latency`` and divides each stretch
between breakpoints into equal steps no longer than ``dt``. With several steps per output
interval their count changes where the latency crosses ``t_k + j dt`` (``t_k`` an output
time), and the run jumps there by a fraction of the time-stepping error; a fit that
frees a latency therefore takes one output (and one step) per ``dt``, and only the step
holding the switch-on time is split.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from tropism._fit import load_fit
from tropism._fit._model import prepare

from .synthetic_fit import angle_data, run_angle, shoot, write_csv, write_fit

TRUTH = {"stimulus.0.C": 1.2, "growth.autotropism": 0.6, "stimulus.0.latency": 0.55}
# dt = 0.1 with data every 0.4: four steps per data interval
TABLE = shoot(**{"time.dt": 0.1, "time.output_every": 0.4, "rod.nodes": 11})
PARAMS = [{"key": "stimulus.0.C", "bounds": [0.1, 5.0]},
          {"key": "growth.autotropism", "bounds": [0.0, 3.0]},
          {"key": "stimulus.0.latency", "bounds": [0.0, 1.5]}]
# A latency this far either side of a multiple of dt: the run changes by ~55 deg per unit
# of latency, so continuity means a difference of ~1e-5 deg; a change in the number of
# steps shows up as ~3e-3 deg (measured), a missing landing step as far more.
EPS = 1e-7
CONTINUITY_ATOL = 1e-4  # deg


@pytest.fixture
def model(tmp_path, rng):
    t, y = angle_data(rng, TABLE, TRUTH, 0.5)
    write_csv(tmp_path / "data.csv", {"t": t, "value": y})
    spec = load_fit(write_fit(tmp_path, TABLE, PARAMS, options={"starts": 1}))
    m, y, *_ = prepare(spec, spec.series[""])
    return m, y, spec


def test_fit_model_is_continuous_at_multiples_of_dt(model):
    """The prediction at latency j dt -+ 1e-7 (j = 3 ... 7, output times among them)
    differs by less than 1e-4 deg: no step; and the fit's output interval is dt."""
    m, _, _ = model
    assert m.plan.output_every == pytest.approx(0.1)
    for j in range(3, 8):
        lo = m([1.2, 0.6, 0.1 * j - EPS])
        hi = m([1.2, 0.6, 0.1 * j + EPS])
        assert np.abs(hi - lo).max() < CONTINUITY_ATOL, (j, np.abs(hi - lo).max())


def test_several_steps_per_output_interval_jump_by_a_fraction_of_the_step_error():
    """What the fit avoids, measured: a plain run with four steps per output interval
    jumps at latency = 0.5 (0.1 past the output time 0.4) by less than a quarter of the
    Heun error of the run itself (difference to dt/100: 0.042 deg; the jump ~0.005)."""
    base = {"stimulus.0.C": 1.2, "growth.autotropism": 0.6}
    lo = run_angle(TABLE, {**base, "stimulus.0.latency": 0.5 - EPS})[1]
    hi = run_angle(TABLE, {**base, "stimulus.0.latency": 0.5 + EPS})[1]
    fine = run_angle(shoot(**{"time.dt": 0.001, "time.output_every": 0.4}),
                     {**base, "stimulus.0.latency": 0.5 + EPS})[1]
    jump, err = np.abs(hi - lo).max(), np.abs(hi - fine).max()
    print(f"\njump at a multiple of dt {jump:.2e} deg, Heun error {err:.2e} deg")
    assert jump < 0.25 * err


def _profile(m, y, Ls, x0=(1.2, 0.6)):
    """The profile deviance ``n log(SSR(L)/SSR_min)`` over latencies ``Ls``, C and xi
    re-optimised (warm-started along ``Ls``), and the SSRs."""
    x, ssr = np.asarray(x0, float), []
    for L in Ls:
        r = least_squares(lambda z, L=L: m([z[0], z[1], L]) - y, x, x_scale="jac",
                          bounds=([0.1, 0.0], [5.0, 3.0]), xtol=1e-12, ftol=1e-12)
        x = r.x
        ssr.append(2 * r.cost)
    ssr = np.array(ssr)
    return y.size * np.log(ssr / ssr.min()), ssr


# The profile deviance either side of a multiple of dt: it changes by ~200 units per unit
# of latency near the optimum (2 per grid step of dt/8), so by ~4e-5 over 2 EPS; the
# re-optimisation converges to ~1e-10 of the SSR (xtol, ftol 1e-12), so 1e-3 deviance
# units is continuity with room, and far below the 7 units per dt that a run without the
# landing step showed (FIT_NOTES).
PROFILE_JUMP = 1e-3


def test_profile_has_no_steps_at_multiples_of_dt(model):
    """The profile of the latency (C and xi re-optimised) at j dt -+ 1e-7, j = 3, 5, 6
    (where four steps per output interval jump by 1.5e-3 ... 2.8e-2 units, measured) and
    j = 4 (an output time): each pair agrees to 1e-3 deviance units."""
    m, y, _ = model
    for j in (3, 4, 5, 6):
        dev, ssr = _profile(m, y, [0.1 * j - EPS, 0.1 * j + EPS])
        jump = abs(y.size * np.log(ssr[1] / ssr[0]))
        assert jump < PROFILE_JUMP, (j, jump)


@pytest.mark.slow
def test_dense_profile_over_latency_is_monotone(model):
    """The profile on a grid of dt/8 across four multiples of dt (~80 s): monotone either
    side of its minimum; its second differences printed (smooth, with a kink at the
    datum t = 0.4, where the response at that datum switches on)."""
    m, y, _ = model
    Ls = np.arange(0.35, 0.75 + 1e-9, 0.0125)
    dev, _ = _profile(m, y, Ls)
    k = int(np.argmin(dev))
    print("\nlatency profile:", np.round(dev, 3), "\nsecond differences:",
          np.round(np.diff(dev, 2), 3))
    assert np.all(np.diff(dev[: k + 1]) < 0) and np.all(np.diff(dev[k:]) > 0), dev


def test_fit_profile_of_latency_closes_at_the_threshold(model):
    """Through the engine: the latency's profile interval closes on both sides and the
    crossing is refined to within 1e-3 of the chi-square quantile, which a profile with
    steps would not allow; the truth lies within 3 SE."""
    from tropism._fit import fit

    _, _, spec = model
    s = fit(spec).stats
    pe = s.params["stimulus.0.latency"]
    assert pe.identifiable, pe.reason
    assert abs(pe.value - TRUTH["stimulus.0.latency"]) < 3 * pe.stderr
    tr = pe.profile
    for side in (tr.value < pe.value, tr.value > pe.value):
        assert np.min(np.abs(tr.deviance[side] - tr.threshold)) < 1e-3 * tr.threshold
