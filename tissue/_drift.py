"""Steady gravitropic drift of auxin across a section (SI Eq. 27, with diffusion).

On the section ``Omega`` (centroid 0, principal axes) the auxin ``A(x1, x2)`` solves

    div(-D grad A + k A f) = -Q A + C_in delta(r - r0)/|ring| - C_out delta(x),
    (-D grad A + k A f) . n = 0   on the wall,

with ``f = (g.d1, g.d2)`` constant on the section, the ring source spread uniformly over
the circle ``r = r0`` (total ``C_in``) and the point sink at the centroid (total
``C_out``), as in the contract's ``tropism section``.

Discretisation
--------------
Plain P1 Galerkin in the conservative weak form: find ``A`` with, for every P1 ``v``,

    D (grad A, grad v) - k (A f, grad v) + Q (A, v) = C_in <ring, v> - C_out v(0).

The no-flux wall is the natural condition (no boundary term). Because ``1, x1, x2`` are
P1 functions they are admissible test functions, and the discrete solution satisfies the
moment identities of the continuous problem *exactly* (to round-off):

    v = 1:   Q M0 = C_in - C_out,
    v = x2:  Q M2 = k f2 M0 - D oint A n2 ds + int x2 S       (and the same for M1),

with ``M_i`` the moments of SI Eq. 24 (``int x2 A = w2 @ A``), ``int grad A = oint A n``
exact on the polygon, and ``int x2 S = 0`` for the centred ring and sink. SUPG would add
``tau (residual, f.grad v)``, which does not vanish for ``v = x2`` and breaks the second
identity; the edge-jump (CIP) penalty vanishes for linear ``v`` but was measured to make
the no-flux operator nearly singular as ``D -> 0``. So no stabilisation: the moments are
the product, and they are exact functions of the wall term ``D oint A n ds``; what must
be resolved is the wall layer of width ``~D/k`` where the drift piles auxin against the
wall, and the tangential drift of that layer along the wall. A mesh with wall-graded layers
(``wall_layer <= D/(2k)``) and tangential mesh Peclet number ``k h/D <= 40`` resolves both;
the operator is linear in ``f``, ``K(f) = D L + Q M + k (f1 B1 + f2 B2)``, so the four
matrices are assembled once per section.

The wall at ``D = 0`` (and unresolved ``D``)
-------------------------------------------
At ``D = 0`` the continuous problem is singular: pure drift cannot satisfy a no-flux wall,
and the auxin it brings to the wall collects there. We define the ``D = 0`` problem as the
limit ``D -> 0+`` of the no-flux problem: the wall layer shrinks to a line mass on the
outflow wall (``f.n > 0``) that slides along the wall with the tangential drift and turns
over at rate ``Q``; mass is conserved (``Q M0 = C_in - C_out`` still), and the moments
converge, linearly in ``D``: ``M(D) = M(0+) + c D + O(D^2)``. Not the SI's closed form,
which drops the wall term and is the limit only when the auxin decays before reaching the
wall (``k/Q`` small next to the distance from the ring to the wall).

A given mesh resolves diffusivities down to ``D_res = max(2 k t_w, k h_w/40)`` (``t_w``
the thickness of the first element layer at the wall, ``h_w`` the longest wall edge). For
``D < D_res``, including ``D = 0``, the field is the linear extrapolation in ``D`` from the
two resolved solutions at ``D_a = D_res`` and ``D_b = 2 D_res``:

    A(D) = A(D_a) + (D - D_a)/(D_b - D_a) (A(D_b) - A(D_a)),

which is continuous in ``D`` at ``D_res``, keeps ``Q M0 = C_in - C_out`` exactly (the
weights add to 1) and the first-moment identity exactly with the wall term extrapolated the
same way (``wall_flux``), and has a model error ``O(D_res^2)``, i.e. ``O(h^2)`` on a mesh
refined at a fixed wall grading ratio. The tests check the ``D = 0`` moments against the
``D -> 0+`` limit computed independently by characteristics (``tests/analytical_tissue.py``)
and check that resolved ``D > 0`` results approach them linearly. The exact wall trace
``oint A n ds`` is infinite at ``D = 0`` (a line mass); ``boundary`` then holds that of the
extrapolated field, which grows like ``1/D_res``: use ``wall_flux`` (finite) instead.
"""

from __future__ import annotations

