"""Transport along the stem (tissue._axial) against exact solutions (SI Eqs. 36-47).

At ``D = 0`` the section modes all decay at ``Q`` (without rotation) and the linear
profile keeps its shape, so the moments test the axial scheme (SUPG P1 + Crank-Nicolson
or TR-BDF2) against the exact delayed solution; at ``D > 0`` the cross-sectional
diffusion is tested against the Fourier-Bessel steady state of the disk.
"""

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from tissue import AxialTransport, TissueError, axial_grid, disk, section_modes
from tropism.analytical import fitted_order
from tropism.analytical.axial import (
    bessel_moment_ratio,
    delayed_moments,
    steady_mode_profile,
    uniform_growth_amplitude,
)

# Fitted orders (house rule): |rate - expected| < 0.2.
RATE_TOL = 0.2
# Identities that hold in exact arithmetic (a fixed point, the modal separation of a
# tensor-product system): round-off of O(n) operations on O(1) numbers.
ROUND_OFF = 1e-10
A = 0.02  # stem radius of the SI's presets
U, Q = 1.0, 1.0


@pytest.fixture(scope="module")
def coarse():
    """A coarse disk with all its modes: at D = 0 the section is exact for linear data."""
    return section_modes(disk(A, A / 3), tol=None)


def theta(t):
    """Oscillator angle, ``C^2`` at ``t = 0`` where the constant history joins (so that
    second order shows): ``2 t^3/(1 + t^2)``, ``0`` before."""
    t = np.maximum(t, 0.0)
    return 2.0 * t**3 / (1.0 + t**2)


def nutation(t):
    return np.cos(theta(t)), np.sin(theta(t))


def run(tr, data, T, dt, gamma=None):
    """Steady start for ``data(0)``, then steps to ``T`` with the data at the new time."""
    tr.steady(tr.profile(*data(0.0)))
    n = int(round(T / dt))
    for k in range(1, n + 1):
        t = k * dt
        tr.step(dt, tr.profile(*data(t)), None if gamma is None else gamma(t))
    return tr


def rel_moment_error(tr, exact):
    s = tr.modes.section
    M = tr.moments()[:, 1:]
    return float(np.abs(M - exact).max() / max(s.I1, s.I2))


# --------------------------------------------------------------------------- D = 0


def test_steady_D0_is_the_exponential_of_eq38_at_second_order(coarse):
    """Constant tip data ``x2``: ``int x2 A = I1 exp(-Q (L - S)/U)`` (SI Eq. 38), the other
    moments zero; the upwind Petrov-Galerkin scheme is second order in ``h``."""
    s = coarse.section
    ns = np.array([26, 51, 101, 201])
    errs = []
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        tr = AxialTransport(coarse, S, U=U, Q=Q, source=1.0)
        tr.steady(tr.profile(0.0, 1.0))
        M = tr.moments()
        errs.append(np.abs(M[:, 2] - s.I1 * np.exp(-Q * (1 - S) / U)).max() / s.I1)
        assert np.abs(M[:, :2]).max() < ROUND_OFF * s.I1
    rate = fitted_order(1.0 / (ns - 1), errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)


@pytest.mark.parametrize("scheme", ["cn", "trbdf2"])
def test_moving_tip_signal_D0_converges_at_second_order_in_space_and_time(coarse, scheme):
    """A turning tip profile ``(cos theta(t), sin theta(t))`` with constant history: the
    moments equal the delayed exact solution ``a(t - (L-S)/U) exp(-Q (L-S)/U)`` (SI Eq.
    38), second order with ``dt = h/(2U)`` refined together."""
    s = coarse.section
    ns = np.array([51, 101, 201, 401])
    errs = []
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        h = 1.0 / (n - 1)
        tr = run(AxialTransport(coarse, S, U=U, Q=Q, source=1.0, scheme=scheme),
                 nutation, 2.0, 0.5 * h / U)
        ex = delayed_moments(S, 2.0, nutation, U=U, Q=Q, S_c=1.0, I1=s.I1, I2=s.I2)
        errs.append(rel_moment_error(tr, ex))
    rate = fitted_order(1.0 / (ns - 1), errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)
    assert errs[-1] < 1e-5  # h = 1/400: a few 1e-6 measured


