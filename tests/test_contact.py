"""Obstacles and frictionless point contact (SI Sec. 6, Eq. 51; the pole of SI Sec. 8F-G).

Frames (columns d1, d2, d3, right-handed):
- ``UP``: d3 = e_y, d1 = e_x, d2 = -e_z: a rod in the x-y plane of the canopy problem
  (SI Sec. 6, gravity -e_y), bending towards +x with ``u2 > 0``.
- ``ALONG_X``: d3 = e_x, d1 = e_z, d2 = -e_y: a horizontal rod, for the vertical pole.
"""

import numpy as np
import pytest

from rod import ContactError, Corner, Equilibrium, FrameIntegrator, Pole, proximity
from rod._hermite import point_at

from .analytical import helix
from .analytical_rod import (
    point_load_for_deflection,
    point_load_tip_deflection,
    point_loads_for_deflections,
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
    the free solution penetrates, at a pushing force, with r(S_c) = p."""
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
            assert np.abs(c.point - corner.point).max() < 1e-10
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
