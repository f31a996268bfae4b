"""Steady drift across a section (SI Eq. 27 with diffusion): identities, exact solutions,
convergence, the closed form's regime and the D = 0 limit."""

import math

import numpy as np
import pytest
from skfem import Basis, ElementTriP1, Functional, LinearForm

from tissue import (
    DriftOperator,
    DriftParams,
    TissueError,
    disk,
    ellipse,
    from_triangles,
    solve_drift,
    wall_layer,
)
from tropism.analytical import fitted_order
from tropism.analytical.tissue import drift_disk_f0, drift_disk_limit_D0, manufactured_drift

# Identities hold in exact arithmetic for the discrete solution; what remains is round-off
# amplified by the conditioning of K (measured 1e-14 here; 3e-11 at k a/D = 1e4).
IDENTITY_TOL = 1e-10
RATE_TOL = 0.2  # house rule for fitted orders
# The layered disk maps onto itself under x -> -x up to the round-off of cos/sin(2 pi j/n)
# (6e-16 in the node positions), so M(-f) = -M(f) holds to round-off amplified by the
# conditioning of K: measured 5e-15 relative; any asymmetry of the mesh or of the
# discretisation shows at O(h^2) = 1e-3.
SYMMETRY_TOL = 1e-12


def jittered_ellipse():
    base = ellipse(1.0, 0.6, 0.1)
    rng = np.random.default_rng(7)
    p = np.stack([base.x1, base.x2], axis=1)
    inner = np.setdiff1d(np.arange(base.n_dofs), base.mesh.boundary_nodes())
    p[inner] += 0.015 * rng.standard_normal((inner.size, 2))
    return from_triangles(p + [0.3, 0.1], base.mesh.t.T)


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("D", [1.0, 0.03, 0.0])
@pytest.mark.parametrize("make, r0", [
    (lambda: disk(1.0, 0.08, ring=0.7, wall_layer=0.01), 0.7),
    (lambda: disk(1.0, 0.08), 0.7),
    (lambda: ellipse(1.0, 0.5, 0.06, ring=0.3), 0.3),
    (jittered_ellipse, 0.35),
], ids=["disk-aligned", "disk-cut", "ellipse", "jittered-mesh"])
def test_moment_identities_hold_to_round_off(make, r0, D, order):
    """Exact for the discrete solution (test functions 1, x1, x2 are in the P1 space, and
    in the isoparametric P2 space, whose map they are): ``Q M0 = C_in - C_out`` and
    ``Q M_i = k f_i M0 - D oint A n_i ds + int x_i S`` (at unresolved D, including 0, with
    the extrapolated wall term ``wall_flux``). P2 is curved on the aligned-ring disk and
    the ellipse, straight on the cut-ring disk and the jittered mesh."""
    s = make()
    p = DriftParams(k=1.3, Q=0.8, r0=r0, C_in=2.0, C_out=0.7, D=D)
    op = DriftOperator(s, p, order=order)
    f = np.array([0.6, -0.7])
    sol = op.solve(f)
    scale = abs(p.C_in) + abs(p.C_out)
    assert abs(p.Q * sol.M0 - (p.C_in - p.C_out)) < IDENTITY_TOL * scale
    xS = op.x @ op.load
    M = np.array([sol.M1, sol.M2])
    res = p.Q * M - (p.k * f * sol.M0 - sol.wall_flux + xS)
    assert np.abs(res).max() < IDENTITY_TOL * scale
    if D >= op.D_res:  # resolved: the wall term is D oint A n ds itself
        assert np.allclose(sol.wall_flux, D * sol.boundary, rtol=1e-14, atol=0)
    assert np.abs(xS).max() < 1e-13 * scale  # centred ring and sink


