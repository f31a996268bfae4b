"""The helix wound on a pole (SI Sec. 8F): rod.helix_on_pole against the shape itself.

SI Sec. 8F freezes the thigmotropic curvature at ``khat = cos^2(phi)/(a + c)`` with
``sin 2 phi = omega (a + c)/U``, the torsion being ``omega/U`` (SI Eq. 60). The frozen
shape is ``u = khat (-sin psi, cos psi, 0)``, ``psi = psi0 + omega s/U``: a curve of
constant curvature ``khat`` and torsion ``psi' = omega/U`` (``u3 = 0``: the frame is
twist-free), i.e. a helix of radius ``khat/(khat^2 + tau^2)``. Here that shape is built
by the frame integrator from an arbitrary clamped frame and its helix is *measured*: the
axis is the direction along which the tangent has a constant component (the null vector
of the tangents' covariance, exact for a helix over any arc), the radius that of the
circle fitted to the centreline projected normal to it (an algebraic least-squares fit,
exact for points on a circle).
"""

import math

import numpy as np
import pytest

from rod import FrameIntegrator, helix_on_pole, helix_radius, rotation_about

A, C, OMEGA, U = 0.025, 0.05, 0.77, 1.0  # the pole dance (SI Sec. 8G)
# An arbitrary clamped frame and base point: the helix's axis is wherever it falls.
BASE_R = rotation_about((0.3, -1.0, 0.4), 1.1)
BASE_r = (0.2, -0.1, 0.3)


def _fit(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


def measure_helix(shape):
    """``(radius, angle, axis)`` of the helix through a rod's nodes (see the module
    docstring); the angle from the constant axial component of the tangent."""
    d3 = shape.R[:, :, 2]
    axis = np.linalg.eigh(np.cov(d3.T))[1][:, 0]
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    x, y = shape.r @ e1, shape.r @ e2
    sol = np.linalg.lstsq(np.column_stack([x, y, np.ones_like(x)]), x * x + y * y,
                          rcond=None)[0]
    cx, cy = 0.5 * sol[0], 0.5 * sol[1]
    return math.sqrt(sol[2] + cx * cx + cy * cy), float(np.arcsin(np.abs(d3 @ axis).mean())), axis


def frozen_shape(khat, n, psi0=0.4, order=4):
    """SI Sec. 8F's frozen thigmotropic rod: ``u = khat (-sin psi, cos psi, 0)``,
    ``psi = psi0 + omega s/U`` on ``[0, 1]``, no growth."""
    S = np.linspace(0.0, 1.0, n)
    psi = psi0 + OMEGA / U * S
    u = np.stack([-khat * np.sin(psi), khat * np.cos(psi), 0.0 * S], axis=1)
    return FrameIntegrator(S, order)(u, 1.0, BASE_R, BASE_r)


@pytest.mark.parametrize("a, c, omega, U", [(0.025, 0.05, 0.77, 1.0), (0.02, 0.05, 2.0, 1.0),
                                            (0.02, 0.05, -6.0, 1.0), (0.1, 0.3, 1.0, 0.9)])
def test_helix_on_pole_closed_form(a, c, omega, U):
    """The returned (khat, phi) is the helix of radius a + c and torsion omega/U:
    khat/(khat^2 + tau^2) = a + c and tan|phi| = |tau|/khat, to round-off (1e-14
    relative); phi has the sign of omega and |phi| <= pi/4."""
    khat, phi = helix_on_pole(a, c, omega, U)
    tau = omega / U
    assert abs(helix_radius(khat, tau) / (a + c) - 1) < 1e-14
    assert abs(math.tan(abs(phi)) - abs(tau) / khat) < 1e-14 * abs(tau) / khat
    assert 0 < abs(phi) <= math.pi / 4 and math.copysign(1.0, phi) == math.copysign(1.0, omega)


def test_helix_on_pole_limits():
    """omega = 0: the circle of radius a + c (phi = 0); the steepest torsion a helix of
    radius rho can have is 1/(2 rho), at phi = pi/4 (khat = 1/(2 rho)); beyond it, no
    helix: a ValueError naming the bound."""
    rho = A + C
    assert helix_on_pole(A, C, 0.0, U) == (1.0 / rho, 0.0)
    khat, phi = helix_on_pole(A, C, 0.5 / rho, 1.0)
    assert abs(phi - math.pi / 4) < 1e-15 and abs(khat - 0.5 / rho) < 1e-12
    with pytest.raises(ValueError, match="at most"):
        helix_on_pole(A, C, 0.51 / rho, 1.0)


def test_frozen_thigmotropic_rod_is_the_helix_on_the_pole():
    """The frozen rod with rod.helix_on_pole's khat, integrated by the frame integrator
    from an arbitrary frame, is a helix of radius a + c = 0.075 and angle phi: the
    measured radius converges to it at the Magnus order (fitted 4 +- 0.2 from 26 to 201
    nodes; 2 +- 0.2 for the second-order step), 1.4e-11 off at 201 nodes (measured;
    asserted < 1e-10), the angle to 1e-8."""
    khat, phi = helix_on_pole(A, C, OMEGA, U)
    ns = np.array([26, 51, 101, 201])
    for order, rate in ((4, 4.0), (2, 2.0)):
        errs = [abs(measure_helix(frozen_shape(khat, n, order=order))[0] - (A + C))
                for n in ns]
        assert abs(_fit(1.0 / (ns - 1), errs) - rate) < 0.2
    radius, angle, _ = measure_helix(frozen_shape(khat, 201))
    assert abs(radius - (A + C)) < 1e-10
    assert abs(angle - phi) < 1e-8


def test_the_si_pole_relation_is_a_factor_two_short():
    """With the SI's sin 2 phi = omega (a + c)/U (a factor 2 short of the torsion of a
    helix of radius a + c), khat = cos^2 phi/(a + c) and torsion omega/U make a helix of
    radius (a + c)/(1 + 3 sin^2 phi) = 0.0748127 for the pole dance: measured to 1e-10
    (201 nodes, the discretisation error of the test above), 1.9e-4 inside a + c, which
    is 1e7 times that error: the frozen stem would lie inside the pole."""
    phi_si = 0.5 * math.asin(OMEGA * (A + C) / U)
    khat_si = math.cos(phi_si) ** 2 / (A + C)
    radius, _, _ = measure_helix(frozen_shape(khat_si, 201))
    assert abs(radius - (A + C) / (1 + 3 * math.sin(phi_si) ** 2)) < 1e-10
    assert (A + C) - radius > 1.8e-4
    khat, _ = helix_on_pole(A, C, OMEGA, U)
    assert khat < khat_si  # the corrected curvature is the lower one: 13.289 vs 13.322
