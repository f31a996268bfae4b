"""SI Sec. 5 metrics on shapes whose values are known."""

import numpy as np

from rod import FrameIntegrator, metrics
from tropism.analytical.laws import arc_alignment

# Trapezoidal rule on 2001 nodes for smooth integrands: error ~ L h^2 f''/12 ~ 1e-7.
QUADRATURE = 1e-6


def test_circular_arc():
    S = np.linspace(0, 1, 2001)
    k = 1.7
    u = np.zeros((S.size, 3))
    u[:, 1] = k
    shape = FrameIntegrator(S)(u)
    m = metrics(shape, u)
    assert abs(m.curvature - k) < 1e-12
    assert abs(m.torsion) < 1e-12
    assert abs(m.alignment - arc_alignment(k, 1.0)) < QUADRATURE
    assert abs(m.length - 1.0) < 1e-12


def test_helix_torsion_and_growth_length():
    """u = k (cos(w s), sin(w s), 0) on a rod stretched by gamma: torsion metric = w^2."""
    S = np.linspace(0, 2, 4001)
    gamma = 1.3
    k, w = 3.0, 4.0
    s = gamma * S
    u = np.stack([k * np.cos(w * s), k * np.sin(w * s), np.zeros_like(S)], 1)
    shape = FrameIntegrator(S)(u, gamma)
    m = metrics(shape, u, gamma)
    assert abs(m.length - 2 * gamma) < 1e-12
    assert abs(m.curvature - k) < 1e-12
    assert abs(m.torsion - w**2) < 1e-3  # FD derivative error O(h^2) at h = 5e-4, squared


def test_straight_vertical_and_horizontal():
    S = np.linspace(0, 1, 11)
    u = np.zeros((11, 3))
    up = FrameIntegrator(S)(u)
    assert abs(metrics(up, u).alignment - 1.0) < 1e-14
    R = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # d3 along x
    flat = FrameIntegrator(S)(u, base_R=R)
    assert abs(metrics(flat, u).alignment) < 1e-14


def test_trapezoid_is_the_library_rule_along_the_nodes(rng):
    """rod._metrics.trapezoid integrates along axis 0 (the nodes) by the trapezoidal rule, the
    rule of scipy.integrate.trapezoid: exact for a linear integrand."""
    from scipy.integrate import trapezoid as scipy_trapezoid

    from rod._metrics import trapezoid

    x = np.sort(rng.random(17))
    y = rng.normal(size=(17, 3))
    assert np.allclose(trapezoid(y, x), scipy_trapezoid(y, x, axis=0), rtol=1e-14)
    assert abs(trapezoid(2 * x + 1, x) - ((x[-1] ** 2 + x[-1]) - (x[0] ** 2 + x[0]))) < 1e-14


def test_metrics_reuse_a_frenet_pass():
    """Passing kappa_tau from rod.frenet gives the same metrics as computing them."""
    from rod import frenet

    S = np.linspace(0, 1, 101)
    u = np.stack([np.cos(3 * S), 2 * np.sin(3 * S), S], 1)
    shape = FrameIntegrator(S)(u, 1.2)
    assert metrics(shape, u, 1.2, kappa_tau=frenet(S, u, 1.2)) == metrics(shape, u, 1.2)