def test_radial_solution_without_drift_converges_at_second_order_on_an_aligned_ring():
    """f = 0, D > 0: the Bessel solution of tropism.analytical.tissue.drift_disk_f0 (ring and
    central sink). Mesh-aligned ring: L2 error O(h^2); with the sink's log singularity the
    global L2 error is only O(h), so the rate is fitted without the sink and the wall
    values (far from it) are checked with it."""
    a, r0, D, Q = 1.0, 0.6, 0.05, 1.0
    hs = np.array([0.08, 0.04, 0.02])
    l2, wall = [], []
    for h in hs:
        s = disk(a, h, ring=r0)
        for cout, out in ((0.0, l2), (0.5, wall)):
            A = solve_drift(s, DriftParams(k=0.0, Q=Q, r0=r0, C_in=1.0, C_out=cout, D=D),
                            (0.0, 0.0)).A
            if cout == 0.0:
                bq = Basis(s.mesh, ElementTriP1(), intorder=4)
                e2 = Functional(lambda w: (w["A"] - drift_disk_f0(
                    np.hypot(w.x[0], w.x[1]), a, r0, D, Q, 1.0, 0.0)) ** 2).assemble(
                    bq, A=bq.interpolate(A))
                out.append(math.sqrt(e2))
            else:
                b = s.mesh.boundary_nodes()
                ex = drift_disk_f0(np.hypot(s.x1[b], s.x2[b]), a, r0, D, Q, 1.0, cout)
                out.append(np.abs(A[b] - ex).max())
    assert abs(fitted_order(hs, l2) - 2.0) < RATE_TOL, l2
    assert abs(fitted_order(hs, wall) - 2.0) < RATE_TOL, wall


def test_ring_cutting_through_elements_converges_at_order_one_and_a_half():
    """The same Bessel solution with the ring cutting through elements (no aligned layer).
    The kink of A across r = r0 then lies inside a band of elements of width h, where P1
    errs by O(h): L2 error O(h^1.5) in the worst case. Mesh by mesh the error is erratic
    (small when the ring happens to pass near a layer of nodes; fitted rates over single
    sequences ranged 0.8-2.2), so the worst case over seven ring radii is fitted."""
    a, D, Q = 1.0, 0.05, 1.0
    hs = np.array([0.06, 0.03, 0.015])
    worst = []
    for h in hs:
        s = disk(a, h)
        bq = Basis(s.mesh, ElementTriP1(), intorder=4)
        errs = []
        for r0 in 0.55 + 0.1 * np.arange(7) / 7:
            A = solve_drift(s, DriftParams(k=0.0, Q=Q, r0=r0, C_in=1.0, C_out=0.0, D=D),
                            (0.0, 0.0)).A
            e2 = Functional(lambda w, r0=r0: (w["A"] - drift_disk_f0(
                np.hypot(w.x[0], w.x[1]), a, r0, D, Q, 1.0, 0.0)) ** 2).assemble(
                bq, A=bq.interpolate(A))
            errs.append(math.sqrt(e2))
        worst.append(max(errs))
    assert abs(fitted_order(hs, worst) - 1.5) < RATE_TOL, worst


def test_manufactured_solution_converges_at_orders_two_and_one():
    """A = exp(k f.x/D) (2 + cos(pi r^2/a^2)) on the unit disk with f = (0.6, -0.8),
    k = 1, D = 0.5, Q = 1: no flux through r = a, body source
    S = exp(k f.x/D) (Q B - k f.grad B - D Lap B) (tropism.analytical.tissue.manufactured_drift).
    P1: L2 error O(h^2), H1 seminorm O(h)."""
    k, f, D, Q = 1.0, np.array([0.6, -0.8]), 0.5, 1.0
    A_ex, grad_ex, S = manufactured_drift(1.0, k, f, D, Q)
    hs = np.array([0.1, 0.05, 0.025])
    l2, h1 = [], []
    for h in hs:
        s = disk(1.0, h)
        op = DriftOperator(s, DriftParams(k=k, Q=Q, r0=0.5, C_in=0.0, C_out=0.0, D=D))
        assert D >= op.D_res  # solved directly, not extrapolated in D
        bq = Basis(s.mesh, ElementTriP1(), intorder=6)
        A = op.field(f, load=LinearForm(lambda v, w: S(w.x) * v).assemble(bq))
        Ah = bq.interpolate(A)
        l2.append(math.sqrt(Functional(lambda w: (w["A"] - A_ex(w.x)) ** 2).assemble(bq, A=Ah)))
        h1.append(math.sqrt(Functional(lambda w: ((w["A"].grad - grad_ex(w.x)) ** 2).sum(0))
                            .assemble(bq, A=Ah)))
    assert abs(fitted_order(hs, l2) - 2.0) < RATE_TOL, l2
    assert abs(fitted_order(hs, h1) - 1.0) < RATE_TOL, h1


