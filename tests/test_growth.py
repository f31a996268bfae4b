"""Growth field on the sections and its moment integrals (SI Eqs. 16-18, 21)."""

import numpy as np
import pytest

import tissue
from coupling import GrowthField

# The moment vectors integrate P1 fields exactly on the polygonal section and 1, x1, x2
# are in the P1 space: the identities below hold to round-off (relative 1e-12).
ROUND_OFF = 1e-12


@pytest.fixture(scope="module")
def section():
    return tissue.ellipse(0.03, 0.02, 0.004)


def test_uniform_growth_gives_no_curvature(section, rng):
    gf = GrowthField(section)
    B = np.zeros((5, gf.K))
    B[:, gf.i_one] = rng.random(5)
    uhat, gbar = gf.curvature(B)
    scale = 1.0 / section.I1 * section.area * 0.02  # size of uhat for a unit O(1) gradient
    assert np.abs(uhat).max() < ROUND_OFF * scale
    assert np.allclose(gbar, B[:, gf.i_one], rtol=ROUND_OFF, atol=0.0)


def test_linear_growth_gives_the_curvature_exactly(section):
    """g = c x2 gives uhat1 = (1/I1) int x2 g = c and uhat2 = 0 (SI Eq. 16, with SI Eq. 14);
    g = c x1 gives uhat2 = -c."""
    gf = GrowthField(section)
    B = np.zeros((2, gf.K))
    B[0, gf.i_x2] = 3.0
    B[1, gf.i_x1] = 3.0
    uhat, gbar = gf.curvature(B)
    assert np.allclose(uhat, [[3.0, 0, 0], [0, -3.0, 0]], rtol=0.0, atol=ROUND_OFF * 3)
    assert np.abs(gbar).max() < ROUND_OFF
    # the same through the nodal field and the section's own moment vectors
    g = gf.field(B)
    assert np.allclose(g[0] @ section.w2 / section.I1, 3.0, rtol=ROUND_OFF, atol=0.0)


def test_initial_curvature(section):
    gf = GrowthField(section)
    B = gf.initial(4, (0.7, -1.2))
    uhat, gbar = gf.curvature(B)
    assert np.allclose(uhat[:, :2], [0.7, -1.2], rtol=ROUND_OFF, atol=0.0)
    assert np.abs(gbar).max() < ROUND_OFF


def test_growth_law_rates(section, rng):
    """SI Eq. 18: a source A = c Phi gives d uhat1/dt = beta c int x2 Phi / I1 and
    d gamma/dt = beta (c int Phi / area - A*); SI Eq. 21 relaxes curvature at rate xi and
    leaves the mean alone."""
    phi = section.x2 + 0.3 * section.x1**2 / 0.03 + 1.0  # any field
    gf = GrowthField(section, [phi[None, :]])
    n = 3
    B = rng.normal(size=(n, gf.K))
    c = rng.normal(size=(n, 1))
    beta, a_star, xi = 2.0, 0.4, 0.7
    dB = gf.rate(B, [(beta, c, a_star)], xi)
    duhat, dgbar = gf.curvature(dB)
    uhat, _ = gf.curvature(B)
    exp_u1 = beta * c[:, 0] * (phi @ section.w2) / section.I1 - xi * uhat[:, 0]
    exp_g = beta * (c[:, 0] * (phi @ section.w0) / section.area - a_star)
    assert np.allclose(duhat[:, 0], exp_u1, rtol=ROUND_OFF, atol=0.0)
    assert np.allclose(dgbar, exp_g, rtol=ROUND_OFF, atol=0.0)