@pytest.mark.parametrize("scheme", ["cn", "trbdf2"])
def test_time_order_at_fixed_fine_grid(coarse, scheme):
    """Fixed axial grid (``h = 1/1600``: spatial error ~1e-8, below every temporal one),
    ``dt`` halved three times: the time error is second order for both schemes."""
    s = coarse.section
    S = np.linspace(0.0, 1.0, 1601)
    dts = np.array([0.1, 0.05, 0.025, 0.0125])
    errs = []
    for dt in dts:
        tr = run(AxialTransport(coarse, S, U=U, Q=Q, source=1.0, scheme=scheme),
                 nutation, 2.0, dt)
        ex = delayed_moments(S, 2.0, nutation, U=U, Q=Q, S_c=1.0, I1=s.I1, I2=s.I2)
        errs.append(rel_moment_error(tr, ex))
    rate = fitted_order(dts, errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)


def test_thigmotropism_steady_eq47_with_rotation_both_ways(coarse):
    """Contact at ``S_c = 0.5``, ``psi_c = pi/2``, rotation ``omega``: the steady state is
    SI Eq. 47 with the phase ``psi_c + omega |S - S_c|/U`` on both sides; second order."""
    s = coarse.section
    om, Qt, psi = 6.0, 3.0, math.pi / 2
    ns = np.array([51, 101, 201, 401])
    errs = []
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        tr = AxialTransport(coarse, S, U=U, Q=Qt, omega=om, source=0.5, both_ways=True)
        tr.steady(tr.profile(-math.cos(psi), -math.sin(psi)))
        ex = delayed_moments(S, 0.0, lambda t: (-math.cos(psi) + 0 * t, -math.sin(psi) + 0 * t),
                             U=U, Q=Qt, S_c=0.5, I1=s.I1, I2=s.I2, omega=om,
                             both_ways=True)
        errs.append(rel_moment_error(tr, ex))
        assert tr.condition < 1 + ROUND_OFF  # G is normal at D = 0: unitary modes
    rate = fitted_order(1.0 / (ns - 1), errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)


@pytest.mark.parametrize("D_section", [0.0, 0.1])
def test_the_rotating_modes_decouple_with_orthonormal_vectors_where_they_exist(coarse,
                                                                            D_section):
    """``G = Q + D_section diag(lambda) + omega W = V diag(mu) V^-1`` (module notes). At
    ``D_section = 0`` ``G`` is normal (``W`` skew) with repeated eigenvalues: the vectors
    must be orthonormal (cond 1), which LAPACK's eig alone does not give (cond 24 seen
    here). On the mesh, at ``D_section > 0``, ``G`` is not normal and the decomposition
    is eig's; it must reproduce ``G`` in both cases."""
    from tissue._axial import _diagonalise

    W = coarse.rotation()
    G = np.diag(3.0 + D_section * np.asarray(coarse.eigenvalues)) + 6.0 * W
    mu, V, Vinv = _diagonalise(G)
    scale = np.abs(G).max()
    assert np.abs(V @ np.diag(mu) @ Vinv - G).max() < ROUND_OFF * scale
    assert np.abs(Vinv @ V - np.eye(len(mu))).max() < ROUND_OFF
    if D_section == 0.0:
        assert np.linalg.cond(V) - 1.0 < ROUND_OFF


