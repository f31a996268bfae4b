"""A rod wrapped on a solid pole (SI Secs. 8F-8G): distributed contact, exact statics.

Planar set-up: the pole's axis is e_z through the origin, the centreline keeps
``rho = a + c`` from it; the rod is clamped at ``(rho, 0, 0)`` tangent to that circle
(``d3 = e_y``, ``d1 = -e_x``, ``d2 = e_z``: ``u2 > 0`` curls it towards the axis). The
helix: the same pole, the rod clamped on it at its helix angle.
"""

import numpy as np
import pytest

from rod import Equilibrium, FrameIntegrator, Pole
from tropism.analytical.rod import (
    helix_radius,
    mechanical_pole_helix_angle,
    pole_helix,
    tight_wrap,
    wrap_with_departure,
)

C, A = 0.05, 0.02
RHO = C + A
BASE_R = np.column_stack([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
BASE_r = (RHO, 0.0, 0.0)
POLE = Pole((0.0, 0.0, 0.0), C)
DOWN = (0.0, 0.0, -1.0)
# Every converged solve keeps each node's gap >= -gap_tol (1e-9, Equilibrium's default);
# nodes in contact sit at gap -eps lambda >= -gap_tol / 2 (the contact compliance).
GAP_TOL = 1e-9


def _fit(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


def _ramp(eq, uhats):
    """Quasi-static loading: each solve warm-started from the previous one."""
    st = None
    for uhat in uhats:
        st = eq.solve(uhat, 1.0, 0.0, DOWN, BASE_R, BASE_r, obstacles=[POLE], guess=st)
        assert st.gap >= -GAP_TOL
        assert st.contacts[0].force.min() >= 0.0
    return st


def _planar(n, L, k):
    uhat = np.zeros((n, 3))
    uhat[:, 1] = k
    return uhat


@pytest.mark.parametrize("n", [51, 101])
def test_tight_intrinsic_curvature_wraps_from_the_base_and_presses_with_the_tip(n):
    """uhat = k0 = 20 > 1/rho = 14.3 (the intrinsic circle, radius 0.05, fits inside the
    pole), L = 0.3. Derived in analytical_rod.tight_wrap: a load-free tail would be that
    circle, so the tip presses on the pole; the rod lies on the pole from the base over an
    arc where M = K (1/rho - k0), the tension T = K (k0 - 1/rho)/rho and the line load
    q = T/rho are constant, lifts off over an angle Delta in [pi/2, pi] (from f_1 >= 0,
    T >= 0) and touches again with its tip. Checked: the arc's nodes on the circle
    (solver tolerance), m and n.d3 on the central half of the arc against the closed
    forms (2e-5 relative: measured 9.5e-6 at 51 nodes, 1e-8 at 101), the nodal line load
    there at 101 nodes (5e-4: measured 1.8e-4; it is the second difference of the
    moment, and the arc's ends, where the point forces sit, ring over a few nodes), the
    tip in contact, the lifted nodes clear, Delta, the winding angle."""
    L = 0.3
    eq = Equilibrium(np.linspace(0, L, n), radius=A)
    k0 = 20.0
    st = _ramp(eq, [_planar(n, L, k) for k in np.linspace(1.05 / RHO, k0, 8)])
    cs = st.contacts[0]
    M, T, q = tight_wrap(1.0, k0, RHO)
    nodes = cs.active_nodes
    assert nodes[-1] == n - 1  # the tip touches
    arc = nodes[:-1]
    assert arc[0] <= 2  # from the base
    quarter = (arc[-1] - arc[0]) // 4
    mid = arc[(arc >= arc[0] + quarter) & (arc <= arc[-1] - quarter)]
    assert mid.size >= 5 and np.all(np.diff(mid) == 1)
    assert np.abs(st.m[mid, 2] / M - 1).max() < 2e-5
    assert np.abs(np.einsum("ij,ij->i", st.n[mid], st.shape.d3[mid]) / T - 1).max() < 2e-5
    if n >= 101:
        assert np.abs(cs.line_load[np.isin(cs.nodes, mid)] / q - 1).max() < 5e-4
    r = st.shape.r
    dist = np.hypot(r[:, 0], r[:, 1])
    assert np.abs(dist[nodes] - RHO).max() < GAP_TOL
    lifted = np.arange(arc[-1] + 1, n - 1)
    assert lifted.size > 3 and dist[lifted].min() > RHO
    angle = np.unwrap(np.arctan2(r[:, 1], r[:, 0]))
    delta = angle[-1] - angle[arc[-1]]
    assert np.pi / 2 <= delta <= np.pi
    assert abs(cs.winding - (angle[-1] - angle[nodes[0]])) < 1e-12


@pytest.fixture(scope="module")
def departures():
    """uhat = 1/rho + beta (S2 - S), beta = 50, S2 = 0.1513 (between nodes), L = 0.25,
    loaded by beta from 2 to 50 (warm-started), at 51 and 101 nodes."""
    out = {}
    L, S2, beta = 0.25, 0.1513, 50.0
    for n in (51, 101):
        S = np.linspace(0, L, n)
        eq = Equilibrium(S, radius=A)
        out[n] = (eq, _ramp(eq, [_planar(n, L, 1 / RHO + b * (S2 - S))
                                 for b in np.linspace(2.0, beta, 13)]))
    return out, wrap_with_departure(1.0, beta, RHO, S2, L), (L, S2, beta)


def test_wrap_leaves_the_pole_where_the_intrinsic_curvature_matches(departures):
    """analytical_rod.wrap_with_departure: the rod lies on the pole from the base to S2
    (where uhat = 1/rho) and is its intrinsic clothoid beyond: tension T = K beta
    (S2 - S)/rho and line load T/rho on the arc, a point force K beta at S2, the base
    moment -K beta S2. Checked at 51 and 101 nodes: the contact S range [h, S2] to one
    node (it ends at the node nearest S2), contiguous up to the point force (every node
    in it up to 6 nodes before its end at the pole's surface to gap_tol; the last ones
    lifted by at most 1e-6, measured 2.2e-7, where the discrete line load, vanishing
    with the continuous one at S2, meets the point force), u = uhat exactly beyond it
    (no load there), the base moment
    (1e-4 relative: the point force sits at a node), the tension on [0.2, 0.8] S2 (the
    node-scale discretisation of the line load, 1e-4 relative), the tip position vs the
    exact clothoid (1e-5). The resultant contact force converges to the exact one at
    first order (the point force's node is within h of S2): fitted 1 +- 0.2."""
    runs, ex, (L, S2, beta) = departures
    errs, hs = [], []
    for eq, st in runs.values():
        cs = st.contacts[0]
        S = eq.S
        assert cs.S[0] <= 2 * eq.h and abs(cs.S[-1] - S2) <= eq.h
        dist = np.hypot(st.shape.r[:, 0], st.shape.r[:, 1]) - RHO
        span = (S >= cs.S[0]) & (S <= cs.S[-1] - 6 * eq.h)
        assert np.abs(dist[span]).max() < GAP_TOL
        end = (S > cs.S[-1] - 6 * eq.h) & (S <= cs.S[-1])
        assert dist[end].min() >= -GAP_TOL and dist[end].max() < 1e-6
        beyond = S > cs.S[-1]
        uhat = 1 / RHO + beta * (S2 - S)
        assert np.array_equal(st.u[beyond, 1], uhat[beyond])
        assert abs(st.m[0, 2] / ex["M0"] - 1) < 1e-4
        inner = (S > 0.2 * S2) & (S < 0.8 * S2)
        T = np.einsum("ij,ij->i", st.n[inner], st.shape.d3[inner])
        assert np.abs(T / ex["tension"](S[inner]) - 1).max() < 1e-4
        assert np.linalg.norm(st.shape.r[-1, :2] - ex["tip"]) < 1e-5
        errs.append(np.linalg.norm(cs.total[:2] - ex["total"]))
        hs.append(eq.h)
    assert abs(_fit(hs, errs) - 1.0) < 0.2


def test_a_wrapped_rod_follows_a_pole_growing_tighter_in_few_iterations(departures):
    """Quasi-static: uhat grows by 0.2 % per step on the wrapped rod of 101 nodes: each
    warm-started solve takes at most 6 Newton iterations (measured 3 to 5: an active-set
    change costs one or two), the contact set's end moves by a node at most, and nothing
    penetrates."""
    runs, _, (L, S2, beta) = departures
    eq, st = runs[101]
    S = eq.S
    uhat = _planar(101, L, 1 / RHO + beta * (S2 - S))
    for k in range(1, 6):
        prev = st.contacts[0].active_nodes
        st = eq.solve(uhat * (1 + 2e-3 * k), 1.0, 0.0, DOWN, BASE_R, BASE_r, obstacles=[POLE],
                      guess=st)
        assert st.iterations <= 6 and st.gap >= -GAP_TOL
        now = st.contacts[0].active_nodes
        assert abs(now.max() - prev.max()) <= 1


def _helix_frame(phi, psi0):
    """Frame at S = 0 of the helix r = (alpha cos t, alpha sin t, s sin phi), t = s cos
    phi / alpha, with the curvature of uhat = kappa (-sin psi, cos psi, 0) along the
    binormal: d1 = cos psi0 N - sin psi0 B, d2 = sin psi0 N + cos psi0 B."""
    T = np.array([0.0, np.cos(phi), np.sin(phi)])
    N = np.array([-1.0, 0.0, 0.0])
    B = np.cross(T, N)
    return np.column_stack([np.cos(psi0) * N - np.sin(psi0) * B,
                            np.sin(psi0) * N + np.cos(psi0) * B, T])


def test_frozen_curvature_rule_is_the_pole_helix_with_the_corrected_angle():
    """SI Sec. 8F freezes the curvature at khat = cos^2 phi/(a + c), the torsion being
    omega/U (SI Eq. 60). The rod-level analogue, no pole: a rod with uhat = khat (-sin,
    cos)(psi0 + omega S/U) is the helix of curvature khat and torsion omega/U, of radius
    kappa/(kappa^2 + tau^2) (tropism.analytical.rod.pole_helix). With sin 2 phi = 2 (a + c)
    omega/U that radius is a + c, and it is coaxial with the pole when clamped on it at
    angle phi; with the SI's sin 2 phi = (a + c) omega/U it is (a + c)/(1 + 3 sin^2 phi)
    (pole dance: 0.07481 < 0.075, inside the pole). The shape by the frame integrator:
    a + c from the axis to 1e-9 (fourth-order Magnus steps of a curvature turning in the
    material frame, h = 5e-3: measured 9e-11)."""
    a, c, omega, U = 0.025, 0.05, 0.77, 1.0
    n, L = 201, 1.0
    S = np.linspace(0, L, n)
    for si, radius in ((False, a + c), (True, None)):
        phi, khat = pole_helix(a, c, omega, U, si_formula=si)
        expected = helix_radius(khat, omega / U)
        if radius is not None:
            assert abs(expected - radius) < 1e-15
        else:
            assert abs(expected - (a + c) / (1 + 3 * np.sin(phi) ** 2)) < 1e-15
        th = 0.3 + omega / U * S
        u = np.stack([-khat * np.sin(th), khat * np.cos(th), 0 * S], axis=1)
        shape = FrameIntegrator(S)(u, 1.0, _helix_frame(phi, 0.3), (a + c, 0.0, 0.0))
        if radius is not None:  # coaxial with the pole: at distance a + c from its axis
            assert np.abs(np.hypot(shape.r[:, 0], shape.r[:, 1]) - radius).max() < 1e-9
        else:  # inside the pole somewhere, by up to 2 (a + c - radius)
            assert np.hypot(shape.r[:, 0], shape.r[:, 1]).min() < a + c - 1e-4


@pytest.fixture(scope="module")
def helix_wrap():
    """The pole dance's pole (c = 0.05, a = 0.025), omega/U = 0.77, K = (1, 1, 2/3):
    a rod of length 1 clamped on the pole at the uniform mechanical helix angle, uhat's
    curvature loaded from 1.002 to 1.3 khat (warm-started), 101 nodes."""
    a, c, tau = 0.025, 0.05, 0.77
    alpha = a + c
    _, khat = pole_helix(a, c, tau, 1.0)
    K = (1.0, 1.0, 2.0 / 3.0)
    n = 101
    S = np.linspace(0, 1.0, n)
    eq = Equilibrium(S, K=K, radius=a)
    pole = Pole((0.0, 0.0, 0.0), c)
    st = None
    for k in np.linspace(1.002 * khat, 1.3 * khat, 8):
        phi = mechanical_pole_helix_angle(1.0, 2.0 / 3.0, k, tau, alpha)
        th = 0.3 + tau * S
        uhat = np.stack([-k * np.sin(th), k * np.cos(th), 0 * S], axis=1)
        st = eq.solve(uhat, 1.0, 0.0, DOWN, _helix_frame(phi, 0.3), (alpha, 0.0, 0.0),
                      obstacles=[pole], guess=st)
        assert st.gap >= -GAP_TOL
    return eq, st, uhat, alpha, phi


def test_helix_wound_on_a_coaxial_pole(helix_wrap):
    """The wound rod stays on the cylinder of radius a + c wherever it touches (solver
    tolerance), touches over most of its length (more than 80 % of the nodes), winds
    about the axis by the angle its projection sweeps (winding = the unwrapped polar
    angle between the first and last contact, exactly), and the two invariants of a
    frictionless infinite pole hold at every node with the constitutive moment
    m = R K (u - uhat): no force along the axis, n.e_z = 0, and no moment about it,
    (m + r x n).e_z = 0 (to the residual, 1e-8 here), since every contact force is
    radial."""
    eq, st, uhat, alpha, _ = helix_wrap
    cs = st.contacts[0]
    r = st.shape.r
    nodes = cs.active_nodes
    assert nodes.size > 0.8 * eq.n
    assert np.abs(np.hypot(r[nodes, 0], r[nodes, 1]) - alpha).max() < GAP_TOL
    angle = np.unwrap(np.arctan2(r[:, 1], r[:, 0]))
    k0, k1 = cs.nodes[0], cs.nodes[-1]
    assert abs(cs.winding - (angle[k1] - angle[k0])) < 1e-12 and cs.winding > 2 * np.pi
    m = np.einsum("nij,nj->ni", st.shape.R, eq.K * (st.u - uhat))
    assert np.abs(st.n[:-1, 2]).max() < 1e-8 * np.abs(st.n).max()
    torque = m[:, 2] + np.cross(r, st.n)[:, 2]
    assert np.abs(torque).max() < 1e-8 * np.abs(m).max()


def test_wound_helix_pitch_is_the_mechanical_one_not_the_kinematic_one(helix_wrap):
    """A finding of this model, kept as a check: near the clamp the wound rod keeps the
    uniform helix angle of analytical_rod.mechanical_pole_helix_angle (bending and
    twisting balanced, K3 = 2/3), 0.0306 rad for kappa_hat = 1.3 khat, within 2 %
    (measured 1.6 % over the first 0.1: the free tip's disturbance travels along the
    wrap undamped), far from the SI's kinematic angle (sin 2 phi = 2 (a + c) omega/U,
    torsion omega/U: 0.0579), which a twist-rigid rod (K3 -> inf) would take."""
    eq, st, _, alpha, phi_mech = helix_wrap
    phi_kin, _ = pole_helix(0.025, 0.05, 0.77, 1.0)
    near = eq.S <= 0.1
    phi = np.arcsin(st.shape.d3[near, 2])
    assert np.abs(phi / phi_mech - 1).max() < 0.02
    assert abs(mechanical_pole_helix_angle(1.0, 1e6, 1.3 * pole_helix(0.025, 0.05, 0.77,
                                                                     1.0)[1], 0.77, alpha)
               - phi_kin) < 1e-5
    assert phi_kin > 1.8 * phi_mech
