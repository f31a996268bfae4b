"""Closed-form curvature laws (SI Sec. 4, Eqs. 57-62) through the whole time loop."""

import math

import numpy as np
import pytest

from coupling import DelayLine, Simulation, pole_limited_curvature
from rod import frenet
from tropism import load_scenario, simulate
from tropism.analytical import fitted_order
from tropism.analytical.laws import sine_law_steady_angle, thigmotropism_curvature

UP_Y = {"d3": [0.0, 1.0, 0.0], "d1": [-1.0, 0.0, 0.0]}  # planar scenes: y up, d2 = e_z


def scenario(stimuli, **tables):
    table = {"name": "test", "time": {"end": 1.0, "dt": 0.01}, "stimulus": stimuli}
    for k, v in tables.items():
        table[k] = v
    return load_scenario(table)


# Heun's method integrates a rate linear in t exactly; only round-off remains.
EXACT_IN_TIME = 1e-10


def test_thigmotropism_curvature_and_torsion_from_the_shape():
    """SI Eqs. 59-60: kappa = C exp(-QS/U) t and tau = omega/U, read off the centreline.

    kappa and tau are computed from the positions r(s) alone, by finite differences:
    kappa = |r''|, tau = (r' x r'') . r''' / |r' x r''|^2. Second-order differences at
    h = 1/800 on a curve with kappa <= 5, tau = 2: relative error ~1e-4; tolerance 1e-3.
    """
    C, Q, U, w, t = 10.0, 3.0, 1.0, 2.0, 0.5
    sc = scenario([{"type": "thigmotropism", "C": C, "U": U, "Q": Q, "omega": w,
                    "contact": 0.0, "angle": math.pi / 2}],
                  rod={"nodes": 801}, time={"end": t, "dt": 0.05})
    res = simulate(sc)
    S = res.S
    kappa, tau = frenet(S, res.u[-1])
    exact = thigmotropism_curvature(S, t, C, Q, U)
    assert np.abs(kappa - exact).max() < EXACT_IN_TIME * C
    r = res.r[-1]
    h = S[1] - S[0]
    d1 = np.gradient(r, h, axis=0, edge_order=2)
    d2 = np.gradient(d1, h, axis=0, edge_order=2)
    d3 = np.gradient(d2, h, axis=0, edge_order=2)
    inner = slice(10, -10)
    k_geo = np.linalg.norm(d2, axis=1)
    c12 = np.cross(d1, d2)
    t_geo = np.einsum("ij,ij->i", c12, d3) / np.einsum("ij,ij->i", c12, c12)
    assert np.abs(k_geo[inner] / exact[inner] - 1).max() < 1e-3
    assert np.abs(t_geo[inner] - w / U).max() < 1e-3 * w / U


def test_thigmotropism_with_pole_freezes_at_khat():
    """SI Sec. 8F: kappa rises as C e^{-QS/U} t until it meets khat, then stays there."""
    C, Q, U, w, a, c = 10.0, 3.0, 1.0, 6.0, 0.02, 0.05
    sc = scenario([{"type": "thigmotropism", "C": C, "U": U, "Q": Q, "omega": w,
                    "pole_radius": c}], rod={"radius": a, "nodes": 101},
                  time={"end": 10.0, "dt": 0.05})
    res = simulate(sc)
    khat = pole_limited_curvature(a, c, w, U)
    assert abs(khat - math.cos(0.5 * math.asin(2 * w * (a + c) / U)) ** 2 / (a + c)) < 1e-14
    k = np.hypot(res.uhat[..., 0], res.uhat[..., 1])
    assert k.max() <= khat * (1 + 1e-12)
    free = thigmotropism_curvature(res.S[None, :], res.t[:, None], C, Q, U)
    assert np.abs(k - np.minimum(free, khat)).max() < EXACT_IN_TIME * khat


def test_the_frozen_helix_lies_on_the_pole():
    """The frozen curvature khat with the touch's torsion omega/U (its curvature vector
    turning at omega/U along s, SI Eqs. 57-60) is a helix of radius a + c: on the pole,
    not inside it as with the SI's printed sin 2 phi = omega (a + c)/U (radius
    (a + c)/(1 + 3 sin^2 phi)). Measured by fitting the circle of the centreline
    projected along the helix axis; exact up to the integrator's round-off (Magnus is
    exact for this twist up to the cubic interpolation of u: 1e-9 at 2001 nodes)."""
    from rod import FrameIntegrator
    from tropism.analytical.rod import helix_radius, pole_helix

    a, c, w, U = 0.02, 0.05, 2.0, 1.0
    S = np.linspace(0.0, 3.0, 2001)
    tau = w / U
    for si, expect in ((False, a + c), (True, None)):
        _, k = pole_helix(a, c, w, U, si_formula=si)
        psi = math.pi / 2 + tau * S
        u = np.stack([-k * np.sin(psi), k * np.cos(psi), 0 * S], 1)
        shape = FrameIntegrator(S)(u)
        axis = (k * shape.R[:, :, 0].T * -np.sin(psi) + k * shape.R[:, :, 1].T * np.cos(psi)
                + tau * shape.R[:, :, 2].T).T.mean(0)  # the Darboux vector, constant
        axis /= np.linalg.norm(axis)
        q = shape.r - np.outer(shape.r @ axis, axis)
        A = np.c_[2 * q, np.ones(len(q))]
        sol = np.linalg.lstsq(A, (q * q).sum(1), rcond=None)[0]
        radius = math.sqrt(sol[3] + sol[:3] @ sol[:3])
        assert abs(radius - helix_radius(k, tau)) < 1e-9
        if not si:
            assert k == pole_limited_curvature(a, c, w, U)
            assert abs(radius - expect) < 1e-9
        else:
            assert radius < a + c - 1e-3  # the SI's helix is inside the pole