def test_turning_mid_stem_source_with_rotation_converges(coarse):
    """Time-dependent data at a mid-stem source, both ways, with rotation: the delayed
    solution turned by ``omega tau``; space and time refined together, second order."""
    s = coarse.section
    om = 2.0
    ns = np.array([51, 101, 201, 401])
    errs = []
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        tr = run(AxialTransport(coarse, S, U=U, Q=Q, omega=om, source=0.4, both_ways=True),
                 nutation, 1.5, 0.5 / (n - 1))
        ex = delayed_moments(S, 1.5, nutation, U=U, Q=Q, S_c=0.4, I1=s.I1, I2=s.I2,
                             omega=om, both_ways=True)
        errs.append(rel_moment_error(tr, ex))
    rate = fitted_order(1.0 / (ns - 1), errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)


def test_uniform_growth_material_speed_and_dilution(coarse):
    """``gamma = 1 + c t``: the tip signal reaches ``S`` along ``dS/dt = -U/gamma`` and
    is diluted by ``gamma(t0)/gamma(t)`` (analytical_axial.uniform_growth_amplitude);
    second order with ``dt ~ h``. Without the dilution the error stays O(c tau)."""
    s = coarse.section
    c, T = 0.5, 2.0
    ns = np.array([51, 101, 201, 401])
    errs = []
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        tr = run(AxialTransport(coarse, S, U=U, Q=Q, source=1.0), nutation, T,
                 0.5 / (n - 1), gamma=lambda t: 1.0 + c * t)
        t0, amp = uniform_growth_amplitude(S, T, U=U, Q=Q, L=1.0, c=c)
        a1, a2 = nutation(t0)
        ex = np.stack([a1 * amp * s.I2, a2 * amp * s.I1], axis=1)
        errs.append(rel_moment_error(tr, ex))
    rate = fitted_order(1.0 / (ns - 1), errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)
    S = np.linspace(0.0, 1.0, 201)
    tr = run(AxialTransport(coarse, S, U=U, Q=Q, source=1.0, dilution=False), nutation, T,
             0.5 / 200, gamma=lambda t: 1.0 + c * t)
    t0, amp = uniform_growth_amplitude(S, T, U=U, Q=Q, L=1.0, c=c)
    a1, a2 = nutation(t0)
    ex = np.stack([a1 * amp * s.I2, a2 * amp * s.I1], axis=1)
    assert rel_moment_error(tr, ex) > 100 * errs[2]  # dilution is not a small effect here


def test_production_gives_the_mean_of_eq41(coarse):
    """SI Eqs. 40-41: a ring source ``C_in`` and a central sink ``C_out`` per section:
    ``int A = (dC/Q)(1 - exp(-Q (L - S)/U))`` with ``dC = C_in - C_out`` at ``D = 0``
    (the tip data has no mean); second order in ``h``."""
    s = coarse.section
    C_in, C_out = 3.0, 1.0
    b = C_in * s.ring_load(0.5 * A) - C_out * s.point_load()
    ns = np.array([26, 51, 101, 201])
    errs = []
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        tr = AxialTransport(coarse, S, U=U, Q=Q, source=1.0, production=b)
        tr.steady(tr.profile(0.0, 1.0))
        ex = (C_in - C_out) / Q * (1.0 - np.exp(-Q * (1 - S) / U))
        errs.append(np.abs(tr.moments()[:, 0] - ex).max() / (C_in - C_out))
    rate = fitted_order(1.0 / (ns - 1), errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)


# --------------------------------------------------------------------------- D > 0