def test_closed_form_holds_when_the_auxin_decays_before_the_wall():
    """SI Eq. 32: M2 = k f2 (C_in - C_out)/Q^2 when the transport length k/Q = 0.05 is small
    next to the distance a - r0 = 0.5 from the ring to the wall: the wall term is then
    ~exp(-(a - r0) Q/k) = 5e-5 of the drift term; tolerance 1e-3 relative."""
    a, r0, k, Q = 1.0, 0.5, 0.05, 1.0
    f = np.array([0.0, 1.0])
    for D in (1e-3, 0.0):
        s = disk(a, 0.05, ring=r0, wall_layer=wall_layer(D, k, 0.05))
        sol = solve_drift(s, DriftParams(k=k, Q=Q, r0=r0, C_in=1.0, C_out=0.4, D=D), f)
        closed = k * f[1] * 0.6 / Q**2
        assert abs(sol.M2 / closed - 1) < 1e-3
        assert abs(sol.M1) < 1e-3 * closed


def test_D0_is_the_limit_computed_by_characteristics():
    """With k/Q = a = 1 the drift reaches the wall. The D = 0 result (extrapolated from the
    two smallest resolved D) against the D -> 0+ limit by characteristics
    (tropism.analytical.tissue.drift_disk_limit_D0, bulk + sliding wall layer + sink line):
    the error falls at second order (model error O(D_res^2) plus P1 O(h^2)); and the
    closed form overstates M2 by more than a factor 2 there."""
    a, r0, k, Q, cin, cout = 1.0, 0.8, 1.0, 1.0, 1.0, 0.5
    M0_ex, M2_ex = drift_disk_limit_D0(a, r0, k, 1.0, Q, cin, cout)
    assert abs(M0_ex - (cin - cout) / Q) < 1e-8  # the characteristic pieces conserve mass
    hs = np.array([0.1, 0.05, 0.025])
    errs = []
    for h in hs:
        s = disk(a, h, ring=r0, wall_layer=h / 80)
        sol = solve_drift(s, DriftParams(k=k, Q=Q, r0=r0, C_in=cin, C_out=cout, D=0.0),
                          (0.0, 1.0))
        errs.append(abs(sol.M2 - M2_ex))
    assert abs(fitted_order(hs, errs) - 2.0) < RATE_TOL, errs
    assert errs[-1] < 3e-4 * M2_ex  # measured 1.2e-4 at h = 0.025
    assert k * (cin - cout) / Q**2 > 2 * M2_ex


def test_resolved_D_approaches_D0_linearly():
    """M(D) = M(0+) + c D + O(D^2): on one mesh resolving the smallest D, the resolved
    solutions at D = 8, 4, 2 D_res approach the D = 0 result with fitted order 1 in D."""
    a, r0, k, Q = 1.0, 0.8, 1.0, 1.0
    s = disk(a, 0.04, ring=r0, wall_layer=0.04 / 80)
    op0 = DriftOperator(s, DriftParams(k=k, Q=Q, r0=r0, C_in=1.0, C_out=0.5, D=0.0))
    M0 = op0.solve((0.0, 1.0)).M2
    Ds = op0.D_res * np.array([8.0, 4.0, 2.0])
    d = []
    for D in Ds:
        op = DriftOperator(s, DriftParams(k=k, Q=Q, r0=r0, C_in=1.0, C_out=0.5, D=D))
        sol = op.solve((0.0, 1.0))
        assert sol.D_solved == (D,)
        d.append(abs(sol.M2 - M0))
    assert abs(fitted_order(Ds, d) - 1.0) < RATE_TOL, d


def test_unresolved_D_is_continuous_with_resolved_D():
    """Below D_res the field is the linear extrapolation in D through D_res and 2 D_res, so
    at D_res the two branches coincide, and between 0 and D_res the moments are linear."""
    s = disk(1.0, 0.1, ring=0.7)
    base = dict(k=1.0, Q=1.0, r0=0.7, C_in=1.0, C_out=0.5)
    D_res = DriftOperator(s, DriftParams(**base)).D_res
    f = (0.3, 0.8)
    at = solve_drift(s, DriftParams(**base, D=D_res), f)
    below = solve_drift(s, DriftParams(**base, D=D_res * (1 - 1e-12)), f)
    assert np.abs(at.A - below.A).max() < 1e-9 * np.abs(at.A).max()
    m = [solve_drift(s, DriftParams(**base, D=D), f).M2 for D in (0.0, 0.5 * D_res, D_res)]
    assert abs(m[1] - 0.5 * (m[0] + m[2])) < 1e-12


