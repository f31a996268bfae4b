"""Static equilibrium of the loaded rod (SI Eqs. 3-4, 8-13, 56) against exact answers.

Frames used below (columns d1, d2, d3, right-handed):
- ``HORIZONTAL``: d3 = e_x, d1 = e_z, d2 = -e_y; the rod bends in the x-z plane under
  gravity -e_z with ``u2 = d theta / ds``, theta the angle above the horizontal.
- ``VERTICAL``: the identity, d3 = e_z up, gravity -e_z (Greenhill's column).
"""

import numpy as np
import pytest

from rod import Equilibrium, EquilibriumError, FrameIntegrator, rotation_about
from tropism.analytical.rod import (
    cantilever_tip_deflection,
    greenhill_critical_load,
    kirchhoff_rod_3d,
    planar_heavy_rod,
)

HORIZONTAL = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
DOWN = (0.0, 0.0, -1.0)
# Round-off of a solve: ~1e-16 per operation, amplified by the prefix products and the
# Newton tolerance 1e-10 relative to the moment; far below any discretisation error.
ROUND_OFF = 1e-10
# The solver stops at residual <= tol max|m| + 100 eps (|K u| + |m|), tol = 1e-10;
# with |K u| ~ |m| here, below 2e-10 max|m|.
CONVERGED = 2e-10