import math
import numbers
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._assembly import assemble_drift
from ._errors import TissueError, as_number
from ._meshing import _LAYER_FACTOR, _PECLET_WALL, wall_layer
from ._quadratic import quadratic_space
from ._section import Section

__all__ = ["DriftParams", "DriftSolution", "DriftOperator", "solve_drift", "wall_layer"]  # noqa: F822

# The operator's smallest eigenvalue is ~Q, its largest ~D/h^2 + k/h: below this ratio of Q
# to the transport rate the factorisation has no correct digit left.
_MIN_TURNOVER = 1e-13
# Above that ratio digits are still lost as the ratio falls, and the solve is checked
# after the fact by the mass balance the Galerkin solution keeps to round-off, Q int A =
# int (sources) (the test function 1: the drift and diffusion terms vanish under the
# no-flux wall). On a disk of radius 1 with Q = 1 (h = 0.05) its error relative to the
# sources' magnitude was measured to grow as ~k eps x 1e3: 1e-13 at k = 1, 2e-9 at
# k = 1e3, 3e-7 at 1e6, 8e-4 at 1e9, 1.2 (a negative mass) at 1e12, for P1 and P2 alike. A
# small loss is mostly the near-null mode's scale, not the field's shape: at Q = 1e-10,
# k = 1, D = 0.1 (the Boltzmann test) the balance is off by 5e-6 while M2/M0 converges at
# the elements' order. Beyond this bound (k >~ 1e9 Q a there) the field itself is wrong,
# by percents to hundreds of percents, and is refused rather than returned.
_BALANCE = 1e-3


