"""Cross-sections (SI Eqs. 14, 16-17): geometry, moment vectors, ring and point loads."""

import math

import meshio
import numpy as np
import pytest
from skfem import Functional

from tissue import TissueError, disk, ellipse, from_mesh, from_triangles
from tropism.analytical import fitted_order
from tropism.analytical.tissue import disk_geometry, ellipse_geometry, inscribed_polygon_area

# Sums of O(n) terms of size O(1): exact in exact arithmetic, so only round-off remains.
ROUND_OFF = 1e-13
# Fitted orders on four meshes (h halved each time): |rate - expected| < 0.2 (house rule).
RATE_TOL = 0.2
HS = np.array([0.2, 0.1, 0.05, 0.025])


@pytest.mark.parametrize("make, exact", [
    (lambda h: disk(1.3, h), disk_geometry(1.3)),
    (lambda h: disk(1.3, h, ring=0.9, wall_layer=0.01), disk_geometry(1.3)),
    (lambda h: ellipse(1.0, 0.6, h), ellipse_geometry(1.0, 0.6)),
    (lambda h: ellipse(0.5, 0.8, h, ring=0.3), ellipse_geometry(0.5, 0.8)),
], ids=["disk", "disk-ring-wall", "ellipse", "ellipse-tall-ring"])
def test_area_and_second_moments_converge_at_second_order(make, exact):
    """The nodes lie on the exact curve, so the polygon misses segments of height
    ``O(h^2)``: relative errors of area, I1 = int x2^2 and I2 = int x1^2 are O(h^2)."""
    errs = {k: [] for k in exact}
    for h in HS:
        s = make(h)
        for k in exact:
            errs[k].append(abs(getattr(s, k) - exact[k]) / exact[k])
    for k, e in errs.items():
        rate = fitted_order(HS, e)
        assert abs(rate - 2.0) < RATE_TOL, (k, rate, e)
        assert e[-1] < 1e-3  # and the constant is that of the inscribed polygon, not worse


def test_disk_area_is_that_of_the_inscribed_polygon():
    """All wall nodes lie on the circle, equally spaced: the area is the n-gon's exactly
    (plus round-off), a sharper check than the O(h^2) rate."""
    s = disk(0.7, 0.05)
    n = s.mesh.boundary_nodes().size
    assert abs(s.area - inscribed_polygon_area(0.7, n)) < ROUND_OFF * s.area


@pytest.mark.parametrize("make", [lambda: disk(1.0, 0.1, ring=0.5),
                                  lambda: ellipse(2.0, 0.7, 0.15, wall_layer=0.02)])
def test_centroid_and_principal_axes(make):
    """SI Eq. 14: int x1 = int x2 = int x1 x2 = 0, to round-off."""
    s = make()
    scale = s.area * math.sqrt(s.area)
    assert abs(s.w0 @ s.x1) < ROUND_OFF * scale
    assert abs(s.w0 @ s.x2) < ROUND_OFF * scale
    assert abs(s.w1 @ s.x2) < ROUND_OFF * s.area**2
    assert abs(s.w2 @ s.x1) < ROUND_OFF * s.area**2


def test_moment_vectors_against_scikit_fem_quadrature():
    """w0, w1, w2 (closed-form vertex formulas) against skfem's own quadrature of
    ``int A``, ``int x_k A`` for a P1 field, and I1, I2 against ``int x2^2, int x1^2``."""
    s = ellipse(1.0, 0.5, 0.1, ring=0.3)
    A = s.interpolate(lambda x, y: np.exp(x) * np.cos(3 * y))
    Ah = s.basis.interpolate(A)
    q = {k: Functional(lambda w, k=k: w["A"] * (1.0 if k == 0 else w.x[k - 1]))
         .assemble(s.basis, A=Ah) for k in range(3)}
    for k, w in enumerate([s.w0, s.w1, s.w2]):
        assert abs(w @ A - q[k]) < ROUND_OFF * abs(q[0])
    I1 = Functional(lambda w: w.x[1] ** 2).assemble(s.basis)
    I2 = Functional(lambda w: w.x[0] ** 2).assemble(s.basis)
    assert abs(s.I1 - I1) < ROUND_OFF * I1 and abs(s.I2 - I2) < ROUND_OFF * I2
    assert abs(s.I1 - s.w2 @ s.x2) < ROUND_OFF * I1  # x2 is itself a P1 field