def _fit(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


def _solver(n, L=1.0, **kw):
    return Equilibrium(np.linspace(0.0, L, n), **kw)


def test_small_load_cantilever_approaches_euler_bernoulli():
    """Tip deflection -> G/8 (Euler-Bernoulli) as G -> 0.

    The deflection is odd in G (reversing gravity mirrors the shape about the clamp's
    axis), so the first geometric correction is O(G^3): the relative error is O(G^2),
    not O(G). Fitted order 2 +- 0.2; the 4th-order discretisation error at 101 nodes
    (~1e-10 relative) stays far below the smallest correction (1.25e-8 at G = 1e-3)."""
    eq = _solver(101)
    Gs = np.array([1e-3, 3e-3, 1e-2, 3e-2, 1e-1])
    rel = []
    for G in Gs:
        st = eq.solve(np.zeros((101, 3)), 1.0, G, DOWN, HORIZONTAL)
        rel.append(abs(-st.shape.r[-1, 2] / cantilever_tip_deflection(G) - 1.0))
    assert abs(_fit(Gs, rel) - 2.0) < 0.2
    assert rel[0] < 2e-8  # 1.25e-2 G^2 at G = 1e-3


@pytest.fixture(scope="module")
def heavy_reference():
    """Large deflection, G = 5 (tip angle -40 deg): solve_bvp at tol 1e-11 (error ~1e-11,
    below the 8e-10 of the finest grid tested)."""
    return planar_heavy_rod(5.0, tol=1e-11)


def test_heavy_cantilever_converges_at_fourth_order(heavy_reference):
    """Tip position vs the collocation reference; Magnus-4 frames and the fourth-order
    tail quadrature give order 4 (fitted +- 0.25: the range 41-161 is still slightly
    pre-asymptotic, local slopes 3.5, 3.8, 3.9)."""
    ns = np.array([41, 81, 161])
    ref = heavy_reference.sol(1.0)
    errs = []
    for n in ns:
        st = _solver(n).solve(np.zeros((n, 3)), 1.0, 5.0, DOWN, HORIZONTAL)
        errs.append(np.hypot(st.shape.r[-1, 0] - ref[2], st.shape.r[-1, 2] - ref[3]))
    assert abs(-_fit(ns - 1.0, errs) - 4.0) < 0.25
    assert errs[-1] < 2e-9


def test_heavy_cantilever_whole_shape_and_moment(heavy_reference):
    """At 201 nodes the centreline, angle and moment match the reference to 1e-8
    (the discretisation error, ~C h^4 with h = 5e-3)."""
    n = 201
    S = np.linspace(0, 1, n)
    st = _solver(n).solve(np.zeros((n, 3)), 1.0, 5.0, DOWN, HORIZONTAL)
    th, M, x, z = heavy_reference.sol(S)
    assert np.abs(st.shape.r[:, 0] - x).max() < 1e-8
    assert np.abs(st.shape.r[:, 2] - z).max() < 1e-8
    d3 = st.shape.d3
    assert np.abs(np.arctan2(d3[:, 2], d3[:, 0]) - th).max() < 1e-8
    # M = K2 (u2 - uhat2) is the moment about d2 = -e_y
    assert np.abs(st.u[:, 1] - M).max() < 1e-7
    assert np.abs(-st.m[:, 1] - M).max() < 1e-7


def _straight_column_eigenvalue(eq, G):
    """Eigenvalue nearest zero of the discrete Jacobian dF/du at the straight vertical
    column (u = uhat = 0), by central differences of the residual (step 1e-6: error
    ~1e-12, the residual is smooth). By the column's axial symmetry the u1, u2, u3
    blocks decouple; the u1 block (bending about d1) carries the buckling mode."""
    u0 = np.zeros((eq.n, 3))
    lam = np.linalg.eigvals(eq.jacobian(u0, u0, 1.0, G, DOWN, components=(0,)))
    return lam[np.argmin(np.abs(lam))]


def _critical_load(n):
    from scipy.optimize import brentq

    eq = _solver(n)
    return brentq(lambda G: _straight_column_eigenvalue(eq, G).real, 7.0, 8.5, xtol=1e-10)


def test_greenhill_self_buckling_from_the_discrete_jacobian():
    """The straight column loses stability where an eigenvalue of the discrete Jacobian
    crosses zero: below G_c = 7.8373 (Greenhill) it is positive, above negative. The
    located G_c(n) converges at order 4 (fitted +- 0.3 over n = 21, 41, 81; observed
    errors 1.0e-5, 7e-7, 4e-8), and at 81 nodes it is within 2e-7 of Greenhill's value."""
    exact = greenhill_critical_load()
    assert abs(exact - 7.8373) < 1e-4
    eq = _solver(41)
    below, above = (_straight_column_eigenvalue(eq, G) for G in (0.95 * exact, 1.05 * exact))
    assert abs(below.imag) < 1e-12 and below.real > 0
    assert abs(above.imag) < 1e-12 and above.real < 0
    ns = np.array([21, 41, 81])
    errs = np.array([abs(_critical_load(n) - exact) for n in ns])
    assert abs(-_fit(ns - 1.0, errs) - 4.0) < 0.3
    assert errs[-1] < 2e-7


def _smallest_eigenvalue(eq, u, uhat, gamma, G, base):
    """Smallest real part of the eigenvalues of the full discrete Jacobian dF/du
    (central differences, step 1e-6). F is the gradient of the energy in a
    gamma-weighted metric (SI Eqs. 8-10 are its Euler-Lagrange equations): an equilibrium
    is stable when every eigenvalue is positive."""
    return np.linalg.eigvals(eq.jacobian(u, uhat, gamma, G, DOWN, base)).real.min()


def test_cold_start_past_greenhill_takes_the_stable_buckled_branch():
    """A slightly curved column (uhat2 = 0.2) grown to gamma = 2 under G = 2.5 (the
    Fig. 7 setting), G l^3 = 20 > 7.84: from a cold start the solver follows the primary
    branch, which has buckled and droops (stable: every eigenvalue of the Jacobian
    positive). Newton from u = uhat instead finds the near-upright equilibrium, which
    is an equilibrium too (residual converged) but unstable (a negative eigenvalue)."""
    n = 41
    eq = _solver(n)
    uhat = np.zeros((n, 3))
    uhat[:, 1] = 0.2
    up = np.eye(3)
    cold = eq.solve(uhat, 2.0, 2.5, DOWN, up)
    assert cold.shape.r[-1, 2] < 0  # the tip hangs below the base
    assert _smallest_eigenvalue(eq, cold.u, uhat, 2.0, 2.5, up) > 0
    unloaded = eq.solve(uhat, 2.0, 0.0, DOWN, up)
    upright = eq.solve(uhat, 2.0, 2.5, DOWN, up, guess=unloaded)
    assert upright.shape.r[-1, 2] > 1.9
    assert _smallest_eigenvalue(eq, upright.u, uhat, 2.0, 2.5, up) < 0


def test_no_load_gives_the_intrinsic_curvature_exactly(rng):
    n = 51
    S = np.linspace(0, 1, n)
    uhat = rng.normal(size=(n, 3))
    st = _solver(n).solve(uhat, 1.3, 0.0, DOWN, HORIZONTAL)
    assert np.array_equal(st.u, uhat)
    assert st.iterations == 0 and st.residual == 0.0
    ref = FrameIntegrator(S)(uhat, 1.3, base_R=HORIZONTAL)
    assert np.array_equal(st.shape.r, ref.r)
    assert not st.m.any() and not st.n.any()


def test_warm_start_converges_in_at_most_three_iterations():
    """A quasi-static step: uhat, gamma and the base frame change by ~1e-3."""
    for n in (101, 201):
        S = np.linspace(0, 1, n)
        eq = _solver(n)
        uhat = np.zeros((n, 3))
        uhat[:, 1] = 0.5 * S
        st = eq.solve(uhat, 1.2, 2.5, DOWN, HORIZONTAL)
        for k in range(1, 6):
            uhat = uhat + 1e-3 * np.stack([np.sin(3 * S), np.cos(2 * S), S], axis=1)
            base = rotation_about((0.0, 1.0, 0.2), 1e-3 * k) @ HORIZONTAL
            st = eq.solve(uhat, 1.2 + 1e-3 * k, 2.5, DOWN, base, guess=st)
            assert st.iterations <= 3
            assert st.residual <= CONVERGED * np.abs(st.m).max()


def test_uniformly_grown_rod_is_a_longer_rod():
    """With gamma uniform, current arc length s = gamma S: a rod of reference length 1
    grown by 1.5 is the rod of length 1.5 with gamma = 1 (same load per current length,
    same uhat(s)). The two discretisations coincide node for node: round-off only."""
    n = 81
    uhat = np.zeros((n, 3))
    uhat[:, 1] = 0.4
    uhat[:, 0] = 0.1
    a = _solver(n).solve(uhat, 1.5, 2.0, DOWN, HORIZONTAL)
    b = _solver(n, L=1.5).solve(uhat, 1.0, 2.0, DOWN, HORIZONTAL)
    assert np.abs(a.shape.r - b.shape.r).max() < ROUND_OFF
    assert np.abs(a.u - b.u).max() < ROUND_OFF
    assert np.abs(a.m - b.m).max() < ROUND_OFF
    assert np.abs(a.n - b.n).max() < ROUND_OFF


def test_grown_rod_small_load_deflection():
    """gamma uniform: Euler-Bernoulli with length gamma L, deflection G (gamma L)^4 / 8
    (relative error O(G^2) ~ 1e-2 (G gamma^3)^2 = 1.3e-7 here)."""
    n, G, g = 101, 1e-3, 1.4
    st = _solver(n).solve(np.zeros((n, 3)), g, G, DOWN, HORIZONTAL)
    assert abs(-st.shape.r[-1, 2] / cantilever_tip_deflection(G, g) - 1) < 5e-7


def test_nonuniform_growth_and_intrinsic_curvature_against_collocation():
    """gamma(S) = 1 + 0.5 S, uhat2 = 0.8 - 0.5 S, base tilted 0.3 rad above the horizontal,
    G = 3: the load gamma G Gamma(S) cos(theta) of SI Eq. 56 generalised to varying
    gamma. Tolerance 1e-8: discretisation at 201 nodes (reference tol 1e-11)."""
    n = 201
    S = np.linspace(0, 1, n)
    gamma = 1 + 0.5 * S
    uhat = np.zeros((n, 3))
    uhat[:, 1] = 0.8 - 0.5 * S
    base = rotation_about((0.0, 1.0, 0.0), -0.3) @ HORIZONTAL  # d3 tilted up by 0.3
    st = _solver(n).solve(uhat, gamma, 3.0, DOWN, base)
    ref = planar_heavy_rod(3.0, 0.3, gamma=lambda s: 1 + 0.5 * s,
                           uhat=lambda s: 0.8 - 0.5 * s, tol=1e-11).sol(S)
    assert np.abs(st.shape.r[:, 0] - ref[2]).max() < 1e-8
    assert np.abs(st.shape.r[:, 2] - ref[3]).max() < 1e-8
    assert np.abs((st.u[:, 1] - uhat[:, 1]) - ref[1]).max() < 1e-7


def test_three_dimensional_rod_against_collocation():
    """Anisotropic section K = (1, 2, 2/3), helical uhat with twist, gravity oblique to
    the base, gamma = 1.3: the full Kirchhoff system (r, R, m) by solve_bvp. Fourth
    order (fitted +- 0.3 over 21-81 nodes) and 2e-8 at 81 nodes."""
    K = (1.0, 2.0, 2.0 / 3.0)
    e_g = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])

    def uhat(S):
        return np.vstack([0.5 + 0 * S, -0.8 * S, 0.7 + 0 * S])

    sol = kirchhoff_rod_3d(3.0, e_g, HORIZONTAL, K, uhat, gamma=1.3, tol=1e-10)
    ns = np.array([21, 41, 81])
    errs = []
    for n in ns:
        S = np.linspace(0, 1, n)
        st = _solver(n, K=K).solve(uhat(S).T, 1.3, 3.0, e_g, HORIZONTAL)
        ref = sol.sol(S)
        errs.append(max(np.abs(st.shape.r - ref[0:3].T).max(),
                        np.abs(st.m - ref[12:15].T).max()))
    assert abs(-_fit(ns - 1.0, errs) - 4.0) < 0.3
    assert errs[-1] < 2e-8


