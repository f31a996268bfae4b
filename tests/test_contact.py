"""Obstacles and frictionless point contact (SI Sec. 6, Eq. 51; the pole of SI Sec. 8F-G).

Frames (columns d1, d2, d3, right-handed):
- ``UP``: d3 = e_y, d1 = e_x, d2 = -e_z: a rod in the x-y plane of the canopy problem
  (SI Sec. 6, gravity -e_y), bending towards +x with ``u2 > 0``.
- ``ALONG_X``: d3 = e_x, d1 = e_z, d2 = -e_y: a horizontal rod, for the vertical pole.
"""

import numpy as np
import pytest

from rod import (
    ContactError,
    Corner,
    Equilibrium,
    EquilibriumError,
    FrameIntegrator,
    Pole,
    clearance,
    proximity,
)
from rod._hermite import point_at
from tropism.analytical.laws import helix
from tropism.analytical.rod import (
    point_load_for_deflection,
    point_load_tip_deflection,
    point_loads_for_deflections,
    propped_cantilever,
)

UP = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
ALONG_X = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
GRAVITY_Y = (0.0, -1.0, 0.0)


def _fit(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


def _straight(n, L, base_R, base_r=(0.0, 0.0, 0.0)):
    S = np.linspace(0, L, n)
    return S, FrameIntegrator(S)(np.zeros((n, 3)), 1.0, base_R=base_R, base_r=base_r)


# -- geometry -----------------------------------------------------------------------------

def test_corner_signed_distance():
    c = Corner((1.0, 1.2, 0.0))
    pts = np.array([[0.5, 1.5, 0.0], [0.9, 1.25, 3.0], [1.3, 1.6, 0.0], [0.2, 1.0, 0.0],
                    [1.3, 0.8, 0.0]])
    # inside: minus the depth below the nearer face; outside: distance to the region
    expected = [-0.3, -0.05, 0.3, 0.2, 0.5]
    assert np.allclose(c.node_gaps(pts), expected, atol=1e-14)


def test_corner_proximity_of_straight_rods():
    """Vertical rods at x = 1 +- 0.05: clearance +0.05 (closest to the edge at y = 1.2,
    S = 1.2) and penetration -0.05. A coarse rod cutting the corner between two nodes
    (both outside) is still seen: its chord passes 0.05/sqrt(2) inside the corner."""
    c = Corner((1.0, 1.2, 0.0))
    for x0, gap in ((1.05, 0.05), (0.95, -0.05)):
        S, shape = _straight(41, 2.0, UP, (x0, 0.0, 0.0))
        pr = c.proximity(shape)
        assert abs(pr.gap - gap) < 1e-12
        assert abs(pr.S - 1.2) < 1e-9
    # a straight 3-segment rod along t = (1, 1)/sqrt(2) whose chord passes e = 0.05
    # inside the corner, with nodes 0.2 either side of the foot point: all outside
    e, t = 0.05, np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    b = np.array([-1.0, 1.0, 0.0]) / np.sqrt(2)  # bisector, into the region
    R = np.column_stack([[t[1], -t[0], 0.0], [0.0, 0.0, -1.0], t])
    r0 = np.array([1.0, 1.2, 0.0]) + e * b - 0.6 * t
    S, shape = _straight(4, 1.2, R, r0)
    assert c.node_gaps(shape.r).min() > 0
    pr = c.proximity(shape)
    assert abs(pr.gap + e) < 1e-12 and pr.feature_gap == pr.gap
    assert abs(pr.S - 0.6) < 1e-9


def test_pole_proximity_gap_and_contact_angle():
    """A horizontal rod along x at y = 0 and a pole at (0.6, D): gap = D - (a + c);
    the direction to the pole is +e_y = -d2, so psi = -pi/2."""
    a, c, D = 0.02, 0.05, 0.2
    S, shape = _straight(31, 1.0, ALONG_X)
    pr = Pole((0.6, D, 0.0), c).proximity(shape, 1.0, a)
    assert abs(pr.gap - (D - a - c)) < 1e-12
    assert abs(pr.S - 0.6) < 1e-9
    assert abs(pr.psi + np.pi / 2) < 1e-9
    both = proximity(shape, [Pole((0.6, D, 0.0), c), Corner((2.0, 0.5, 0.0))], 1.0, a)
    assert len(both) == 2 and both[0].gap == pr.gap


@pytest.mark.parametrize("ob", [Corner((1.0, 1.2, 0.0)), Pole((0.3, -0.2, 0.0), 0.05)])
def test_contact_conditions_and_normal_derivatives(ob, rng):
    """The analytic derivatives of the contact conditions and normal against central
    differences (step 1e-6: truncation ~1e-12, round-off ~1e-10)."""
    r = np.array([0.9, 1.1, 0.1])
    d3 = rng.normal(size=3)
    d3 /= np.linalg.norm(d3)
    eps = 1e-6
    _, Dr, Dd = ob.constraint(r, d3, 0.02)
    _, Nr, Nd = ob.direction(r, d3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        assert np.allclose((ob.constraint(r + e, d3, 0.02)[0]
                            - ob.constraint(r - e, d3, 0.02)[0]) / (2 * eps), Dr[:, k],
                           atol=1e-8)
        assert np.allclose((ob.constraint(r, d3 + e, 0.02)[0]
                            - ob.constraint(r, d3 - e, 0.02)[0]) / (2 * eps), Dd[:, k],
                           atol=1e-8)
        assert np.allclose((ob.direction(r + e, d3)[0] - ob.direction(r - e, d3)[0])
                           / (2 * eps), Nr[:, k], atol=1e-8)
        assert np.allclose((ob.direction(r, d3 + e)[0] - ob.direction(r, d3 - e)[0])
                           / (2 * eps), Nd[:, k], atol=1e-8)


def test_a_rod_along_the_corner_edge_has_no_contact_normal():
    with pytest.raises(ContactError, match="tangent to the corner edge"):
        Corner().direction(np.array([1.0, 1.2, 0.0]), np.array([0.0, 0.0, 1.0]))


def test_hermite_point_is_fourth_order_on_a_helix():
    u = np.array([1.5, -0.5, 0.8])
    errs, ns = [], np.array([11, 21, 41, 81])
    for n in ns:
        S = np.linspace(0, 1, n)
        shape = FrameIntegrator(S)(np.tile(u, (n, 1)), 1.2)
        Sq = np.linspace(0.013, 0.987, 37)
        exact, _ = helix(Sq, u, 1.2)
        errs.append(max(np.abs(point_at(shape, np.full(n, 1.2), s)[2] - e).max()
                        for s, e in zip(Sq, exact, strict=True)))
    assert abs(-_fit(ns - 1.0, errs) - 4.0) < 0.2


# -- mechanics ----------------------------------------------------------------------------

def _pushed_by_corner(eq, delta, a, G=0.0, guess=None):
    """A vertical rod (G = 0 or weight along its axis) and the corner at (delta, a):
    the region x <= delta, y >= a pushes the rod sideways by delta at height a."""
    n = eq.n
    return eq.solve(np.zeros((n, 3)), 1.0, G, GRAVITY_Y, UP,
                    obstacles=[Corner((delta, a, 0.0))], guess=guess)


def test_cantilever_pushed_by_the_corner_matches_beam_theory():
    """Linear beam theory: the force that deflects a cantilever by delta at a is
    P = 3 delta / a^3 (EI = 1), the tip deflection P a^2 (3L - a) / 6. The geometric
    nonlinearity is O(delta^2) relative (fitted order 2 +- 0.2), 1e-4 at delta = 0.005;
    S_c -> a. The reaction is normal to the rod, pushes away from the region, and
    r(S_c) = p to the Newton tolerance."""
    n, a = 201, 0.6
    eq = Equilibrium(np.linspace(0, 1, n))
    deltas = np.array([0.04, 0.02, 0.01, 0.005])
    err_f, err_tip = [], []
    for delta in deltas:
        st = _pushed_by_corner(eq, delta, a)
        c = st.contact
        assert c is not None and c.obstacle == 0 and c.force > 0
        P = point_load_for_deflection(delta, a)
        err_f.append(abs(c.force / P - 1))
        err_tip.append(abs(st.shape.r[-1, 0] / point_load_tip_deflection(P, a, 1.0) - 1))
        assert abs(c.S - a) < 2 * delta**2  # shortening ~ (3 delta / 2 a)^2 a / 5
        assert np.abs(c.point - [delta, a, 0.0]).max() < 1e-10
        d3 = point_at(st.shape, np.ones(n), c.S)[3]
        assert abs(c.direction @ d3) < 1e-9
        assert c.direction @ np.array([-1.0, 1.0, 0.0]) < 0
        assert abs(c.direction[0] - 1.0) < 2 * delta  # ~ +e_x, tilted by the slope
    assert abs(_fit(deltas, err_f) - 2.0) < 0.2
    assert abs(_fit(deltas, err_tip) - 2.0) < 0.2
    assert err_f[-1] < 2e-4


def test_force_jump_and_moment_at_the_contact_point():
    """n jumps by -f_c nu across S_c (SI Eq. 51) and m is continuous, zero beyond
    S_c (no load there when G = 0)."""
    n, a = 101, 0.55
    eq = Equilibrium(np.linspace(0, 1, n))
    st = _pushed_by_corner(eq, 0.02, a)
    c = st.contact
    before = eq.S < c.S
    assert np.allclose(st.n[before], c.force * c.direction, atol=1e-14)
    assert not st.n[~before].any()
    assert np.abs(st.m[~before]).max() < 1e-14
    assert np.allclose(st.m[0], np.cross(c.point - st.shape.r[0], c.force * c.direction),
                       atol=1e-12)


def test_quasi_static_release_when_the_force_would_turn_adhesive():
    """The corner withdraws from delta = 0.03 to -0.01 under a small axial weight: the
    contact is kept (f_c > 0, decreasing) while delta > 0 and released when it would
    need a pulling force; every warm-started step takes at most 4 iterations."""
    n, a = 201, 0.6
    eq = Equilibrium(np.linspace(0, 1, n))
    st, forces = None, []
    for delta in np.linspace(0.03, -0.01, 17):
        st = _pushed_by_corner(eq, delta, a, G=0.1, guess=st)
        if delta > 1e-12:
            assert st.contact is not None
            forces.append(st.contact.force)
        elif delta < -1e-12:
            assert st.contact is None
            assert st.proximity[0].gap > 0
            assert abs(st.shape.r[:, 0]).max() < 1e-12
        if delta < 0.03:
            assert st.iterations <= 4
    assert np.all(np.diff(forces) < 0) and forces[-1] > 0


def test_first_contact_exactly_when_the_free_rod_would_penetrate():
    """Canopy-like (SI Sec. 6): a rod of length 2 curving towards +x (uhat2 = kappa)
    under G = 0.05, the corner at (1, 1.2). As kappa decreases the free rod first
    passes right of the corner, then would cut through it: contact is made exactly when
    the free solution penetrates, at a pushing force, with r(S_c) = p to the solver's
    tolerance on contact conditions, tol L = 2e-10 (Equilibrium's default tol = 1e-10:
    a warm step converges in two iterations, to ~1.2e-10)."""
    n = 161
    S = np.linspace(0, 2, n)
    eq = Equilibrium(S)
    corner = Corner((1.0, 1.2, 0.0))
    st = None
    touched = 0
    for kappa in np.linspace(0.86, 0.74, 25):
        uhat = np.zeros((n, 3))
        uhat[:, 1] = kappa
        free = eq.solve(uhat, 1.0, 0.05, GRAVITY_Y, UP)
        gap = corner.proximity(free.shape).gap
        st = eq.solve(uhat, 1.0, 0.05, GRAVITY_Y, UP, obstacles=[corner], guess=st)
        if gap > 1e-9:
            assert st.contact is None
            assert np.abs(st.u - free.u).max() < 1e-9
        elif gap < -1e-9:
            touched += 1
            c = st.contact
            assert c is not None and c.force > 0
            assert np.abs(c.point - corner.point).max() < eq.tol * eq.length
    assert 5 <= touched <= 20  # both regimes were visited


def test_cantilever_pushed_by_a_pole():
    """A horizontal rod of radius a pushed sideways by a vertical pole of radius c. The
    reaction is along the offset from the axis, at the point of closest approach, and
    linear theory holds at the actual contact point (x_c, w_c): f = 3 w_c / x_c^3 to
    O(delta^2) (fitted +- 0.25). (Against the pole's nominal position the force is off
    at O(delta): the contact point slides by (a + c) times the slope.)"""
    n, x0, a, c = 201, 0.7, 0.02, 0.05
    eq = Equilibrium(np.linspace(0, 1, n), radius=a)
    deltas = np.array([0.02, 0.01, 0.005])
    errs = []
    for delta in deltas:
        pole = Pole((x0, -(a + c - delta), 0.0), c)
        st = eq.solve(np.zeros((n, 3)), 1.0, 0.0, (0.0, 0.0, -1.0), ALONG_X, obstacles=[pole])
        ct = st.contact
        assert ct is not None and ct.force > 0
        xc, wc = ct.point[0], ct.point[1]  # pushed towards +y
        errs.append(abs(ct.force / point_load_for_deflection(wc, xc) - 1))
        dist = np.hypot(ct.point[0] - x0, ct.point[1] - pole.point[1])
        assert abs(dist - (a + c)) < 1e-10
        assert abs(ct.direction @ point_at(st.shape, np.ones(n), ct.S)[3]) < 1e-9
        assert abs(ct.psi - np.pi / 2) < 0.1  # the pole is on the -e_y = d2 side
    assert abs(_fit(deltas, errs) - 2.0) < 0.25
    assert errs[-1] < 1e-4


def test_penetration_through_a_face_is_refused():
    """A vertical rod under the canopy at x = 0.5 whose tip just reaches y = 1.21 goes
    through the underside 0.5 away from the corner: not a corner contact (SI Sec. 6),
    and said so, rather than jumping to a rod bent around the corner."""
    n = 61
    eq = Equilibrium(np.linspace(0, 1.21, n))
    corner = Corner((1.0, 1.2, 0.0))
    free = eq.solve(np.zeros((n, 3)), 1.0, 0.05, GRAVITY_Y, UP, (0.5, 0.0, 0.0))
    pr = corner.proximity(free.shape)
    assert abs(pr.gap + 0.01) < 1e-6 and abs(pr.feature_gap - 0.5) < 1e-6
    with pytest.raises(ContactError, match="face contact"):
        eq.solve(np.zeros((n, 3)), 1.0, 0.05, GRAVITY_Y, UP, (0.5, 0.0, 0.0),
                 obstacles=[corner])


def test_two_poles_pressing_on_opposite_sides_against_beam_theory():
    """Two poles push a horizontal cantilever in opposite directions (+y at x = 0.5, -y at
    x = 0.8; the straight rod would penetrate them by 0.01 eps and 0.005 eps), both
    contacts at once. At the actual contact points (x_k, w_k), linear beam theory gives
    the forces from the cantilever's flexibility (superposition of
    G(x, xi) = x^2 (3 xi - x)/6): sum_k G(x_i, x_k) P_k = w_i. The geometric correction is
    O(w'^2) relative: fitted order 2 +- 0.2 in eps, 5e-3 at eps = 1 (slopes ~0.04). The
    discretisation error of a point load between nodes (the curvature kinks there: O(h^2),
    ~3e-5 relative at 321 nodes, 1e-4 at 161) stays below the smallest correction
    (3e-4 at eps = 1/4). Both contacts compressive, at distance a + c from their axes."""
    n = 321
    eq = Equilibrium(np.linspace(0, 1, n), radius=0.02)
    eps = np.array([1.0, 0.5, 0.25])
    errs = []
    for e in eps:
        poles = [Pole((0.5, -(0.07 - 0.01 * e), 0.0), 0.05),
                 Pole((0.8, 0.07 - 0.005 * e, 0.0), 0.05)]
        st = eq.solve(np.zeros((n, 3)), 1.0, 0.0, (0.0, 0.0, -1.0), ALONG_X, obstacles=poles)
        c0, c1 = st.contacts
        assert c0.count == 1 and c1.count == 1 and c0.force[0] > 0 and c1.force[0] > 0
        x = np.array([c0.point[0, 0], c1.point[0, 0]])
        w = np.array([c0.point[0, 1], c1.point[0, 1]])
        P = point_loads_for_deflections(x, w)
        errs.append(np.abs(np.array([c0.total[1], c1.total[1]]) / P - 1).max())
        for cs, pole in zip(st.contacts, poles, strict=True):
            assert abs(np.hypot(*(cs.point[0, :2] - pole.point[:2])) - 0.07) < 1e-10
        assert st.gap >= -eq.gap_tol
    assert abs(_fit(eps, errs) - 2.0) < 0.2
    assert errs[0] < 6e-3


# -- distributed contact, faces, robustness -----------------------------------------------

def test_propped_cantilever_with_a_tip_load_against_euler_bernoulli():
    """A horizontal cantilever (L = 1, EI = 1) pushed by a tip load P e_y against a pole
    that just touches it at x = 0.6 (radius 0.05, stem radius 0.02). Linear beam theory
    at the actual contact point (x_c, w_c) (analytical_rod.propped_cantilever):
    R = 3 (P x_c^2 (3L - x_c)/6 - w_c)/x_c^3, w_L = P L^3/3 - R x_c^2 (3L - x_c)/6.
    The prop's reaction is a sliding point contact: its geometric error is O(w'^2)
    (fitted order 2 +- 0.2 in P at 321 nodes, 2.5e-5 at P = 0.08). The tip deflection
    converges to the geometrically exact one at O(h^2), the curvature kinking at the
    point load between nodes (fitted 2 +- 0.2 on the differences between 81, 161, 321
    and 641 nodes, P = 0.02)."""
    a, c, xp = 0.02, 0.05, 0.6
    pole = Pole((xp, a + c, 0.0), c)

    def solve(n, P):
        eq = Equilibrium(np.linspace(0, 1, n), radius=a)
        st = eq.solve(np.zeros((n, 3)), 1.0, 0.0, (0.0, 0.0, -1.0), ALONG_X, obstacles=[pole],
                      tip_force=(0.0, P, 0.0))
        cs = st.contacts[0]
        assert cs.count == 1 and cs.nodes[0] == -1 and cs.force[0] > 0
        assert st.gap >= -eq.gap_tol
        return st, cs

    Ps = np.array([0.08, 0.04, 0.02, 0.01])
    errs = []
    for P in Ps:
        st, cs = solve(321, P)
        xc, wc = cs.point[0, 0], cs.point[0, 1]
        R, _ = propped_cantilever(P, xc, wc)
        errs.append(abs(-cs.total[1] / R - 1))
        assert abs(np.hypot(xc - xp, wc - (a + c)) - (a + c)) < 1e-10
    assert abs(_fit(Ps, errs) - 2.0) < 0.2 and errs[0] < 3e-5
    ns = np.array([81, 161, 321, 641])
    tip = np.array([solve(n, 0.02)[0].shape.r[-1, 1] for n in ns])
    assert abs(-_fit(ns[:-1] - 1.0, np.abs(np.diff(tip))) - 2.0) < 0.2


def test_heavy_rod_lies_flat_on_a_face():
    """A heavy rod (G = 10) clamped horizontally on the top face of a block (the region
    x <= 5, y <= 0; gravity -e_y), loaded from G = 0.01 (warm-started). Exact: it lies
    flat, u = 0, the face carrying the weight node by node, lambda_j = G h (G h/2 at the
    tip: the trapezoid weights, for which the nodal moments cancel the weight's exactly),
    the clamp the rest: total G (L - h/2). Checked to the level of the contact compliance
    (rod._newton: each node sinks by eps lambda ~ 1e-11, which bends the rod by ~1e-7 and
    shifts the nodal forces near the clamp and the tip by up to 1e-4 relative, measured
    3.4e-5; 1e-7 away from the ends, measured 1e-8)."""
    XY = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    table = Corner((5.0, 0.0, 0.0), signs=(-1.0, -1.0), faces=True)
    n, G = 41, 10.0
    eq = Equilibrium(np.linspace(0, 1, n))
    st = None
    for g in np.geomspace(0.01, G, 12):
        st = eq.solve(np.zeros((n, 3)), 1.0, g, GRAVITY_Y, XY, obstacles=[table], guess=st)
        assert st.gap >= -eq.gap_tol
    cs = st.contacts[0]
    assert np.array_equal(cs.active_nodes, np.arange(1, n))
    assert np.all(cs.feature == 2) and np.allclose(cs.direction, [0.0, 1.0, 0.0])
    w = np.full(n - 1, eq.h)
    w[-1] *= 0.5
    rel = np.abs(cs.force / (G * w) - 1)
    assert rel.max() < 1e-4 and rel[8:-8].max() < 1e-7
    assert np.abs(st.u).max() < 1e-7 * G
    assert abs(cs.total[1] / (G * (1 - eq.h / 2)) - 1) < 1e-6


def test_end_on_push_into_a_solid_face_is_refused_with_the_reason():
    """With the block's faces solid, the vertical rod whose tip reaches 0.01 into the
    underside (see the test above) would have to buckle sideways: a perfectly straight
    rod pressed end-on has no preferred side, and the contact tangent is singular there.
    A clear EquilibriumError naming it, not a traceback."""
    n = 61
    eq = Equilibrium(np.linspace(0, 1.21, n))
    corner = Corner((1.0, 1.2, 0.0), faces=True)
    with pytest.raises(EquilibriumError, match="end-on"):
        eq.solve(np.zeros((n, 3)), 1.0, 0.05, GRAVITY_Y, UP, (0.5, 0.0, 0.0),
                 obstacles=[corner])


def test_clearance_covers_any_pole_axis_finite_poles_and_the_faces():
    """clearance = min over obstacles and nodes (and Hermite points) of the signed gap:
    a straight rod along e_x at height 0.3 next to an oblique pole, a finite pole (a
    capsule: beyond its end the distance is to the end point), the block's face."""
    S, shape = _straight(41, 1.0, ALONG_X, (0.0, 0.3, 0.0))
    axis = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    pole = Pole((0.5, 0.0, -0.3), 0.05, tuple(axis))  # the axis passes through (0.5,0.3,0)
    assert abs(clearance(shape, [pole], radius=0.02) + 0.07) < 1e-12
    capsule = Pole((0.5, 0.5, 0.0), 0.05, (0.0, 1.0, 0.0), length=1.0)  # from y = 0.5 up
    assert abs(capsule.node_gaps(np.array([[0.5, 0.3, 0.0]]))[0] - 0.15) < 1e-15
    assert abs(clearance(shape, [capsule], radius=0.02) - 0.13) < 1e-12
    block = Corner((2.0, 0.5, 0.0), signs=(-1.0, -1.0), faces=True)  # y <= 0.5: rod inside
    assert abs(clearance(shape, [block]) + 0.2) < 1e-12
    assert clearance(shape, []) == np.inf


def test_rod_exports_what_a_user_needs_not_the_internals():
    import rod

    for name in ("Equilibrium", "EquilibriumState", "Pole", "Corner", "ContactSet",
                 "Contact", "clearance", "proximity", "FrameIntegrator", "metrics"):
        assert name in rod.__all__ and hasattr(rod, name)
    for name in ("hat", "se3_exp", "prefix_compose", "trapezoid", "tail_quadrature",
                 "point_at"):
        assert name not in rod.__all__ and not hasattr(rod, name)


def test_discrete_kinematics_linearisation_matches_finite_differences(rng):
    """rod._kinematics linearises the nodal positions of FrameIntegrator (Magnus steps of
    order 4 and 2) in u: against central differences (step 1e-6: error ~1e-10), relative
    error below 1e-7 at 41 nodes (the left Jacobian's series, truncated at fifth order,
    errs by |xi|^6/5040 ~ 1e-9 here). Guards the contact tangent against a change of the
    integrator."""
    from rod import rotation_about
    from rod._kinematics import Kinematics

    for order in (4, 2):
        n = 41
        S = np.linspace(0, 1.3, n)
        fr = FrameIntegrator(S, order)
        u, g = 2 * rng.normal(size=(n, 3)), 1 + 0.3 * rng.random(n)
        R0, r0 = rotation_about(rng.normal(size=3), 0.7), rng.normal(size=3)
        kin = Kinematics(n, fr.h, fr.order)
        sh = fr(u, g, R0, r0)
        s0, nodes = 2, np.arange(3, n)
        G = kin.sensitivities(sh, u, g, np.arange(s0, n - 1))
        du = rng.normal(size=(n, 3))
        eps = 1e-6
        s1, sm = fr(u + eps * du, g, R0, r0), fr(u - eps * du, g, R0, r0)
        drfd = (s1.r - sm.r) / (2 * eps)
        dR = (s1.R[s0] - sm.R[s0]) / (2 * eps) @ sh.R[s0].T
        V0 = np.zeros((6, 1))
        V0[0:3, 0] = (dR[2, 1], dR[0, 2], dR[1, 0])
        V0[3:6, 0] = drfd[s0]
        lo = int(kin.index[s0].min())
        dr = kin.span_positions(G, du[lo:, :, None], lo, s0, V0, sh.r, nodes)[:, :, 0]
        assert np.abs(dr - drfd[nodes]).max() < 1e-7 * np.abs(drfd).max()


def test_a_pole_swept_past_a_rod_never_penetrates_it():
    """A pole (any axis: tilted 0.3 rad) moves across the path of a horizontal heavy
    cantilever in 30 quasi-static steps: it touches, pushes and passes. After every
    converged solve every node's gap is >= -gap_tol (1e-9), every contact force >= 0,
    the residual converged, warm steps take at most 8 iterations."""
    n = 81
    eq = Equilibrium(np.linspace(0, 1, n), radius=0.02)
    axis = (np.sin(0.3), 0.0, np.cos(0.3))
    st, touched = None, 0
    for y in np.linspace(-0.15, 0.02, 30):
        pole = Pole((0.6, y, 0.0), 0.05, axis)
        st = eq.solve(np.zeros((n, 3)), 1.0, 0.5, (0.0, 0.0, -1.0), ALONG_X, obstacles=[pole],
                      guess=st)
        assert st.gap >= -eq.gap_tol
        assert all(cs.force.min(initial=0.0) >= 0 for cs in st.contacts)
        assert st.residual < 1e-9
        touched += st.contacts[0].count > 0
        if st.contacts[0].count:
            assert st.iterations <= 8
    assert 5 <= touched <= 29


def test_random_poles_and_loads_fail_cleanly_or_not_at_all():
    """Property-style (seeded): random poles (position, radius, axis) around a rod with
    random intrinsic curvature, self-weight, tip load. Each solve either succeeds with a
    finite state that penetrates nothing (gaps >= -gap_tol, forces >= 0) or raises an
    EquilibriumError (ContactError included) with a message; never another exception,
    never a NaN."""
    rng = np.random.default_rng(7)
    n = 41
    eq = Equilibrium(np.linspace(0, 1, n), radius=0.02)
    ok = failed = 0
    for _ in range(40):
        uhat = np.zeros((n, 3))
        uhat[:, :2] = rng.normal(scale=1.0, size=2)
        axis = rng.normal(size=3)
        pole = Pole(tuple(np.array([rng.uniform(0.2, 1.0), rng.normal(scale=0.15),
                                    rng.normal(scale=0.15)])), float(rng.uniform(0.01, 0.1)),
                    tuple(axis))
        G = float(rng.choice([0.0, rng.uniform(0, 3)]))
        tip = rng.normal(scale=0.5, size=3) if rng.random() < 0.3 else None
        try:
            st = eq.solve(uhat, 1.0, G, (0.0, 0.0, -1.0), ALONG_X, obstacles=[pole],
                          tip_force=tip)
        except EquilibriumError as err:
            assert str(err) and err.reason
            failed += 1
            continue
        assert np.all(np.isfinite(st.u)) and np.isfinite(st.residual)
        assert st.gap >= -eq.gap_tol and st.contacts[0].force.min(initial=0.0) >= 0
        ok += 1
    assert ok >= 20


def test_gmres_stops_before_an_overflowing_column_reaches_lapack(capfd):
    """A product so large that the Hessenberg column overflows (a diverging iterate):
    GMRES keeps the last finite least-squares solution; LAPACK's least squares used to
    print 'On entry to DLASCL parameter number 4 had an illegal value' to stderr and
    raise."""
    from rod._krylov import _gmres

    rng = np.random.default_rng(0)
    A = rng.normal(size=(20, 20))
    with np.errstate(all="ignore"):
        y = _gmres(lambda v: 1e160 * (A @ v), rng.normal(size=20), 1e-8, 10)
    assert np.isfinite(y).all()
    assert "DLASCL" not in capfd.readouterr().err