def test_wall_vectors_obey_the_divergence_theorem():
    """On the polygon, oint n ds = 0 and oint x1 n1 ds = oint x2 n2 ds = area."""
    s = ellipse(1.0, 0.5, 0.1, wall_layer=0.01)
    assert abs(s.wall_n1.sum()) < ROUND_OFF and abs(s.wall_n2.sum()) < ROUND_OFF
    assert abs(s.wall_n1 @ s.x1 - s.area) < ROUND_OFF * s.area
    assert abs(s.wall_n2 @ s.x2 - s.area) < ROUND_OFF * s.area
    assert abs(s.wall_n1 @ s.x2) < ROUND_OFF * s.area


def test_uniform_growth_gives_no_curvature_and_linear_growth_gives_its_slope():
    """SI Eqs. 16-17 on the P1 space: for ``g = c0 + c1 x1 + c2 x2`` the moment vectors give
    ``uhat1 = (w2 @ g)/I1 = c2``, ``uhat2 = -(w1 @ g)/I2 = -c1``, ``gbar = (w0 @ g)/A = c0``
    exactly (the centroid and principal axes, Eq. 14, kill the cross terms); uniform ``g``
    (``c1 = c2 = 0``) gives zero curvature to round-off. On a disk, an ellipse and a
    jittered, rotated, shifted mesh read back through meshio."""
    base = ellipse(1.0, 0.6, 0.12)
    rng = np.random.default_rng(3)
    p = np.stack([base.x1, base.x2], axis=1)
    inner = np.setdiff1d(np.arange(base.n_dofs), base.mesh.boundary_nodes())
    p[inner] += 0.02 * rng.standard_normal((inner.size, 2))
    th = 0.7
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    jittered = from_triangles(p @ R.T + [3.0, -2.0], base.mesh.t.T)
    for s in (disk(0.02, 0.002), base, jittered):
        c0, c1, c2 = 0.3, -1.7, 2.9
        g = c0 + c1 * s.x1 + c2 * s.x2
        assert abs((s.w2 @ g) / s.I1 - c2) < ROUND_OFF * abs(c2)
        assert abs(-(s.w1 @ g) / s.I2 + c1) < ROUND_OFF * abs(c1)
        assert abs((s.w0 @ g) / s.area - c0) < ROUND_OFF * abs(c0)
        uni = np.full(s.n_dofs, c0)
        L = math.sqrt(s.area)
        assert abs(s.w2 @ uni / s.I1) < ROUND_OFF * c0 / L
        assert abs(s.w1 @ uni / s.I2) < ROUND_OFF * c0 / L


@pytest.mark.parametrize("ext, fmt", [("vtu", None), ("msh", "gmsh22"), ("obj", None)])
def test_from_mesh_recentres_and_rotates(tmp_path, ext, fmt):
    """A shifted, rotated ellipse mesh written with meshio comes back centred, on principal
    axes, with the same area and I1, I2 (the rotation closest to the identity)."""
    s = ellipse(1.0, 0.6, 0.1)
    th = 0.3
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    p = (R @ np.stack([s.x1, s.x2])).T + [2.0, -1.0]
    path = tmp_path / f"section.{ext}"
    kw = {"file_format": fmt} if fmt else {}
    meshio.write_points_cells(path, np.column_stack([p, np.zeros(len(p))]),
                              [("triangle", s.mesh.t.T)], **kw)
    r = from_mesh(path)
    assert r.kind == "mesh" and r.n_dofs == s.n_dofs
    for k in ("area", "I1", "I2"):
        assert abs(getattr(r, k) - getattr(s, k)) < ROUND_OFF * getattr(s, k)
    assert np.allclose(r.offset, [2.0, -1.0], atol=ROUND_OFF)
    assert np.allclose(r.rotation, R.T, atol=1e-12)
    assert np.abs(r.x1 - s.x1).max() < 1e-12 and np.abs(r.x2 - s.x2).max() < 1e-12