@pytest.mark.parametrize("D", [1e-5, 1e-4, 1e-3])
def test_section_diffusion_flattens_the_profile_as_the_bessel_series(D):
    """Steady state with ``D_section = D``, tip data ``x1``: ``int x1 A / I2 =
    sum_n w_n exp(-(Q + D (j_n/a)^2)(L - S)/U)`` (analytical_axial.bessel_moment_ratio).
    Section refined (``h = a/4, a/8, a/16``; axial error ~2e-7 at 401 nodes): second order
    (P1 eigenvalues and the polygon). And the moment falls below ``exp(-Q (L-S)/U)``."""
    S = np.linspace(0.0, 1.0, 401)
    xi = 1.0 - S
    exact = bessel_moment_ratio(xi, a=A, U=U, Q=Q, D_section=D)
    hs = A / np.array([4.0, 8.0, 16.0])
    errs = []
    for h in hs:
        m = section_modes(disk(A, h), tol=1e-10)
        tr = AxialTransport(m, S, U=U, Q=Q, D_section=D, source=1.0)
        tr.steady(tr.profile(1.0, 0.0))
        ratio = tr.moments()[:, 1] / m.section.I2
        errs.append(np.abs(ratio - exact).max())
    rate = fitted_order(hs, errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)
    assert np.all(ratio[:-1] < np.exp(-Q * xi[:-1] / U))  # flattened: faster decay
    # the first pair (98.7 % of the weight) bounds it from below, with its discrete
    # eigenvalue (P1 eigenvalues lie above the exact ones)
    lam1 = m.eigenvalues[1]
    assert np.all(ratio[:-1] > 0.98 * np.exp(-(Q + D * lam1) * xi[:-1] / U))


def test_axial_and_section_diffusion_with_outflow():
    """``D_axial = D_section = D``: each Bessel mode follows the finite-domain profile with
    the outflow condition ``c'(0) = 0`` at the base (analytical_axial.steady_mode_profile);
    SUPG at intermediate Peclet numbers, refined in ``S`` (section fine and fixed)."""
    D = 2e-3
    m = section_modes(disk(A, A / 12), tol=1e-10)
    ns = np.array([101, 201, 401, 801])
    errs = []
    for n in ns:
        S = np.linspace(0.0, 1.0, n)
        tr = AxialTransport(m, S, U=U, Q=Q, D_axial=D, D_section=D, source=1.0)
        tr.steady(tr.profile(1.0, 0.0))
        # exact for the *discrete* section modes (their eigenvalues), so that only the
        # axial error remains
        lam = m.eigenvalues
        p = m.moment_matrix[:, 1]
        ex = sum(pk**2 * steady_mode_profile(1 - S, Q + D * lk, U=U, D_axial=D, length=1.0)
                 for pk, lk in zip(p, lam, strict=True))
        errs.append(np.abs(tr.moments()[:, 1] - ex).max() / m.section.I2)
    rate = fitted_order(1.0 / (ns - 1), errs)
    assert abs(rate - 2.0) < RATE_TOL, (rate, errs)


# --------------------------------------------------------------------------- identities


@pytest.mark.parametrize("scheme", ["cn", "trbdf2"])
def test_steady_state_is_a_fixed_point(scheme):
    """With constant data and no growth, a step from :meth:`steady` changes nothing: the
    FEM and the closed form start identically and stay so under constant history."""
    m = section_modes(disk(A, A / 4), tol=1e-8)
    S = axial_grid(np.linspace(0, 1, 21), 2)
    tr = AxialTransport(m, S, U=U, Q=Q, D_axial=1e-3, D_section=1e-4, omega=3.0,
                        source=0.6, both_ways=True, scheme=scheme)
    p = tr.profile(0.3, -0.8)
    tr.steady(p)
    before = tr.state
    for _ in range(5):
        tr.step(0.05, p)
    assert np.abs(tr.state - before).max() < ROUND_OFF * np.abs(before).max()


def test_provisional_step_and_commit():
    """``commit=False`` returns the state at ``t + dt`` without changing the current one;
    :meth:`commit` accepts it, equal to a committed step."""
    m = section_modes(disk(A, A / 4), tol=1e-8)
    S = np.linspace(0, 1, 41)
    kw = dict(U=U, Q=Q, D_section=1e-4, source=1.0)
    a, b = AxialTransport(m, S, **kw), AxialTransport(m, S, **kw)
    for tr in (a, b):
        tr.steady(tr.profile(1.0, 0.0))
    p = a.profile(0.0, 1.0)
    s0 = a.state
    prov = a.step(0.1, p, commit=False)
    assert np.array_equal(a.state, s0) and a.t == 0.0
    b.step(0.1, p)
    assert np.abs(prov - b.state).max() < ROUND_OFF * np.abs(s0).max()
    Sq = np.linspace(0, 1, 7)
    assert np.allclose(a.coefficients(Sq, prov), b.coefficients(Sq), rtol=0, atol=1e-14)
    a.commit()
    assert a.t == 0.1 and np.array_equal(a.state, b.state)
    with pytest.raises(TissueError):
        a.commit()