def test_sine_law_with_autotropism_reaches_the_gudermannian():
    """SI Eq. 61 (no touch), base horizontal: theta(S) = arcsin(tanh(C S / xi)).

    The linearised relaxation decays at least as fast as exp(-xi t); at xi t = 40 the
    transient is below 1e-17. What remains is the Magnus O(h^4) error of the steady shape,
    ~1e-9 at 101 nodes; tolerance 1e-7.
    """
    C, xi = 1.0, 1.0
    sc = scenario([{"type": "gravitropism", "C": C}],
                  rod={"nodes": 101, "base": {"d3": [1.0, 0, 0], "d1": [0, 1.0, 0]}},
                  growth={"autotropism": xi}, mechanics={"gravity": [0, -1.0, 0]},
                  time={"end": 40.0, "dt": 0.05})
    res = simulate(sc)
    d3 = res.R[-1][:, :, 2]
    theta = np.arctan2(d3[:, 1], d3[:, 0])
    assert np.abs(theta - sine_law_steady_angle(res.S, C, xi)).max() < 1e-7


def test_stem_ends_pointing_at_a_fixed_light():
    """Fig. 5 set-up: the fixed point of SI Eq. 39 is e . d1(tip) = 0 with the light ahead.

    The approach is exponential (angle 0.5 deg at t = 10, 2e-3 deg at t = 20); at t = 30
    it is ~3e-7 rad; tolerance 1e-5 rad.
    """
    res = simulate(load_scenario("fig5-Q1-C2.5", {"time.end": 30.0}))
    light = np.array([1.0, 1.0, 0.0])
    e = light - res.tip[-1]
    e /= np.linalg.norm(e)
    angle = math.acos(min(1.0, float(e @ res.R[-1, -1][:, 2])))
    assert angle < 1e-5


def test_phototropism_delay_uses_the_constant_history():
    """With Q = 0, U = 1 and the light straight ahead of d1 at the start, the node at
    current arc length s feels sigma(t - (l - s)) = sigma(0) for t < l - s: there uhat2
    grows exactly as C sigma1(0) t."""
    C, t = 0.8, 0.5
    sc = scenario([{"type": "phototropism", "C": C, "U": 1.0, "Q": 0.0,
                    "light": {"direction": [-1.0, 0.0, 0.0]}}],
                  rod={"nodes": 101, "base": UP_Y}, mechanics={"gravity": [0, -1.0, 0]},
                  time={"end": t, "dt": 0.01})
    res = simulate(sc)
    late = res.s[-1][-1] - res.s[-1] > t + 0.02  # the delay has not run out yet
    assert late.sum() > 40
    # sigma1(0) = e . d1 = 1 (light along d1 = -x)
    assert np.abs(res.uhat[-1][late, 1] - C * t).max() < EXACT_IN_TIME
    assert np.all(res.uhat[-1][~late, 1] < C * t)  # the tip already turned towards the light


def test_nutation_fast_transport_limit():
    """U -> infinity, Q = 0 (SI Sec. 7C): every node follows the oscillator instantly,
    uhat1 = C (1 - cos wt)/w, uhat2 = -C sin(wt)/w. Heun O(dt^2) at dt = 1e-3: ~1e-7."""
    C, w, t = 1.5, 2.0, 3.0
    sc = scenario([{"type": "nutation", "C": C, "U": 1e9, "omega": w}],
                  time={"end": t, "dt": 1e-3})
    res = simulate(sc)
    assert np.abs(res.uhat[-1][:, 0] - C * (1 - math.cos(w * t)) / w).max() < 1e-6
    assert np.abs(res.uhat[-1][:, 1] + C * math.sin(w * t) / w).max() < 1e-6


def test_nutation_source_mid_stem_is_symmetric():
    """SI Eqs. 43-44 depend on |s - s_c|: equal rates at equal distances on both sides."""
    sc = scenario([{"type": "nutation", "C": 1.0, "U": 2.0, "Q": 3.0, "source": 0.5,
                    "omega": 1.0}], rod={"nodes": 101}, time={"end": 0.3, "dt": 0.01})
    res = simulate(sc)
    uh = res.uhat[-1]
    assert np.abs(uh[:51] - uh[50:][::-1]).max() < 1e-12
    assert np.argmax(np.hypot(uh[:, 0], uh[:, 1])) == 50


