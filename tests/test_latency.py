"""Stimulus latency: no response before ``t0 + latency``, then the response to the
stimulus as it was ``latency`` earlier (coupling.Latency), in both transport modes."""

import numpy as np
import pytest

from coupling import DelayLine
from tropism import load_scenario, simulate
from tropism.analytical import fitted_order

# A horizontal stem under gravitropism alone (gravity -z, stem along x, d1 = +z): straight,
# so f = (g.d1, g.d2) = (-1, 0) at every node.
HORIZONTAL = {
    "name": "horizontal",
    "rod": {"length": 1.0, "nodes": 41, "radius": 0.02,
            "base": {"position": [0.0, 0.0, 0.0], "d3": [1.0, 0.0, 0.0],
                     "d1": [0.0, 0.0, 1.0]}},
    "time": {"end": 2.0, "dt": 0.01, "output_every": 0.1},
    "mechanics": {"gravity": [0.0, 0.0, -1.0]},
    "stimulus": [{"type": "gravitropism", "C": 0.5, "latency": 0.8}],
}
# Round-off of a few hundred accumulated steps of O(1) rates.
ROUND_OFF = 1e-12


def test_delay_line_sample_at_matches_sample(rng):
    """The one-time fast path interpolates as the many-times one does."""
    d = DelayLine(3, horizon=10.0)
    for t in np.linspace(0.0, 2.0, 21):
        d.push(t, rng.normal(size=3))
    now = rng.normal(size=3)
    for tq in (-1.0, 0.0, 0.05, 0.73, 1.95, 2.0, 2.04, 2.05):
        a = d.sample_at(tq, 2.05, now)
        b = d.sample(np.array([tq]), 2.05, now)[0]
        assert np.allclose(a, b, rtol=0.0, atol=ROUND_OFF)


def test_gravitropism_latency_is_an_arc_growing_from_t_latency():
    """Before t = L nothing happens (uhat = 0 exactly); on [L, 2L] the response is to the
    straight stem of t <= 0 ... L, f0 = (g.d1, g.d2) = (-1, 0): uhat2 = -C f1 (t - L) =
    C (t - L), uniform, exactly (Heun integrates a constant rate exactly); after 2L the
    delayed feedback of the bent stem takes over."""
    res = simulate(load_scenario(HORIZONTAL))
    L, C = 0.8, 0.5
    before = res.t < L - 1e-12
    assert np.abs(res.uhat[before]).max() == 0.0
    window = (res.t >= L) & (res.t <= 2 * L + 1e-12)
    expect = C * (res.t[window] - L)
    assert np.allclose(res.uhat[window][:, :, 1], expect[:, None], rtol=0.0, atol=ROUND_OFF)
    assert np.abs(res.uhat[window][:, :, [0, 2]]).max() < ROUND_OFF
    # and after 2L it is no longer the arc: the stem has turned up, f changed
    late = res.t > 2 * L + 0.15
    assert np.abs(res.uhat[late][:, :, 1] - C * (res.t[late, None] - L)).max() > 1e-3


@pytest.mark.parametrize("model", ["closed-form", "fem"])
def test_nutation_with_latency_is_the_same_run_shifted(model):
    """The oscillator depends on time only and without growth the arc length is fixed,
    so the rates do not depend on the shape: the run with latency L is the run without
    it shifted by L, uhat_L(t) = uhat_0(t - L) (and the initial curvature before L), in
    both modes. L a multiple of the output interval, so the steps line up; the times
    differ by round-off only."""
    ov = {"time.end": 1.2, "time.output_every": 0.1, "time.dt": 0.02, "rod.nodes": 41,
          "transport.model": model}
    if model == "fem":
        ov.update({"time.end": 0.6, "transport.h": 0.004})
    L = 0.3
    base = simulate(load_scenario("fig8a-nutation", ov))
    lag = simulate(load_scenario("fig8a-nutation", {**ov, "stimulus.0.latency": L}))
    k = round(L / 0.1)
    assert np.allclose(lag.uhat[: k + 1], base.uhat[0], rtol=0.0, atol=1e-12)
    assert np.allclose(lag.uhat[k:], base.uhat[: len(base.t) - k], rtol=0.0, atol=1e-10)
    assert np.abs(lag.uhat[-1] - base.uhat[-1]).max() > 1e-2  # the lag matters


# The FEM drift response on this section (h = 0.004) matches the closed form to ~3e-6 of
# the motion (measured without latency: 6.1e-7 for a tip moving 0.24): the bound allows
# 3x that, so latency must not add a discrepancy of its own.
FEM_VS_CLOSED = 1e-5


def test_fem_gravitropism_latency_matches_the_closed_form():
    """The FEM drift source reads f latency back as the closed-form law does: the two
    modes agree as closely as without latency, and nothing moves before t = latency."""
    ov = {"time.end": 1.6, "transport.h": 0.004}
    cf = simulate(load_scenario(HORIZONTAL, ov))
    fe = simulate(load_scenario(HORIZONTAL, {**ov, "transport.model": "fem"}))
    motion = np.abs(cf.r[-1] - cf.r[0]).max()
    assert motion > 0.1
    assert np.abs(cf.r - fe.r).max() < FEM_VS_CLOSED * motion
    assert np.abs(fe.r[fe.t < 0.8 - 1e-12] - fe.r[0]).max() < 1e-14


def test_latency_is_refused_negative():
    from coupling import ScenarioError

    with pytest.raises(ScenarioError, match=r"stimulus\.0\.latency"):
        load_scenario(HORIZONTAL, {"stimulus.0.latency": -1.0})


def test_heun_keeps_second_order_across_the_switch_on():
    """The response switches on at t = latency (a jump in the rate): the loop lands a step
    there (here 0.77, off the output grid) and reads the left limit at a step's end, so
    Heun stays second order for the delayed equation (fitted rate 2 +- 0.2)."""
    ov = {"stimulus.0.latency": 0.77, "time.output_every": 0.5}
    ref = simulate(load_scenario(HORIZONTAL, {**ov, "time.dt": 0.01 / 16})).tip[-1]
    dts = [0.01, 0.005, 0.0025]
    errs = [np.linalg.norm(simulate(load_scenario(HORIZONTAL, {**ov, "time.dt": dt})).tip[-1]
                           - ref) for dt in dts]
    assert abs(fitted_order(dts, errs) - 2) < 0.2


def test_a_run_is_continuous_in_its_latency():
    """A step holding the switch-on time is split there and the step grid kept, so the
    run depends smoothly on the latency, also where it crosses a multiple of dt (here
    0.3 = 3 dt inside an output interval of 5 steps): the slope d tip / d latency from
    +-1e-6 and from +-1e-4 agree to 2 % (a jump of the step grid would make the first
    blow up; the second is the smooth derivative to O(1e-4))."""
    def tip(L):
        sc = load_scenario(HORIZONTAL, {"stimulus.0.latency": L, "time.dt": 0.1,
                                        "time.output_every": 0.5})
        return simulate(sc).tip[-1]

    L0 = 0.3
    slopes = [(tip(L0 + e) - tip(L0 - e)) / (2 * e) for e in (1e-6, 1e-4)]
    assert np.linalg.norm(slopes[1]) > 0.01
    assert np.linalg.norm(slopes[0] - slopes[1]) < 0.02 * np.linalg.norm(slopes[1])
