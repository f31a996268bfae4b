"""The 3D tube reference (tissue._tube): conforming extrusion, exact solutions, and the
modal method against it at matching resolution."""

import math

import numpy as np
import pytest

from tissue import AxialTransport, TubeTransport, disk, section_modes, tube_mesh
from tropism.analytical import fitted_order
from tropism.analytical.axial import delayed_moments

ROUND_OFF = 1e-12
# Tetrahedra carry O(h^2) errors and O(h_x h_S) mixed ones of opposite sign: the local
# rates approach 2 from above (measured 2.44, 2.38, 2.27 on four levels of a thin stem;
# 2.3-2.6 here). The window accepts "second order, pre-asymptotic" and rejects first order.
TUBE_RATE_WINDOW = (1.8, 2.65)
RATE_TOL = 0.2  # house rule for fitted orders
A_FAT = 0.25  # a stem with h_x ~ h_S, so the tetrahedra are not needles
LEVELS = [(0.1, 11), (0.05, 21), (0.025, 41)]


def test_extrusion_is_conforming_and_fills_the_prisms():
    """Three tetrahedra per prism, the volume of the extruded polygon, and only the ends
    and the wall as boundary: every quadrilateral face is split the same way by both of its
    prisms (diagonals chosen from the global node numbers), else interior faces would show
    up as boundary facets."""
    s = disk(1.0, 0.35)
    S = np.array([0.0, 0.3, 0.5, 1.1, 2.0])
    m = tube_mesh(s, S)
    n_tri = s.mesh.t.shape[1]
    n_wall = s.mesh.boundary_facets().size
    assert m.t.shape[1] == 3 * n_tri * (S.size - 1)
    assert m.boundary_facets().size == 2 * n_tri + 2 * n_wall * (S.size - 1)
    tb = TubeTransport(s, S, U=1.0, Q=1.0, source=2.0)
    assert abs(tb.volume - s.area * 2.0) < ROUND_OFF * s.area * 2.0


def test_tube_converges_to_the_exact_D0_and_single_mode_solutions():
    """``D = 0``, tip data ``x2``: SI Eq. 38, ``int x2 A = I1 exp(-Q (L - S)/U)``. ``D > 0``
    with a section eigenmode as data (it meets the no-flux wall): the exact solution of
    the semi-discrete section problem is that mode times ``exp(-(Q + D lambda_h)(L-S)/U)``.
    Space refined as a whole: second order (pre-asymptotic window, see above)."""
    Q, D = 2.0, 0.5 * A_FAT**2
    e0, e1 = [], []
    for h, n in LEVELS:
        s = disk(A_FAT, h)
        S = np.linspace(0.0, 1.0, n)
        tb = TubeTransport(s, S, U=1.0, Q=Q, source=1.0)
        tb.steady(0.0, 1.0)
        e0.append(np.abs(tb.moments()[:, 2] - s.I1 * np.exp(-Q * (1 - S))).max() / s.I1)
        m = section_modes(s, tol=None)
        k = 1 if abs(m.moment_matrix[1, 1]) > abs(m.moment_matrix[2, 1]) else 2
        mode, lam, w = m.vectors[:, k], m.eigenvalues[k], m.moment_matrix[k, 1]
        tb = TubeTransport(s, S, U=1.0, Q=Q, D_section=D, source=1.0)
        tb.steady(values=mode)
        e1.append(np.abs(tb.moments()[:, 1] - w * np.exp(-(Q + D * lam) * (1 - S))).max()
                  / abs(w))
    hs = [h for h, _ in LEVELS]
    for errs in (e0, e1):
        rate = fitted_order(hs, errs)
        assert TUBE_RATE_WINDOW[0] < rate < TUBE_RATE_WINDOW[1], (rate, errs)


def test_tube_thigmotropism_steady_eq47():
    """Rotation ``omega r e_theta`` both ways from a mid-stem contact at ``D = 0``: SI Eq.
    47 with the phase ``omega |S - S_c|/U`` (SUPG with the rotational velocity too), on
    three refinements of the whole tube, the order fitted.

    Expected order: ``THIGMO_RATE = 2.25``, measured, not the textbook 2: the fitted order
    of the largest error (at the far ends) was 2.24 on these three levels, 2.23 with a
    fourth (h = 0.0125, 110k unknowns; local orders 2.21, 2.28, 2.19) and 2.27 with twice
    the planes per level, so it is not a pre-asymptotic drift towards 2 within reach of a
    test: SUPG's steady advection superconverges a little here. The tolerance is the house
    rule; it rejects first order, ``h^1.5`` and any loss of the second order."""
    THIGMO_RATE = 2.25
    om, Q = 3.0, 2.0
    errs = []
    for h, n in LEVELS:
        s = disk(A_FAT, h)
        S = np.linspace(0.0, 1.0, n)
        tb = TubeTransport(s, S, U=1.0, Q=Q, omega=om, source=0.5, both_ways=True)
        tb.steady(0.0, -1.0)
        ex = delayed_moments(S, 0.0, lambda t: (0 * t, -1 + 0 * t), U=1.0, Q=Q, S_c=0.5,
                             I1=s.I1, I2=s.I2, omega=om, both_ways=True)
        errs.append(np.abs(tb.moments()[:, 1:] - ex).max() / s.I1)
    rate = fitted_order([h for h, _ in LEVELS], errs)
    assert abs(rate - THIGMO_RATE) < RATE_TOL, (rate, errs)


