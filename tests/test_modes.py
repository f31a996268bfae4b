"""Section operator and Neumann eigenmodes (tissue._modes): identities, Bessel roots,
Fourier-Bessel weights of the linear profile, truncation error of its moments."""

import numpy as np
import pytest

from tissue import TissueError, disk, ellipse, section_modes
from tropism.analytical import fitted_order
from tropism.analytical.axial import fourier_bessel_weights, neumann_disk_eigenvalues

# Dense eigensolver and sums of O(n) terms of size O(1): round-off only.
ROUND_OFF = 1e-10
# Fitted orders on four meshes (h halved each time): |rate - expected| < 0.2 (house rule).
RATE_TOL = 0.2
A_DISK = 0.5
HS = A_DISK * np.array([0.4, 0.2, 0.1, 0.05])


@pytest.fixture(scope="module")
def ellipse_modes():
    return section_modes(ellipse(1.0, 0.6, 0.12), tol=None)


def test_modes_are_m_orthonormal_with_the_constant_first(ellipse_modes):
    """``Phi^T M Phi = I``, ``lambda_0 = 0`` with ``Phi_0 = 1/sqrt(area)``, the rest > 0."""
    m = ellipse_modes
    G = m.vectors.T @ (m.operators.M @ m.vectors)
    assert np.abs(G - np.eye(m.K)).max() < ROUND_OFF
    assert abs(m.eigenvalues[0]) < ROUND_OFF * m.eigenvalues[-1]
    assert np.all(m.eigenvalues[1:] > 0)
    assert np.abs(m.vectors[:, 0] - 1 / np.sqrt(m.section.area)).max() < ROUND_OFF
    K = m.vectors.T @ (m.operators.K @ m.vectors)
    assert np.abs(K - np.diag(m.eigenvalues)).max() < ROUND_OFF * m.eigenvalues[-1]


def test_mass_reproduces_the_moment_vectors_and_parseval(ellipse_modes):
    """For P1, ``w0 = M 1``, ``w_i = M x_i`` exactly, so the projections of ``1, x1, x2``
    are the modal moments and (all modes) ``sum p_k^2 = int f^2``: area, I2, I1."""
    m = ellipse_modes
    s = m.section
    M = m.operators.M
    for w, f in ((s.w0, np.ones(s.n_dofs)), (s.w1, s.x1), (s.w2, s.x2)):
        assert np.abs(M @ f - w).max() < ROUND_OFF * np.abs(w).max()
    p = m.moment_matrix
    assert np.allclose((p**2).sum(axis=0), [s.area, s.I2, s.I1], rtol=ROUND_OFF, atol=0)
    assert np.all(m.dropped < ROUND_OFF)


def test_rotation_turns_linear_fields_exactly(ellipse_modes):
    """The advective form of ``div(A r e_theta)`` (SI Eq. 46, ``div(r e_theta) = 0``):
    ``(r e_theta) . grad x1 = -x2`` and ``. grad x2 = x1``, integrated exactly for P1:
    ``R x1 = -M x2``, ``R x2 = M x1``; on constants it vanishes."""
    m = ellipse_modes
    s, R, M = m.section, m.operators.R, m.operators.M
    scale = np.abs(s.w1).max()
    assert np.abs(R @ s.x1 + M @ s.x2).max() < ROUND_OFF * scale
    assert np.abs(R @ s.x2 - M @ s.x1).max() < ROUND_OFF * scale
    assert np.abs(R @ np.ones(s.n_dofs)).max() < ROUND_OFF * scale


def test_neumann_eigenvalues_of_the_disk_converge_to_bessel_roots_at_second_order():
    """``lambda = (j'_{m,n}/a)^2``: 1.8412 (twice), 3.0542 (twice), 3.8317, 4.2012 (twice);
    P1 eigenvalues converge at O(h^2) (relative error), the polygon's too."""
    exact = neumann_disk_eigenvalues(A_DISK, 8)[1:]
    errs = []
    for h in HS:
        lam = section_modes(disk(A_DISK, h), tol=None).eigenvalues[1:8]
        errs.append(np.abs(lam / exact - 1).max())
    rate = fitted_order(HS, errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)
    assert errs[-1] < 5e-3  # h = a/20: P1 and polygon constants, ~ 3e-3 measured


def test_fourier_bessel_weight_of_the_first_mode_converges():
    """The two discrete modes of the first pair carry ``w_1 = 8/(j^2(j^2 - 1)) = 0.98743``
    of ``int x1^2`` (analytical_axial.fourier_bessel_weights); O(h^2)."""
    _, w = fourier_bessel_weights(5)
    errs = []
    for h in HS:
        m = section_modes(disk(A_DISK, h), tol=None)
        p = m.moment_matrix[1:3, 1]  # the first (degenerate) pair, x1 projections
        errs.append(abs((p**2).sum() / m.section.I2 - w[0]))
    rate = fitted_order(HS, errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)


@pytest.mark.parametrize("tol", [1e-3, 1e-5, 1e-7])
def test_truncation_drops_at_most_tol_of_the_linear_profile(tol):
    """Keeping the fewest modes carrying all but ``tol`` of ``int 1, int x1^2, int x2^2``:
    the moment of the projected profile ``x1`` (``sum_kept p_k^2``) is within ``tol`` of
    ``I2``, any kept-mode selection is smaller than all modes, and the mean is kept."""
    s = ellipse(1.0, 0.6, 0.12)
    full = section_modes(s, tol=None)
    m = full.truncated(tol)
    assert m.K < full.K and 0 in m.index
    assert np.all(m.dropped <= tol)
    for col, f, norm in ((1, s.x1, s.I2), (2, s.x2, s.I1)):
        p = m.project(f)
        moment = p @ m.moment_matrix[:, col]
        assert 0 <= 1 - moment / norm <= tol
    # the same modes as the full set, with the same eigenvalues
    assert np.allclose(m.eigenvalues, full.eigenvalues[m.index])


def test_truncation_of_a_disk_keeps_few_modes_and_measures_the_error():
    """On a disk the continuous ``x1`` excites only ``J1(j r/a) cos theta`` (tail weight
    ``~ 8/(3 pi^4 n^3)``), but the layered mesh is not rotation-symmetric and the discrete
    ``x1`` spreads a little weight over many modes: the kept count grows as ``tol``
    falls, and the measured dropped weight is below ``tol`` each time."""
    full = section_modes(disk(A_DISK, A_DISK / 10), tol=None)
    counts = []
    for tol in (1e-2, 1e-4, 1e-6, 1e-8):
        m = full.truncated(tol)
        counts.append(m.K)
        assert np.all(m.dropped <= tol)
    assert counts == sorted(counts) and counts[0] < counts[-1] < full.K
    assert counts[0] <= 5  # the constant and the first (1.8412) pair carry 98.7 %


def test_linear_profile_helper_matches_projection():
    """``linear_profile(a1, a2, a0)`` equals ``project(a0 + a1 x1 + a2 x2)``."""
    s = disk(1.0, 0.2)
    m = section_modes(s, tol=1e-6)
    p = m.linear_profile(0.3, -1.2, 0.5)
    q = m.project(0.5 + 0.3 * s.x1 - 1.2 * s.x2)
    assert np.abs(p - q).max() < ROUND_OFF * np.abs(q).max()


def test_bad_tolerance_is_refused():
    with pytest.raises(TissueError, match="tol"):
        section_modes(disk(1.0, 0.3), tol=1.5)
