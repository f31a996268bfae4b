"""Hostile input to tissue's public entry points: refused with a TissueError naming the key,
or finite results; never a numpy/scipy/meshio exception, a traceback from deep inside, an
exit, or a silent NaN. Properties by Hypothesis (``hypothesis`` belongs in the ``test``
extra), regressions for the cases the scan found, and the size limits (refused before
anything is allocated)."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tissue import (
    AxialTransport,
    DriftParams,
    DriftResponse,
    TissueError,
    axial_grid,
    disk,
    ellipse,
    from_mesh,
    from_triangles,
    section_modes,
    solve_drift,
    wall_layer,
)
from tissue._meshing import MAX_NODES

HOSTILE = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, -1e-300, 0.0, -1.0, 1e-12,
           5e-324, 2.2e-311]  # subnormals too (a subnormal D overflowed a Peclet number)


def sometimes_hostile(ordinary):
    """An ordinary value 7 times in 8, else a hostile one: with a dozen parameters about a
    fifth of the examples are all-ordinary and reach the solvers."""
    return st.integers(0, 7).flatmap(lambda i: st.sampled_from(HOSTILE) if i == 7 else ordinary)


number = sometimes_hostile(st.floats(-10.0, 10.0))
positive = sometimes_hostile(st.floats(0.05, 5.0))
nonneg = sometimes_hostile(st.floats(0.0, 5.0))
# mesh sizes relative to the section: small meshes only (fast), or hostile
h_rel = sometimes_hostile(st.floats(0.12, 0.9))
direction = sometimes_hostile(st.floats(-0.7, 0.7))
# the default-run profile explores the same cases every run (a red CI always reproduces);
# the slow profile draws new ones each time
FAST = settings(max_examples=100, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])

SECTION_KEYS = {"radius", "a", "b", "h", "ring", "wall_layer", "wall_ratio"}
DRIFT_KEYS = {"k", "Q", "r0", "C_in", "C_out", "D", "f", "point", "order"}
AXIAL_KEYS = {"U", "Q", "D_axial", "D_section", "omega", "source", "dt", "gamma",
              "profile_coeffs", "a1", "a2", "a0", "S", "S_query"}


def finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, float))) for a in arrays)


def drift_case(shape, radius, hr, ring_rel, wl, k, Q, D, C_in, C_out, f, order):
    """Build a section and solve one drift problem: a TissueError naming a key, or finite
    moments (and field)."""
    try:
        r = float(radius)
        h = hr * r if math.isfinite(hr) and math.isfinite(r) and abs(hr) > 1e-3 else hr
        ring = ring_rel * r if ring_rel is not None and math.isfinite(r) else ring_rel
        if shape == "disk":
            s = disk(radius, h, ring=ring, wall_layer=wl)
        else:
            s = ellipse(radius, 0.7 * radius, h, ring=ring, wall_layer=wl)
    except TissueError as err:
        assert err.key in SECTION_KEYS, err
        return
    assert finite(s.x1, s.x2, s.w0, s.w1, s.w2, [s.area, s.I1, s.I2])
    r0 = ring if ring is not None else 0.5 * s.inradius
    try:
        sol = solve_drift(s, DriftParams(k=k, Q=Q, r0=r0, C_in=C_in, C_out=C_out, D=D), f,
                          order=order)
    except TissueError as err:
        assert err.key in DRIFT_KEYS, err
        return
    assert finite(sol.A, sol.moments, sol.boundary, sol.wall_flux)


@FAST
@given(shape=st.sampled_from(["disk", "ellipse"]), radius=positive, hr=h_rel,
       ring_rel=st.one_of(st.none(), sometimes_hostile(st.floats(0.2, 0.8))),
       wl=st.one_of(st.none(), sometimes_hostile(st.floats(1e-4, 0.5))),
       k=nonneg, Q=positive, D=nonneg, C_in=number, C_out=number,
       f=st.tuples(direction, direction), order=st.sampled_from([1, 2]))
def test_sections_and_drift_refuse_with_a_key_or_give_finite_results(**kw):
    drift_case(**kw)


@pytest.mark.slow
@SLOW
@given(shape=st.sampled_from(["disk", "ellipse"]), radius=positive, hr=h_rel,
       ring_rel=st.one_of(st.none(), sometimes_hostile(st.floats(0.2, 0.8))),
       wl=st.one_of(st.none(), sometimes_hostile(st.floats(1e-4, 0.5))),
       k=nonneg, Q=positive, D=nonneg, C_in=number, C_out=number,
       f=st.tuples(direction, direction), order=st.sampled_from([1, 2]))
def test_sections_and_drift_long_profile(**kw):
    drift_case(**kw)


@pytest.fixture(scope="module")
def small_modes():
    return section_modes(disk(0.25, 0.1))


def axial_case(m, U, Q, Da, Ds, omega, source, dt, gamma, a1, scheme):
    S = np.linspace(0.0, 1.0, 11)
    try:
        tr = AxialTransport(m, S, U=U, Q=Q, D_axial=Da, D_section=Ds, omega=omega,
                            source=source, both_ways=True, scheme=scheme)
        tr.steady(tr.profile(a1, 1.0))
        tr.step(dt, tr.profile(1.0, a1), gamma=gamma)
    except TissueError as err:
        assert err.key in AXIAL_KEYS, err
        return
    assert finite(tr.moments(), tr.state)


@settings(FAST)
@given(U=positive, Q=nonneg, Da=nonneg, Ds=nonneg, omega=number,
       source=sometimes_hostile(st.floats(0.0, 1.0)), dt=positive,
       gamma=st.one_of(st.none(), sometimes_hostile(st.floats(0.5, 2.0))),
       a1=number, scheme=st.sampled_from(["cn", "trbdf2"]))
def test_axial_transport_refuses_with_a_key_or_gives_finite_results(small_modes, **kw):
    axial_case(small_modes, **kw)


@pytest.mark.slow
@SLOW
@given(U=positive, Q=nonneg, Da=nonneg, Ds=nonneg, omega=number,
       source=sometimes_hostile(st.floats(0.0, 1.0)), dt=positive,
       gamma=st.one_of(st.none(), sometimes_hostile(st.floats(0.5, 2.0))),
       a1=number, scheme=st.sampled_from(["cn", "trbdf2"]))
def test_axial_transport_long_profile(small_modes, **kw):
    axial_case(small_modes, **kw)


# --------------------------------------------------------------------------- regressions


@pytest.mark.parametrize("call, key", [
    (lambda: disk(1.0, 1e-300), "h"),  # h = 1e-300: a ValueError deep in numpy before
    (lambda: disk(1.0, 1e-4), "h"),  # 6e8 nodes: refused before allocating
    (lambda: disk(1e300, 1.0), "radius"),
    (lambda: disk(1.0, 0.1, wall_layer=1e-300), "wall_layer"),
    (lambda: disk(1.0, 0.1, wall_layer=1e-5, wall_ratio=1 + 1e-12), "wall_ratio"),
    (lambda: disk(1.0, 0.1, ring=math.nan), "ring"),
    (lambda: disk(1.0, 0.1, ring=1.5), "ring"),
    (lambda: disk("one", 0.1), "radius"),
    (lambda: ellipse(1.0, 0.5, 0.6), "h"),
    (lambda: wall_layer(math.nan, 1.0, 0.1), "D"),
    (lambda: disk(1.0, 0.2).point_load((1e300, 0.0)), "point"),  # an IndexError before
    (lambda: disk(1.0, 0.2).point_load(("x", 0.0)), "point"),
    (lambda: solve_drift(disk(1.0, 0.2), DriftParams(1, 1, 0.5, 1, 0.5, 0.1), ([1, 2], 0)),
     "f"),
    (lambda: solve_drift(disk(1.0, 0.2), DriftParams(1.0, 1e-300, 0.5, 1, 0.5, 0.1), (0, 1)),
     "Q"),
    (lambda: DriftResponse(disk(1.0, 0.3), DriftParams(1, 1, 0.5, 1, 0.5, 0.1), n_rho=1e12),
     "n_rho"),
    (lambda: DriftResponse(disk(1.0, 0.3), DriftParams(1, 1, 0.5, 1, 0.5, 0.1),
                           n_theta=math.inf), "n_theta"),
    (lambda: section_modes(disk(1.0, 0.3), tol="x"), "tol"),
    (lambda: axial_grid(np.linspace(0, 1, 3), math.nan), "refine"),
    (lambda: axial_grid(np.linspace(0, 1, 3), 1e12), "refine"),
    (lambda: from_triangles([[0, 0], [1]], [[0, 1, 2]]), "mesh"),
    (lambda: from_triangles(np.array([[0, 0], [1e200, 0], [0, 1e200]]),
                            np.array([[0, 1, 2]])), "mesh"),
], ids=lambda v: v if isinstance(v, str) else "")
def test_hostile_values_name_the_key(call, key):
    with pytest.raises(TissueError) as err:
        call()
    assert err.value.key == key


def test_axial_hostile_arrays_name_the_key(small_modes):
    m = small_modes
    S = np.linspace(0.0, 1.0, 11)
    tr = AxialTransport(m, S, U=1.0, Q=1.0, source=1.0)
    for call, key in ((lambda: tr.coefficients(np.array([math.nan])), "S_query"),
                      (lambda: tr.steady(np.full(m.K, math.nan)), "profile_coeffs"),
                      (lambda: tr.profile("x", 1.0), "a1"),
                      (lambda: AxialTransport(m, S, U=1.0, Q=1.0, source=1.0,
                                              production=np.full(m.vectors.shape[0],
                                                                 math.nan)), "production"),
                      (lambda: AxialTransport(m, [0.0, "x"], U=1.0, Q=1.0, source=0.0,
                                              both_ways=True), "S"),
                      (lambda: AxialTransport(m, S, U=None, Q=1.0, source=1.0), "U")):
        with pytest.raises(TissueError) as err:
            call()
        assert err.value.key == key


def test_dense_mode_solve_too_large_is_refused_up_front_with_the_estimate():
    """8,101 dofs: the dense eigenproblem would need 6 n^2 doubles = 3.2 GB, above the
    2 GiB cap (or half the available memory): refused before assembling, naming h."""
    s = disk(1.0, 0.02)
    with pytest.raises(TissueError) as err:
        section_modes(s)
    assert err.value.key == "h"
    assert "GB" in err.value.detail and f"{s.n_dofs:,}" in err.value.detail


def test_mesher_refuses_above_max_nodes_without_allocating():
    """h = a/1000 would be ~3e6 nodes: refused by the estimate (no arrays built)."""
    import tracemalloc

    tracemalloc.start()
    with pytest.raises(TissueError) as err:
        disk(1.0, 1e-3)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert err.value.key == "h" and f"{MAX_NODES:,}" in err.value.detail
    assert peak < 1e6  # bytes: nothing the size of the mesh was allocated


def test_from_mesh_refuses_files_that_are_not_meshes(tmp_path):
    """Text, random bytes, a directory, a missing file: a TissueError naming ``mesh`` (meshio
    itself exits the interpreter on an unreadable .msh: SystemExit is caught)."""
    text = tmp_path / "a.msh"
    text.write_text("not a mesh")
    noise = tmp_path / "b.vtu"
    noise.write_bytes(np.random.default_rng(1).bytes(200))
    for path in (text, noise, tmp_path, tmp_path / "missing.msh", None):
        with pytest.raises(TissueError) as err:
            from_mesh(path)
        assert err.value.key == "mesh"


def test_triangles_that_do_not_tile_one_region_are_refused():
    """Each was an internal error or a silently different run: triangles listed twice
    (the wall came out empty: "zero-size array to reduction operation"), an edge of three
    triangles (overlap), the nodes of half the mesh duplicated and not merged (a seam
    inside, a wall to the auxin: the tip moved 3e-3 without a word), two separate disks.
    The clean disk they are made of is a section."""
    import skfem

    m = skfem.MeshTri.init_circle(3)
    p, t = m.p.T, m.t.T
    h = len(t) // 2
    i, j = m.facets[:, np.flatnonzero(m.f2t[1] >= 0)[0]]  # an edge of two triangles: a third
    e, w = p[j] - p[i], p - p[i]
    k = int(np.argmax(np.abs(e[0] * w[:, 1] - e[1] * w[:, 0])))  # (the widest triangle)
    cases = {"listed twice": (p, np.r_[t, t]),
             "shared by more than two": (p, np.r_[t, [[i, j, k]]]),
             "same place": (np.r_[p, p], np.r_[t[:h], t[h:] + len(p)]),
             "separate parts": (np.r_[p, p + [5.0, 0.0]], np.r_[t, t + len(p)])}
    for what, (pp, tt) in cases.items():
        with pytest.raises(TissueError, match=what) as info:
            from_triangles(pp, tt)
        assert info.value.key == "mesh"
    assert from_triangles(p, t).inradius > 0.9