def test_drift_reverses_with_f():
    """Symmetry: M(-f) = -M(f) for the first moments on a disk (the mesh is symmetric under
    x -> -x: layers of 4m nodes starting at angle 0 and the zipper repeats per half-turn)."""
    s = disk(1.0, 0.08, ring=0.6)
    p = DriftParams(k=0.7, Q=1.0, r0=0.6, C_in=1.0, C_out=0.2, D=0.05)
    a, b = solve_drift(s, p, (0.3, 0.5)), solve_drift(s, p, (-0.3, -0.5))
    assert abs(a.M1 + b.M1) < SYMMETRY_TOL * abs(a.M1)
    assert abs(a.M2 + b.M2) < SYMMETRY_TOL * abs(a.M2)


@pytest.mark.parametrize("kw, key", [
    ({"Q": 0.0}, "Q"), ({"Q": -1.0}, "Q"), ({"D": -0.1}, "D"), ({"k": -1.0}, "k"),
    ({"r0": 0.0}, "r0"), ({"C_in": float("nan")}, "C_in"),
])
def test_bad_parameters_name_the_key(kw, key):
    p = dict(k=1.0, Q=1.0, r0=0.5, C_in=1.0, C_out=0.5, D=0.1)
    p.update(kw)
    with pytest.raises(TissueError) as err:
        DriftParams(**p)
    assert err.value.key == key


def test_ring_outside_the_section_names_r0():
    with pytest.raises(TissueError) as err:
        solve_drift(ellipse(1.0, 0.5, 0.1), DriftParams(1.0, 1.0, 0.6, 1.0, 0.5), (0, 1))
    assert err.value.key == "r0"
    with pytest.raises(TissueError) as err:
        solve_drift(disk(1.0, 0.1), DriftParams(1.0, 1.0, 0.5, 1.0, 0.5), (0, 1, 2))
    assert err.value.key == "f"


@pytest.mark.parametrize("D, k, h", [(0.1, 1.0, 0.05), (1e-3, 1.0, 0.05), (0.0, 1.0, 0.05),
                                     (0.01, 0.3, 0.1)])
def test_wall_layer_makes_a_mesh_that_resolves_max_D_and_kh_over_40(D, k, h):
    """``wall_layer(D, k, h) = min(h, max(D, k h/40)/(2 k))`` is the inverse of
    ``D_res = k max(2 t_w, h_w/40)``: a disk graded with it resolves ``max(D, k h/40)``,
    up to the height of a wall triangle over its edge, ``t cos(pi/n)`` (a relative
    ``O(h^2)`` below the layer's radial thickness ``t``)."""
    t = wall_layer(D, k, h)
    assert t == min(h, max(D, k * h / 40) / (2 * k))
    op = DriftOperator(disk(1.0, h, ring=0.5, wall_layer=t),
                       DriftParams(k=k, Q=1.0, r0=0.5, C_in=1.0, C_out=0.0, D=D))
    target = max(D, k * h / 40)
    assert target * (1 - h**2) <= op.D_res <= target * (1 + 1e-12)


def test_wall_layer_without_drift_and_bad_values():
    assert wall_layer(0.1, 0.0, 0.05) is None
    for args, key in (((-1.0, 1.0, 0.1), "D"), ((0.1, float("nan"), 0.1), "k"),
                      ((0.1, 1.0, 0.0), "h")):
        with pytest.raises(TissueError) as err:
            wall_layer(*args)
        assert err.value.key == key


# --------------------------------------------------------------------------- P2


def boltzmann_ratio(p: float) -> float:
    """``M2/M0`` of the Boltzmann distribution ``A ~ exp(-p x2)`` on the unit disk.

    For ``Q -> 0`` the steady state of SI Eq. 27 with drift ``f = (0, -1)`` is the
    zero-flux equilibrium ``-D grad A + k A f = 0``, ``A ~ exp(k f.x/D)``, ``p = k/D``,
    whatever the sources. With ``int_disk exp(p x2) = 2 pi I1(p)/p`` and its derivative in
    ``p``, ``int x2 exp(p x2) = 2 pi I2(p)/p`` (``I1' - I1/p = I2``): ``M2/M0 = -I2(p)/I1(p)``.
    The ``O(Q)`` correction was measured to be 0.62 Q (both P2 discretisations and
    NGSolve's agree: -0.8541230 at Q = 1e-4 against -0.8541853): negligible at 1e-10.
    """
    from scipy.special import iv

    return -iv(2, p) / iv(1, p)


BOLTZMANN = dict(k=1.0, Q=1e-10, r0=0.5, C_in=1.0, C_out=0.5, D=0.1)