def _modal_vs_tube(h, n, steps_to=0.5):
    """A turning profile at a mid-stem source, both ways, with rotation and diffusion
    across and along: moments of both methods, same section mesh and axial grid."""
    s = disk(A_FAT, h)
    S = np.linspace(0.0, 1.0, n)
    kw = dict(U=1.0, Q=2.0, D_axial=0.01, D_section=0.02, omega=2.0, source=0.5,
              both_ways=True)
    tb = TubeTransport(s, S, **kw)
    tr = AxialTransport(section_modes(s, tol=None), S, **kw)
    tb.steady(0.0, -1.0)
    tr.steady(tr.profile(0.0, -1.0))
    dt = 0.5 / (n - 1)
    for k in range(1, int(round(steps_to / dt)) + 1):
        th = -math.pi / 2 + 2.0 * k * dt
        tb.step(dt, math.cos(th), math.sin(th))
        tr.step(dt, tr.profile(math.cos(th), math.sin(th)))
    diff = np.abs(tb.moments()[:, 1:] - tr.moments()[:, 1:]).max() / s.I1
    return diff, tb


def test_modal_method_agrees_with_the_tube_and_the_gap_closes():
    """Both methods on the same mesh and grid, everything on (rotation, D across and
    along, a moving profile both ways): the moments differ by the tube's discretisation
    error (``DIFF_TOL``: 3.2e-3 measured at h = a/5) and the gap shrinks with h (measured
    rate 1.5: the linear profile breaks the no-flux condition, a corner singularity the
    tube resolves at a lower rate)."""
    DIFF_TOL = 6e-3
    d1, _ = _modal_vs_tube(*LEVELS[0])
    d2, tb = _modal_vs_tube(*LEVELS[1])
    assert d2 < DIFF_TOL
    assert d1 / d2 > 2.0  # rate > 1
    assert tb.iterations < 50  # Jacobi-BiCGSTAB on the mass-dominated CN matrix


def thin_stem_case(a: float = 0.02, n_planes: int = 201, steps: int = 40):
    """The thin stem of the presets (a = 0.02, h = a/5, 201 planes: >= 20,000 unknowns),
    tip data turning C^2-smoothly from the constant history; the tube and the modal method
    (all modes) side by side. Shared with ``benchmarks/bench_tube.py``, which times it."""
    s = disk(a, a / 5)
    S = np.linspace(0.0, 1.0, n_planes)
    tb = TubeTransport(s, S, U=1.0, Q=1.0, source=1.0)
    tb.steady(1.0, 0.0)
    tr = AxialTransport(section_modes(s, tol=None), S, U=1.0, Q=1.0, source=1.0)
    tr.steady(tr.profile(1.0, 0.0))
    dt = 0.01

    def data(t):  # C^2 at t = 0, where the constant history joins
        th = 2.0 * np.maximum(t, 0.0) ** 3 / (1.0 + np.maximum(t, 0.0) ** 2)
        return np.cos(th), np.sin(th)

    for k in range(1, steps + 1):
        a1, a2 = data(k * dt)
        tb.step(dt, a1, a2)
        tr.step(dt, tr.profile(a1, a2))
    ex = delayed_moments(S, steps * dt, data, U=1.0, Q=1.0, S_c=1.0, I1=s.I1, I2=s.I2)
    return s, tb, tr, ex


@pytest.mark.slow
def test_tube_reference_above_20k_unknowns_is_within_its_error_of_the_exact_solution():
    """The direct 3D reference at >= 20,000 unknowns (assembly, steady solve, 40
    Crank-Nicolson steps; its wall time is measured by ``benchmarks/bench_tube.py``, not
    here) against the delayed exact moments (tropism.analytical.axial), and the modal method
    within the tube's discretisation error of them."""
    E_TUBE_20K = 3e-4  # its discretisation error here: 8.2e-5 measured (modal: 2.9e-5)
    s, tb, tr, ex = thin_stem_case()
    assert tb.n_unknowns >= 20_000
    assert tb.iterations < 50  # Jacobi-BiCGSTAB on the mass-dominated CN matrix
    e_tube = np.abs(tb.moments()[:, 1:] - ex).max() / s.I1
    e_modal = np.abs(tr.moments()[:, 1:] - ex).max() / s.I1
    # the tube's mixed h_x h_S error (h_x = a/5 on a thin stem) dominates
    assert e_modal < e_tube < E_TUBE_20K, (e_modal, e_tube)