def test_ring_loads_aligned_and_cut():
    """Unit ring measure ``(1/|ring|) oint phi_i ds`` on the aligned polygon (``ring=r0``)
    and on the exact circle cut through elements (any other mesh or radius): sum 1 and
    first moments 0 (the ring is centred) to round-off; second moment ``r0^2`` up to the
    P1 interpolation of ``r^2`` (error <= h^2/4 on elements of diameter h)."""
    r0 = 0.6
    aligned = disk(1.0, 0.05, ring=r0)
    plain = disk(1.0, 0.05)
    for s, r in ((aligned, r0), (aligned, 1.001 * r0), (plain, r0)):
        b = s.ring_load(r)
        assert abs(b.sum() - 1.0) < ROUND_OFF
        assert abs(b @ s.x1) < ROUND_OFF and abs(b @ s.x2) < ROUND_OFF
        assert abs(b @ (s.x1**2 + s.x2**2) - r**2) < 0.25 * s.h**2


def test_point_load_is_the_hat_functions_at_the_point():
    s = ellipse(1.0, 0.5, 0.1)
    x = (0.123, -0.2)
    b = s.point_load(x)
    assert abs(b.sum() - 1) < ROUND_OFF
    assert abs(b @ s.x1 - x[0]) < ROUND_OFF and abs(b @ s.x2 - x[1]) < ROUND_OFF
    assert np.count_nonzero(b) <= 3 and b.min() >= 0


@pytest.mark.parametrize("call, key", [
    (lambda: disk(-1.0, 0.1), "radius"),
    (lambda: disk(1.0, 0.0), "h"),
    (lambda: disk(1.0, float("nan")), "h"),
    (lambda: disk(1.0, 2.0), "h"),
    (lambda: disk(1.0, 0.1, ring=1.0), "ring"),
    (lambda: disk(1.0, 0.1, wall_layer=-0.1), "wall_layer"),
    (lambda: ellipse(1.0, 0.0, 0.1), "b"),
    (lambda: disk(1.0, 0.1).ring_load(1.2), "r0"),
    (lambda: disk(1.0, 0.1).ring_load(0.0), "r0"),
    (lambda: disk(1.0, 0.1).point_load((1.5, 0.0)), "point"),
    (lambda: from_triangles(np.zeros((3, 2)), np.array([[0, 1, 2]])), "mesh"),
], ids=lambda v: v if isinstance(v, str) else "")
def test_bad_input_names_the_key(call, key):
    with pytest.raises(TissueError) as err:
        call()
    assert err.value.key == key


def test_from_mesh_errors(tmp_path):
    with pytest.raises(TissueError, match="cannot read"):
        from_mesh(tmp_path / "missing.msh")
    path = tmp_path / "lines.vtu"
    meshio.write_points_cells(path, np.array([[0, 0, 0], [1, 0, 0.0]]), [("line", [[0, 1]])])
    with pytest.raises(TissueError, match="no triangle"):
        from_mesh(path)
    path = tmp_path / "bent.vtu"
    meshio.write_points_cells(path, np.array([[0, 0, 0], [1, 0, 0], [0, 1, 1.0]]),
                              [("triangle", [[0, 1, 2]])])
    with pytest.raises(TissueError, match="planar"):
        from_mesh(path)


def test_vectorised_zipper_makes_the_loops_triangles_in_the_same_order(rng):
    """``tissue._meshing._zipper`` (a merge by ``searchsorted``) against the reference loop
    on random closed layers, ties included (shared angles, inner first)."""
    from tissue._meshing import _zipper, _zipper_loop

    for na, nb in ((8, 8), (8, 12), (40, 44), (13, 7)):
        ta = np.sort(rng.uniform(0, 2 * np.pi, na))
        tb = np.sort(np.concatenate([rng.uniform(0, 2 * np.pi, nb - 2), ta[[1, 3]]]))
        ta[0] = tb[0] = 0.0
        ia, ib = np.arange(na), na + np.arange(nb)
        assert np.array_equal(_zipper(ia, ta, ib, tb), _zipper_loop(ia, ta, ib, tb))