@pytest.mark.parametrize("order, hs, expected", [
    (1, (0.05, 0.025, 0.0125), 2.0),
    (2, (0.1, 0.08, 0.05, 0.04, 0.025, 0.02), 4.0),
])
def test_boltzmann_limit_moment_converges_at_order_2p(order, hs, expected):
    """The moment ratio of the Q -> 0 limit (``boltzmann_ratio(k/D)``, k/D = 10): the moments
    are linear functionals with a smooth dual solution, so their Galerkin error is
    ``O(h^{2p})``: ``h^2`` for P1, ``h^4`` for the curved P2 (whose geometry errs by
    ``O(h^4)`` in the moments of the disk, see below). The layered meshes are not nested,
    so local orders scatter (P2: 3.6-4.4 measured); the fit spans six meshes."""
    exact = boltzmann_ratio(10.0)
    errs = []
    for h in hs:
        s = disk(1.0, h, ring=0.5, wall_layer=wall_layer(0.1, 1.0, h))
        sol = solve_drift(s, DriftParams(**BOLTZMANN), (0.0, -1.0), order=order)
        errs.append(abs(sol.M2 / sol.M0 - exact))
    assert abs(fitted_order(hs, errs) - expected) < RATE_TOL, errs


def test_curved_p2_geometry_converges_at_fourth_order():
    """The curved P2 disk (edge midpoints on the layer circles): ``int 1 = pi``,
    ``int x2^2 = pi/4`` through the P2 moment vectors, relative errors ``O(h^4)`` (the
    isoparametric interpolant of the circle errs by ``O(h^3)`` in position with an
    ``O(h^4)`` area defect per edge), against ``O(h^2)`` for the polygon."""
    hs = np.array([0.2, 0.1, 0.05])
    area, inertia = [], []
    for h in hs:
        q = disk(1.0, h, ring=0.5, wall_layer=h / 10).quadratic
        assert q.curved
        area.append(abs(q.area / math.pi - 1))
        inertia.append(abs(q.I1 / (math.pi / 4) - 1))
    assert abs(fitted_order(hs, area) - 4.0) < RATE_TOL, area
    assert abs(fitted_order(hs, inertia) - 4.0) < RATE_TOL, inertia


def test_p2_wall_vectors_are_the_boundary_integrals():
    """``int d_m phi_j dx`` (what the identities use) equals ``oint phi_j n_m ds`` computed
    by skfem's facet quadrature on the curved wall (divergence theorem; both integrands
    are polynomials of the reference coordinates, integrated exactly): round-off."""
    from skfem import FacetBasis

    s = ellipse(1.0, 0.6, 0.15, ring=0.3, wall_layer=0.02)
    q = s.quadratic
    fb = FacetBasis(q.basis.mesh, q.basis.elem, intorder=6)
    for m, wall in ((0, q.wall_n1), (1, q.wall_n2)):
        ref = LinearForm(lambda v, w, m=m: v * w.n[m]).assemble(fb)
        assert np.abs(wall - ref).max() < ROUND_OFF_P2 * np.abs(ref).max()


ROUND_OFF_P2 = 1e-12  # sums of O(n) quadrature terms of size O(1)


def test_p2_manufactured_solution_converges_at_order_three():
    """The manufactured no-flux solution of ``test_manufactured_solution_...`` with curved
    P2 (a ring of facets at r0, so the elements are curved): L2 error ``O(h^3)`` (the
    curved wall errs by ``O(h^3)``, not the polygon's ``O(h^2)``, which caps straight P2
    at 2: measured 1.99)."""
    k, f, D, Q = 1.0, np.array([0.6, -0.8]), 0.5, 1.0
    A_ex, _, S = manufactured_drift(1.0, k, f, D, Q)
    hs = np.array([0.1, 0.05, 0.025])  # h = 0.2 is pre-asymptotic (interpolation too)
    l2 = []
    for h in hs:
        s = disk(1.0, h, ring=0.5)
        op = DriftOperator(s, DriftParams(k=k, Q=Q, r0=0.5, C_in=0.0, C_out=0.0, D=D),
                           order=2)
        assert op.basis.mesh.doflocs.shape[1] > s.n_dofs  # the curved MeshTri2
        b = op.basis.with_element(op.basis.elem)  # the same curved P2 basis
        load = LinearForm(lambda v, w: S(w.x) * v).assemble(b)
        A = op.field(f, load=load)
        e2 = Functional(lambda w: (w["A"] - A_ex(w.x)) ** 2).assemble(b, A=b.interpolate(A))
        l2.append(math.sqrt(e2))
    assert abs(fitted_order(hs, l2) - 3.0) < RATE_TOL, l2