@pytest.mark.parametrize("omega", [0.0, 2.0])
def test_provisional_coefficients_at_points_are_those_of_the_state(omega):
    """``step(commit=False, at=S_q)`` gives the provisional state's coefficients at
    ``S_q`` without the whole ``(n_ax, K)`` state first: bitwise what ``coefficients(S_q,
    state)`` makes of the returned state, at grid nodes (a refined grid's rod nodes) and
    between them, with and without the rotating flux (complex eigen-coordinates)."""
    m = section_modes(disk(A, A / 4), tol=1e-8)
    S = np.linspace(0, 1, 21)
    kw = dict(U=U, Q=Q, D_section=1e-4, omega=omega, source=0.5, both_ways=True,
              scheme="trbdf2")
    a, b = (AxialTransport(m, axial_grid(S, 2), **kw) for _ in range(2))
    for tr in (a, b):
        tr.steady(tr.profile(1.0, 0.0))
    p = a.profile(0.3, 1.0)
    for Sq in (S, np.linspace(0, 1, 8)):
        at = a.step(0.1, p, gamma=np.full(S.size, 1.01), gamma_S=S, commit=False, at=Sq)
        state = b.step(0.1, p, gamma=np.full(S.size, 1.01), gamma_S=S, commit=False)
        assert np.array_equal(at, b.coefficients(Sq, state))


def _tensor_system(tr, m, D_s, omega):
    """The tensor-product P1 x P1 system the modal method diagonalises, assembled
    directly: unknowns ``X[j, i]`` (axial node j, section node i), ``(P_ax (x) M) X' +
    (A_ax (x) M + P_ax (x) (Q M + D_s K + omega R)) X = 0``."""
    P, Aax = tr._element_tris(tr.gamma)

    def tri(T):
        return sp.diags([T.l, T.d, T.u], [-1, 0, 1])

    ops = m.operators
    L_sec = tr.Q * ops.M + D_s * ops.K + omega * ops.R
    E = sp.kron(tri(P), ops.M)
    Aop = sp.kron(tri(Aax), ops.M) + sp.kron(tri(P), L_sec)
    return E.tocsr(), Aop.tocsr()


def test_all_modes_equal_the_tensor_product_fem():
    """With all modes the modal method is the tensor-product discretisation, diagonalised:
    CN steps of the directly assembled Kronecker system (sparse LU) agree to round-off."""
    m = section_modes(disk(A, A / 2.5), tol=None)
    s = m.section
    S = np.linspace(0.0, 1.0, 13)
    D_s, D_a, om = 3e-4, 2e-3, 2.5
    tr = AxialTransport(m, S, U=U, Q=Q, D_axial=D_a, D_section=D_s, omega=om, source=0.5,
                        both_ways=True)
    E, Aop = _tensor_system(tr, m, D_s, om)
    n_sec, js = s.n_dofs, tr._js
    fixed = np.zeros(S.size * n_sec, dtype=bool)
    fixed[js * n_sec:(js + 1) * n_sec] = True
    free = ~fixed
    # steady
    x = np.zeros(S.size * n_sec)
    x[fixed] = 0.7 * s.x1 - 0.2 * s.x2
    x[free] = spla.spsolve(Aop[free][:, free].tocsc(), -(Aop[free][:, fixed] @ x[fixed]))
    tr.steady(tr.profile(0.7, -0.2))
    X = x.reshape(S.size, n_sec)
    scale = np.abs(X).max()
    assert np.abs(tr.field(S) - X).max() < 1e-9 * scale
    dt = 0.05
    L = (E + 0.5 * dt * Aop).tocsr()
    R = (E - 0.5 * dt * Aop).tocsr()
    lu = spla.splu(L[free][:, free].tocsc())
    for k in range(1, 5):
        a1, a2 = math.cos(k * 0.3), math.sin(k * 0.3)
        new = np.zeros_like(x)
        new[fixed] = a1 * s.x1 + a2 * s.x2
        new[free] = lu.solve(R[free] @ x - L[free][:, fixed] @ new[fixed])
        x = new
        tr.step(dt, tr.profile(a1, a2))
    assert np.abs(tr.field(S) - x.reshape(S.size, n_sec)).max() < 1e-9 * scale