def test_gravitropism_sign_convention():
    """A horizontal stem (d3 = x, d1 = z): f1 = g.d1 = -1, so d uhat2/dt = C > 0 and
    d3' = u2 d1 turns it upwards (negative gravitropism, SI Eqs. 33-34)."""
    sc = scenario([{"type": "gravitropism", "C": 2.0}],
                  rod={"base": {"d3": [1.0, 0, 0], "d1": [0, 0, 1.0]}})
    sim = Simulation(sc)
    du = sim.rates(0.0, sim.state)["uhat"]
    assert np.allclose(du, [0.0, 2.0, 0.0])
    assert simulate(sc).tip[-1][2] > 0.1


def test_stimuli_add():
    """SI Eq. 50: the rate under two stimuli is the sum of the two rates, same state."""
    grav = {"type": "gravitropism", "C": 1.3}
    photo = {"type": "phototropism", "C": 0.7, "U": 2.0, "Q": 0.5,
             "light": {"position": [3.0, 0.5, 2.0]}}
    rod = {"initial_curvature": [0.4, -0.9], "base": {"d3": [0.3, 0, 1.0], "d1": [1.0, 0, -0.3]}}
    rates = []
    for stim in ([grav, photo], [grav], [photo]):
        sim = Simulation(scenario(stim, rod=rod))
        rates.append(sim.rates(0.0, sim.state, accepted=True)["uhat"])
    assert np.abs(rates[0] - rates[1] - rates[2]).max() < 1e-14


def test_uniform_growth_length():
    sc = scenario([], growth={"rate": 0.25}, time={"end": 2.0, "dt": 0.1})
    res = simulate(sc)
    assert np.allclose(res.metrics["length"], 1 + 0.25 * res.t, atol=1e-12)


def test_tip_growth_law():
    """SI Eq. 42. With delta_C = Q the profile term vanishes: gamma = 1 - beta A* t exactly;
    with delta_C > Q the tip grows fastest."""
    g = {"model": "tip", "beta": 0.5, "delta_C": 2.0, "Q": 2.0, "U": 1.0, "A_star": -0.2}
    res = simulate(scenario([], growth=g, time={"end": 1.0, "dt": 0.05}))
    assert np.abs(res.gamma[-1] - (1 + 0.5 * 0.2)).max() < 1e-12
    g["delta_C"] = 6.0
    res = simulate(scenario([], growth=g, time={"end": 1.0, "dt": 0.05}))
    assert np.all(np.diff(res.gamma[-1]) > 0)


def test_delay_line_is_second_order():
    """Linear interpolation of a smooth history: error ~ h^2 max|f''|/8."""
    errs = []
    hs = [0.1, 0.05, 0.025]
    for h in hs:
        dl = DelayLine(1, horizon=10.0)
        ts = np.arange(0, 5 + h / 2, h)
        for t in ts[:-1]:
            dl.push(t, [math.sin(t)])
        tq = np.linspace(0.0, 5.0, 333)
        got = dl.sample(tq, ts[-1], np.array([math.sin(ts[-1])]))[:, 0]
        errs.append(np.abs(got - np.sin(tq)).max())
    rate = fitted_order(hs, errs)
    assert abs(rate - 2) < 0.2


def _tip_error(name, overrides, scheme, dts, ref_dt):
    ref = simulate(load_scenario(name, {**overrides, "time.scheme": "heun",
                                        "time.dt": ref_dt})).tip[-1]
    errs = []
    for dt in dts:
        tip = simulate(load_scenario(name, {**overrides, "time.scheme": scheme,
                                            "time.dt": dt})).tip[-1]
        errs.append(np.linalg.norm(tip - ref))
    return fitted_order(dts, errs)


@pytest.mark.parametrize("scheme,order", [("euler", 1), ("heun", 2)])
@pytest.mark.parametrize("name,overrides", [
    ("fig4-s3-C10", {"time.end": 1.0}),
    ("fig5-Q1-C2.5", {"time.end": 2.0}),
    # theta = t - sin t: the oscillator starts with theta' = theta'' = 0, so the constant
    # history joins it without a kink
    ("fig8a-nutation", {"time.end": 2.0, "stimulus.0.alpha": -1.0, "stimulus.0.omega_hat": 1.0}),
])
def test_temporal_order(scheme, order, name, overrides):
    """Fitted order of the time schemes on a rotating base, a delayed light signal and an
    oscillator: 1 for forward Euler, 2 for Heun (reference: Heun at dt/128).

    The constant history puts a kink in the delayed signal of node s at t = (l - s)/U;
    inside a step it costs Heun its regular error constant (the order stays 2 but the
    errors scatter). With 41 nodes, U = 1 and no growth the kinks fall on multiples of
    h = 0.025, so the step sizes are h / 2^k and every kink lies on a step boundary.
    """
    overrides = {**overrides, "rod.nodes": 41, "time.output_every": overrides["time.end"]}
    dts = [0.025, 0.0125, 0.00625, 0.003125]
    rate = _tip_error(name, overrides, scheme, dts, ref_dt=0.025 / 128)
    assert abs(rate - order) < 0.2