def test_rigid_motion_of_base_and_gravity_moves_the_solution_rigidly(rng):
    """Rotating the base frame and gravity by Q and moving the base by b maps r to
    Q r + b and leaves u unchanged (objectivity of SI Eqs. 3-13)."""
    n = 61
    uhat = 0.3 * rng.normal(size=(n, 3))
    Q = rotation_about(rng.normal(size=3), 0.9)
    b = rng.normal(size=3)
    eq = _solver(n)
    a = eq.solve(uhat, 1.1, 4.0, DOWN, HORIZONTAL)
    c = eq.solve(uhat, 1.1, 4.0, Q @ np.array(DOWN), Q @ HORIZONTAL, b)
    tol = 1e-9  # Newton tolerance 1e-10 relative to |m| ~ 4, amplified by the shape
    assert np.abs(c.u - a.u).max() < tol
    assert np.abs(c.shape.r - (a.shape.r @ Q.T + b)).max() < tol
    assert np.abs(c.m - a.m @ Q.T).max() < tol


def test_residual_is_the_discrete_balance_and_the_continuum_balance_holds():
    """The reported residual is max |K (u - uhat) - R^T m| recomputed from u, below
    tol max|m|. Independently, the moment from the constitutive law (SI Eq. 10)
    satisfies m' + gamma d3 x n = 0 and n' = -gamma G e_g (SI Eqs. 8-9) to the
    discretisation error: fourth-order central differences on interior nodes,
    bound 1e-6 at h = 5e-3 for G = 5, and the free tip n(L) = m(L) = 0 exactly."""
    n, G = 201, 5.0
    S = np.linspace(0, 1, n)
    h = S[1] - S[0]
    uhat = np.zeros((n, 3))
    uhat[:, 1] = 0.5
    eq = _solver(n)
    st = eq.solve(uhat, 1.1, G, DOWN, HORIZONTAL)
    F = eq.residual(st.u, uhat, 1.1, G, DOWN, HORIZONTAL)
    assert abs(np.abs(F).max() - st.residual) < 1e-15
    assert st.residual <= CONVERGED * np.abs(st.m).max()
    m = np.einsum("nij,nj->ni", st.shape.R, eq.K * (st.u - uhat))
    assert np.abs(m - st.m).max() < 1e-8

    def d(f):
        return (f[:-4] - 8 * f[1:-3] + 8 * f[3:-1] - f[4:]) / (12 * h)

    bal = d(m) + 1.1 * np.cross(st.shape.d3[2:-2], st.n[2:-2])
    assert np.abs(bal).max() < 1e-6
    assert np.abs(d(st.n) - 1.1 * G * np.array([0.0, 0.0, 1.0])).max() < 1e-9
    assert not st.n[-1].any() and not st.m[-1].any()


def test_failure_raises_an_equilibrium_error_with_the_reason():
    eq = _solver(51, max_iter=1)
    with pytest.raises(EquilibriumError) as info:
        eq.solve(np.zeros((51, 3)), 1.0, 30.0, DOWN, HORIZONTAL)
    assert info.value.reason and info.value.residual > 0
    with pytest.raises(ValueError, match="uhat"):
        eq.solve(np.zeros((50, 3)), 1.0, 1.0)
    with pytest.raises(ValueError, match="K"):
        Equilibrium(np.linspace(0, 1, 11), K=(1.0, 0.0, 1.0))