def test_coefficients_interpolate_and_the_source_is_inserted(coarse):
    """The rod's nodes on a refined grid: coefficients at shared nodes are the nodal state;
    a source off the grid becomes a node; moments = coefficients @ moment_matrix."""
    S_rod = np.linspace(0, 1, 11)
    S = axial_grid(S_rod, 4)
    assert S.size == 41 and np.allclose(S[::4], S_rod)
    tr = AxialTransport(coarse, S, U=U, Q=Q, source=0.537, both_ways=True)
    assert tr.n_ax == 42 and np.isclose(tr.S[tr._js], 0.537)
    tr.steady(tr.profile(1.0, 0.5))
    c = tr.coefficients(tr.S)
    assert np.abs(c - tr.state).max() < 1e-15
    mid = 0.5 * (tr.S[3] + tr.S[4])
    assert np.allclose(tr.coefficients([mid])[0], 0.5 * (tr.state[3] + tr.state[4]))
    assert np.allclose(tr.moments(S_rod), tr.coefficients(S_rod) @ coarse.moment_matrix)
    assert tr.fields.shape == (coarse.K, coarse.section.n_dofs)


def test_factorisation_is_reused_until_dt_or_gamma_changes(coarse):
    """One LU for the steady state, one for a fixed ``(dt, gamma)``; new ones only when
    either changes."""
    tr = AxialTransport(coarse, np.linspace(0, 1, 21), U=U, Q=Q, source=1.0)
    p = tr.profile(0.0, 1.0)
    tr.steady(p)
    for _ in range(10):
        tr.step(0.01, p)
    assert tr.n_factorisations == 2
    tr.step(0.02, p)
    assert tr.n_factorisations == 3
    tr.step(0.02, p, gamma=1.1)
    assert tr.n_factorisations == 4


@pytest.mark.parametrize("kwargs, key", [
    ({"U": 0.0}, "U"), ({"Q": -1.0}, "Q"), ({"source": 1.5}, "source"),
    ({"source": 0.0}, "source"), ({"scheme": "rk4"}, "scheme"),
    ({"gamma": -1.0}, "gamma"), ({"production": np.ones(3)}, "production"),
])
def test_bad_input_is_refused_naming_the_key(coarse, kwargs, key):
    args = dict(U=U, Q=Q, source=1.0)
    args.update(kwargs)
    with pytest.raises(TissueError) as err:
        AxialTransport(coarse, np.linspace(0, 1, 11), **args)
    assert err.value.key == key


def test_bad_step_input_is_refused(coarse):
    tr = AxialTransport(coarse, np.linspace(0, 1, 11), U=U, Q=Q, source=1.0)
    tr.steady(tr.profile(1.0, 0.0))
    with pytest.raises(TissueError, match="profile_coeffs"):
        tr.step(0.1, np.zeros(2))
    with pytest.raises(TissueError, match="dt"):
        tr.step(0.0, tr.profile(1.0, 0.0))
    with pytest.raises(TissueError, match="gamma"):
        tr.step(0.1, tr.profile(1.0, 0.0), gamma=np.ones(3))