@dataclass(frozen=True)
class DriftParams:
    """Parameters of SI Eq. 27 with diffusion (symbols of the SI, nondimensional).

    Attributes
    ----------
    k
        Drift rate, ``>= 0`` (the flux is ``k A f``).
    Q
        Turnover, ``> 0``.
    r0
        Radius of the ring source, ``0 < r0 <`` distance from the centroid to the wall.
    C_in, C_out
        Totals per section of the ring source and of the point sink at the centroid.
    D
        Diffusivity, ``>= 0``.
    """

    k: float
    Q: float
    r0: float
    C_in: float
    C_out: float
    D: float = 0.0

    def __post_init__(self):
        for key in ("k", "Q", "r0", "C_in", "C_out", "D"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise TissueError(key, f"must be a finite number, got {v!r}")
            object.__setattr__(self, key, float(v))
        if self.k < 0:
            raise TissueError("k", f"must be >= 0, got {self.k}")
        if self.Q <= 0:
            raise TissueError("Q", f"must be > 0 (no steady state without turnover), "
                                   f"got {self.Q}")
        if self.D < 0:
            raise TissueError("D", f"must be >= 0, got {self.D}")
        if self.r0 <= 0:
            raise TissueError("r0", f"must be > 0, got {self.r0}")


@dataclass(frozen=True)
class DriftSolution:
    """One steady drift solution.

    Attributes
    ----------
    A
        Auxin at the degrees of freedom, ``(n_dofs,)`` (P1: the section's nodes; P2: the
        vertices, then the edge midpoints, see :attr:`DriftOperator.order`).
    M0, M1, M2
        ``int A``, ``int x1 A``, ``int x2 A`` (SI Eq. 24).
    boundary
        ``(oint A n1 ds, oint A n2 ds)``, ``(2,)``.
    wall_flux
        ``D oint A n ds``, ``(2,)``: the wall term of the moment identities (at unresolved
        ``D`` the same extrapolation as ``A``; finite at ``D = 0``).
    f
        The drift direction, ``(2,)``.
    D_solved
        The diffusivities actually solved: ``(D,)``, or ``(D_a, D_b)`` when extrapolated.
    """

    A: np.ndarray
    M0: float
    M1: float
    M2: float
    boundary: np.ndarray
    wall_flux: np.ndarray
    f: np.ndarray
    D_solved: tuple[float, ...]

    @property
    def dofs(self) -> int:
        return int(self.A.size)

    @property
    def moments(self) -> np.ndarray:
        """``(M0, M1, M2)``, ``(3,)``."""
        return np.array([self.M0, self.M1, self.M2])


def _as_f(f) -> np.ndarray:
    if isinstance(f, str | bytes) or (isinstance(f, list | tuple) and any(
            isinstance(x, str | bytes | bool) for x in f)):  # (numpy reads "0" and True)
        raise TissueError("f", f"must be two finite numbers, got {f!r}")
    try:
        f = np.asarray(f, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TissueError("f", f"must be two finite numbers, got {f!r}") from None
    if f.shape != (2,) or not np.all(np.isfinite(f)):
        raise TissueError("f", f"must be two finite numbers, got {f.tolist()}")
    if math.hypot(f[0], f[1]) > 1.0 + 1e-12:
        raise TissueError("f", f"|f| must be <= 1 (f = (g.d1, g.d2) of a unit g), got "
                               f"{math.hypot(f[0], f[1]):.6g}")
    return f


class DriftOperator:
    """SI Eq. 27 on one section: matrices assembled once, factorizations cached.

    ``K(f, D) = D L + Q M + k (f1 B1 + f2 B2)`` with ``L_ij = (grad phi_j, grad phi_i)``,
    ``M_ij = (phi_j, phi_i)``, ``(B_m)_ij = -(phi_j, d_m phi_i)``; load
    ``b = C_in ring - C_out phi(0)``.

    Parameters
    ----------
    section
        The cross-section.
    params
        The drift parameters.
    cache
        How many LU factorizations to keep (least recently used dropped).
    order
        1: P1 on the section's polygon (its nodes are the dofs); 2: P2, isoparametric and
        curved along the layers of disks and ellipses (:mod:`tissue._quadratic`; the dofs
        are the vertices, then the edge midpoints), straight P2 on other meshes and when
        the ring ``r0`` is not the section's ring of facets (then the wall is the polygon
        again: build the section with ``ring=r0``). The moment identities hold to
        round-off for both orders.

    Attributes
    ----------
    w
        Moment vectors ``(3, n_dofs)``: ``(M0, M1, M2) = w @ A`` (SI Eq. 24).
    wall
        Wall vectors ``(2, n_dofs)``: ``oint A n ds = wall @ A``.
    x
        Coordinates of the degrees of freedom, ``(2, n_dofs)``.
    basis
        The scikit-fem basis of the space (P1, or P2 curved or straight).
    D_res
        Smallest diffusivity the mesh resolves (module notes); below it ``A`` is
        extrapolated in ``D``.
    """

    def __init__(self, section: Section, params: DriftParams, *, cache: int = 8,
                 order: int = 1):
        for key, v, cls in (("section", section, Section), ("params", params, DriftParams)):
            if not isinstance(v, cls):  # (else an AttributeError deep in the assembly)
                raise TissueError(key, f"must be a {cls.__name__}, got {type(v).__name__}")
        if isinstance(order, bool) or order not in (1, 2):  # (True == 1)
            raise TissueError("order", f"must be 1 (P1) or 2 (P2), got {order!r}")
        self.section = section
        self.params = params
        self.order = int(order)
        if params.r0 >= section.inradius and not (
                section.ring is not None and math.isclose(params.r0, section.ring,
                                                          rel_tol=1e-12)):
            raise TissueError("r0", f"the ring r0 = {params.r0} is not inside the section "
                                    f"(distance from the centroid to the wall "
                                    f"{section.inradius:.6g})")
        if order == 1:
            space = section
            x = np.stack([section.x1, section.x2])
            wall = np.stack([section.wall_n1, section.wall_n2])
        else:
            space = section.quadratic
            aligned = section.ring is not None and math.isclose(params.r0, section.ring,
                                                                rel_tol=1e-12)
            if space.curved and not aligned:  # a ring cutting curved elements: straight P2
                space = quadratic_space(section, curved=False)
            x = np.stack([space.x1, space.x2])
        self._pattern, self._data = assemble_drift(space.basis)
        if order == 1:
            self.w = np.stack([section.w0, section.w1, section.w2])
        else:
            # w_k = M (1, x1, x2): the mass matrix's own quadrature, so int A = w0 @ A;
            # wall_m = L x_m = int d_m phi_j = oint phi_j n_m ds (grad x_m = e_m exactly in
            # the isoparametric space; the integrand times the Jacobian has degree 2)
            M, L = self.M, self.L
            self.w = np.stack([M @ np.ones(x.shape[1]), M @ x[0], M @ x[1]])
            wall = np.stack([L @ x[0], L @ x[1]])
        self.wall = wall
        self.x = x
        self.basis = space.basis
        self.ring = space.ring_load(params.r0)
        self.sink = space.point_load((0.0, 0.0))
        with np.errstate(over="ignore", invalid="ignore"):
            self.load = params.C_in * self.ring - params.C_out * self.sink
        if not np.all(np.isfinite(self.load)):
            raise TissueError("C_in", f"the source load overflows (C_in = {params.C_in:g}, "
                                      f"C_out = {params.C_out:g})")
        t_w, h_w = _wall_scales(section)
        self.D_res = params.k * max(_LAYER_FACTOR * t_w, h_w / _PECLET_WALL)
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = cache
        a = section.inradius
        rate = params.D / a**2 + params.k / a
        if params.Q < _MIN_TURNOVER * rate:
            raise TissueError("Q", f"Q = {params.Q:g} is below {_MIN_TURNOVER:g} of the "
                                   f"transport rate D/a^2 + k/a = {rate:g} (a = {a:g}): the "
                                   "steady state, M0 = (C_in - C_out)/Q, is singular in double "
                                   "precision")

    @property
    def n_dofs(self) -> int:
        """Number of degrees of freedom of the chosen space."""
        return int(self.w.shape[1])

    # -- matrices on one sparsity pattern ---------------------------------------------
    def _csc(self, data: np.ndarray) -> sp.csc_matrix:
        indices, indptr, n = self._pattern
        return sp.csc_matrix((data, indices, indptr), shape=(n, n))

    @property
    def L(self) -> sp.csc_matrix:
        """Stiffness ``(grad phi_j, grad phi_i)``, ``(n_dofs, n_dofs)``."""
        return self._csc(self._data[0])

    @property
    def M(self) -> sp.csc_matrix:
        """Mass ``(phi_j, phi_i)``, ``(n_dofs, n_dofs)``."""
        return self._csc(self._data[1])

    @property
    def B1(self) -> sp.csc_matrix:
        """Drift along ``x1``, ``-(phi_j, d_1 phi_i)``, ``(n_dofs, n_dofs)``."""
        return self._csc(self._data[2])

    @property
    def B2(self) -> sp.csc_matrix:
        """Drift along ``x2``, ``-(phi_j, d_2 phi_i)``, ``(n_dofs, n_dofs)``."""
        return self._csc(self._data[3])

    # -- linear algebra -------------------------------------------------------------
    def matrix(self, f, D: float) -> sp.csc_matrix:
        """``K(f, D)``, ``(n_dofs, n_dofs)``: a linear combination of the four data arrays
        on their shared pattern (no sparse additions)."""
        f = _as_f(f)
        p = self.params
        dL, dM, d1, d2 = self._data
        with np.errstate(over="ignore", invalid="ignore"):
            data = D * dL + p.Q * dM + p.k * (f[0] * d1 + f[1] * d2)
        if not np.all(np.isfinite(data)):
            key = max(("k", p.k), ("Q", p.Q), ("D", D), key=lambda kv: abs(kv[1]))[0]
            raise TissueError(key, f"the drift operator overflows (k = {p.k:g}, Q = {p.Q:g}, "
                                   f"D = {D:g})")
        return self._csc(data)

    def _lu(self, f: np.ndarray, D: float):
        key = (float(f[0]), float(f[1]), float(D))
        lu = self._cache.pop(key, None)
        if lu is None:
            try:
                lu = spla.splu(self.matrix(f, D))
            except RuntimeError as err:  # SuperLU: "Factor is exactly singular"
                raise TissueError("Q", f"the drift operator is singular ({err}): Q = "
                                       f"{self.params.Q:g}, D = {D:g}, k = "
                                       f"{self.params.k:g}") from None
        self._cache[key] = lu
        while len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return lu

    def diffusivities(self, D: float | None = None) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The diffusivities solved for ``D`` and the weights combining their fields."""
        D = self.params.D if D is None else float(D)
        if D >= self.D_res or self.D_res == 0.0:
            return (D,), (1.0,)
        Da, Db = self.D_res, 2.0 * self.D_res
        s = (D - Da) / (Db - Da)
        return (Da, Db), (1.0 - s, s)

    def field(self, f, load: np.ndarray | None = None, D: float | None = None) -> np.ndarray:
        """Nodal solution ``(n_dofs,)`` for direction ``f`` (and optional other load)."""
        f = _as_f(f)
        if load is None:
            rhs = self.load
        else:
            try:
                rhs = np.asarray(load, dtype=float)
            except (TypeError, ValueError):
                raise TissueError("load", f"must be a vector of numbers, got {load!r}") from None
            if rhs.shape != (self.n_dofs,) or not np.all(np.isfinite(rhs)):
                raise TissueError("load", f"need a finite load vector ({self.n_dofs},), got "
                                          f"shape {rhs.shape}")
        if D is not None:
            D = as_number("D", D, minimum=0.0)
        Ds, ws = self.diffusivities(D)
        with np.errstate(over="ignore", invalid="ignore"):
            A = sum(w * self._lu(f, d).solve(rhs) for d, w in zip(Ds, ws, strict=True))
        _check_finite(A, self.params)
        _check_balance(self.params, self.w[0] @ A, rhs)
        return A

    def solve(self, f) -> DriftSolution:
        """The steady solution and its moments for direction ``f`` ``(2,)``."""
        f = _as_f(f)
        Ds, ws = self.diffusivities()
        A = np.zeros(self.n_dofs)
        wf = np.zeros(2)
        with np.errstate(over="ignore", invalid="ignore"):  # refused below, by key
            for d, w in zip(Ds, ws, strict=True):
                Ad = self._lu(f, d).solve(self.load)
                A += w * Ad
                wf += w * d * (self.wall @ Ad)
            m = self.w @ A
            boundary = self.wall @ A
        _check_finite(np.concatenate([A, wf, m, boundary]), self.params)
        _check_balance(self.params, m[0], self.load)
        return DriftSolution(A=A, M0=float(m[0]), M1=float(m[1]), M2=float(m[2]),
                             boundary=boundary, wall_flux=wf, f=f, D_solved=Ds)


def _check_finite(A: np.ndarray, p: DriftParams) -> None:
    if not np.all(np.isfinite(A)):
        raise TissueError("Q", f"the drift solution overflows (C_in = {p.C_in:g}, C_out = "
                               f"{p.C_out:g}, Q = {p.Q:g}: M0 = (C_in - C_out)/Q)")


def _check_balance(p: DriftParams, M0: float, load: np.ndarray) -> None:
    """Refuse a solution that lost the mass balance ``Q M0 = sum(load)`` (see
    ``_BALANCE``): the drift outruns the turnover by more than double precision holds."""
    scale = float(np.sum(np.abs(load)))
    error = abs(p.Q * M0 - float(np.sum(load)))
    if error > _BALANCE * scale:
        raise TissueError("Q", f"the solve lost its precision: Q M0 = {p.Q * M0:.6g} against "
                               f"the sources' {float(np.sum(load)):.6g} (relative error "
                               f"{error / scale:.2g}, more than {_BALANCE:g}); the turnover "
                               f"Q = {p.Q:g} is too slow next to the drift k = {p.k:g} and "
                               f"diffusion D = {p.D:g}: raise Q, or lower k or D")


def _wall_scales(section: Section) -> tuple[float, float]:
    """Largest thickness of the first element layer at the wall (height of a boundary
    triangle over its wall edge) and longest wall edge."""
    m = section.mesh
    bf = m.boundary_facets()
    e = m.facets[:, bf]
    tri = m.t[:, m.f2t[0, bf]]
    p = m.p
    d = p[:, e[1]] - p[:, e[0]]
    ell = np.linalg.norm(d, axis=0)
    x = p[:, tri]
    area = 0.5 * np.abs((x[0, 1] - x[0, 0]) * (x[1, 2] - x[1, 0])
                        - (x[0, 2] - x[0, 0]) * (x[1, 1] - x[1, 0]))
    return float((2 * area / ell).max()), float(ell.max())


def solve_drift(section: Section, params: DriftParams, f, *, order: int = 1) -> DriftSolution:
    """Solve SI Eq. 27 with diffusion and no-flux wall on ``section`` for direction ``f``.

    Parameters
    ----------
    section
        The cross-section (e.g. ``disk(a, h, ring=r0, wall_layer=D/(2k))``).
    params
        ``k, Q, r0, C_in, C_out, D``.
    f
        ``(f1, f2) = (g.d1, g.d2)``, ``(2,)``.
    order
        1 (P1) or 2 (P2, curved on disks and ellipses: at equal accuracy of the moments a
        much coarser mesh, see ``benchmarks/bench_section_ngsolve.py``).

    Returns
    -------
    DriftSolution
        Field, moments ``M0, M1, M2``, wall integrals and wall flux.

    Notes
    -----
    For many directions on one section use :class:`DriftOperator` (assembled once) or
    :class:`tissue.DriftResponse` (interpolated in ``f``).
    """
    return DriftOperator(section, params, order=order).solve(f)
