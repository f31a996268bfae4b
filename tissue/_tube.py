"""The 3D reference: the transport of :mod:`tissue._axial` solved directly on a tube mesh.

The stem (reference configuration, no growth: ``gamma = 1``) is the section extruded along
``S``: every prism (triangle x axial interval) is split into three P1 tetrahedra with the
diagonals of its quadrilateral faces chosen by the global node numbers, so neighbouring
prisms match (a conforming mesh). On it, with ``v = (-omega x2, omega x1, sigma U)``
(SI Eq. 46; ``sigma = -1`` basipetal, ``sign(S - S_c)`` both ways)::

    dA/dt + v . grad A - div(diag(D_section, D_section, D_axial) grad A) + Q A = 0,

no flux through the epidermis and the far end(s) (natural conditions), Dirichlet data
``a0 + a1 x1 + a2 x2`` on the source plane ``S = S_c``, and no auxin above a basipetal
source. Streamline-upwind Petrov-Galerkin on every tetrahedron: test ``v + tau b . grad v``
on the whole residual, ``tau = h_b/(2|b|) (coth Pe - 1/Pe)`` with the streamline length
``h_b = 2|b| / sum_a |b . grad phi_a|`` (``tau = 1/sum_a |b . grad phi_a|`` at ``D = 0``);
the residual's diffusion term, zero on P1 tetrahedra, is recovered (``_setup_recovery``),
else SUPG is only first order at ``D > 0``. This is an independent discretisation
(tetrahedra, skfem's 3D assembly, a 3D stabilisation) of the problem the modal method
solves in section modes x 1D elements.

Accuracy (measured, tests/test_tube.py): second order when space is refined as a whole,
but only first order in ``h_S`` at fixed ``h_x`` (a tetrahedron cannot hold the bilinear
``x S`` term: an ``O(h_x h_S)`` error, large for a thin stem unless ``h_S ~ h_x``), and
near a source whose profile breaks the no-flux condition (a linear profile at ``D > 0``:
the corner where source plane meets wall is singular) the error near the source converges
more slowly than the modal method's, which resolves that corner mode by mode.

Time stepping: Crank-Nicolson, each step a Jacobi-preconditioned BiCGSTAB solve started
from the current state (a sparse LU of a 104k-unknown tube took 202 s and 2.6 GB; the
Crank-Nicolson matrix is mass-dominated, so Jacobi-BiCGSTAB converges in tens of
iterations). The steady initial state (advection-dominated, not mass-dominated) is solved
by GMRES preconditioned with an incomplete LU.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, BilinearForm, ElementTetP1, MeshTet, asm
from skfem.helpers import dot, grad

from ._errors import TissueError, as_number
from ._modes import check_dense_size

__all__ = ["TubeTransport", "tube_mesh"]

_MAX_TUBE_UNKNOWNS = 2_000_000  # ~ 1 GB of sparse SUPG matrices and ILU fill


def tube_mesh(section, S: np.ndarray) -> MeshTet:
    """The section extruded through the planes ``S`` ``(n_ax,)``: nodes ``(x1, x2, S_j)``
    numbered plane by plane (node ``j n_sec + i`` is section node ``i`` on plane ``j``),
    ``3 n_tri (n_ax - 1)`` tetrahedra."""
    S = np.asarray(S, float)
    p2, t2 = section.mesh.p, np.sort(section.mesh.t, axis=0)  # a < b < c per triangle
    n_sec = p2.shape[1]
    n_ax = S.size
    p = np.vstack([np.tile(p2, (1, n_ax)), np.repeat(S, n_sec)[None, :]])
    a, b, c = t2
    tets = []
    for j in range(n_ax - 1):
        lo, hi = j * n_sec, (j + 1) * n_sec
        a0, b0, c0, a1, b1, c1 = a + lo, b + lo, c + lo, a + hi, b + hi, c + hi
        tets += [np.stack([a0, b1, c1, a1]), np.stack([a0, b0, b1, c1]),
                 np.stack([a0, b0, c0, c1])]
    t = np.concatenate(tets, axis=1)
    return MeshTet(p, t)


def _second_difference(S: np.ndarray, js: int, both_ways: bool) -> np.ndarray:
    """``-d^2/dS^2`` on the nodes ``S`` as a dense ``(n, n)`` matrix: 3-point differences
    inside, the ghost-point form for ``dA/dS = 0`` at the far ends, one-sided 4-point
    differences at the source node ``js`` (averaged over both sides when both exist)."""
    n = S.size
    D = np.zeros((n, n))
    h = np.diff(S)
    for i in range(1, n - 1):
        hl, hr = h[i - 1], h[i]
        D[i, i - 1:i + 2] = -2.0 / (hl + hr) * np.array([1 / hl, -1 / hl - 1 / hr, 1 / hr])
    D[0, :2] = -2.0 / h[0] ** 2 * np.array([-1.0, 1.0])
    D[-1, -2:] = -2.0 / h[-1] ** 2 * np.array([1.0, -1.0])
    rows = []
    for side in (-1, 1):
        idx = js + side * np.arange(4)
        if idx.min() < 0 or idx.max() >= n:
            continue
        if side == 1 and not both_ways:
            continue
        x = S[idx] - S[js]
        V = np.vander(x, 4, increasing=True).T  # V[k, m] = x_m^k
        w = np.linalg.solve(V, np.array([0.0, 0.0, 2.0, 0.0]))  # weights of A''(S_js)
        row = np.zeros(n)
        row[idx] = -w
        rows.append(row)
    if rows:
        D[js] = np.mean(rows, axis=0)
    return D


def _xi(pe: np.ndarray) -> np.ndarray:
    out = np.ones_like(pe)
    fin = np.isfinite(pe)
    small = fin & (pe < 1e-3)
    out[small] = pe[small] / 3.0
    mid = fin & ~small
    out[mid] = 1.0 / np.tanh(pe[mid]) - 1.0 / pe[mid]
    return out


class TubeTransport:
    """Transport on the 3D tube, P1 tetrahedra, SUPG, Crank-Nicolson (module notes).

    Parameters
    ----------
    section
        The :class:`~tissue.Section`.
    S
        Axial planes ``(n_ax,)``, increasing; ``source`` must be one of them.
    U, Q, D_axial, D_section, omega, source, both_ways
        As for :class:`~tissue.AxialTransport` (no growth, no production).
    rtol
        Relative residual tolerance of the iterative solves.

    Attributes
    ----------
    n_unknowns
        Number of nodes ``n_sec n_ax``.
    timings
        Wall times of the assembly, steady solve and steps, seconds.
    iterations
        BiCGSTAB iterations of the last step.
    """

    def __init__(self, section, S: np.ndarray, *, U: float, Q: float, D_axial: float = 0.0,
                 D_section: float = 0.0, omega: float = 0.0, source: float,
                 both_ways: bool = False, rtol: float = 1e-10):
        t0 = time.perf_counter()
        try:
            S = np.asarray(S, float)
        except (TypeError, ValueError):
            raise TissueError("S", f"must be an array of numbers, got {S!r}") from None
        if S.ndim != 1 or S.size < 2 or not np.all(np.isfinite(S)) or np.any(np.diff(S) <= 0):
            raise TissueError("S", "the axial planes must be increasing, 2 or more")
        source = as_number("source", source)
        U, Q = as_number("U", U, minimum=0.0, strict=True), as_number("Q", Q, minimum=0.0)
        D_axial = as_number("D_axial", D_axial, minimum=0.0)
        D_section = as_number("D_section", D_section, minimum=0.0)
        omega = as_number("omega", omega)
        js = int(np.argmin(np.abs(S - source)))
        if abs(S[js] - source) > 1e-12 * (S[-1] - S[0]):
            raise TissueError("source", f"S_c = {source} must be one of the axial planes")
        if not both_ways and js == 0:
            raise TissueError("source", "a basipetal source at the base carries nothing")
        if section.n_dofs * S.size > _MAX_TUBE_UNKNOWNS:
            raise TissueError("S", f"{section.n_dofs * S.size:,} tube unknowns, above "
                                   f"{_MAX_TUBE_UNKNOWNS:,} (the 3D reference is for "
                                   "verification on small tubes)")
        self.section, self.S, self.js = section, S, js
        self.U, self.Q, self.omega = float(U), float(Q), float(omega)
        self.D_axial, self.D_section = float(D_axial), float(D_section)
        self.rtol = float(rtol)
        self.mesh = tube_mesh(section, S)
        self.basis = Basis(self.mesh, ElementTetP1())
        n_sec = section.n_dofs
        self.n_sec, self.n_ax = n_sec, S.size
        self.n_unknowns = n_sec * S.size
        self._both_ways = bool(both_ways)
        self._assemble(both_ways)
        fixed = np.zeros(self.n_unknowns, dtype=bool)
        fixed[js * n_sec:(js + 1) * n_sec] = True
        if not both_ways:
            fixed[(js + 1) * n_sec:] = True
        self._fixed = fixed
        self._free = np.flatnonzero(~fixed)
        self._src = np.arange(js * n_sec, (js + 1) * n_sec)
        self.x = np.zeros(self.n_unknowns)
        self.t = 0.0
        self._cn = None
        self.iterations = 0
        self.timings = {"assembly": time.perf_counter() - t0, "steady": 0.0, "steps": 0.0}

    def _assemble(self, both_ways: bool) -> None:
        m = self.mesh
        p, t = m.p, m.t
        x = p[:, t]  # (3, 4, n_el)
        J = x[:, 1:, :] - x[:, :1, :]  # (3, 3, n_el): columns edges
        Jt = np.transpose(J, (2, 0, 1))  # (n_el, 3, 3) rows = coords, cols = edges
        G = np.linalg.inv(Jt)  # rows: gradients of barycentrics 1..3
        g = np.concatenate([-G.sum(axis=1, keepdims=True), G], axis=1)  # (n_el, 4, 3)
        cen = x.mean(axis=1)  # (3, n_el)
        sigma = np.where(cen[2] > self.S[self.js], 1.0, -1.0) if both_ways \
            else -np.ones(cen.shape[1])
        b = np.stack([-self.omega * cen[1], self.omega * cen[0], sigma * self.U], axis=1)
        bg = np.abs(np.einsum("ek,eak->ea", b, g)).sum(axis=1)  # sum_a |b . grad phi_a|
        nb = np.linalg.norm(b, axis=1)
        h_b = 2.0 * nb / bg
        d_eff = (self.D_section * (b[:, 0] ** 2 + b[:, 1] ** 2)
                 + self.D_axial * b[:, 2] ** 2) / nb**2
        with np.errstate(divide="ignore", over="ignore"):  # D -> 0: Pe = inf
            pe = np.where(d_eff > 0, nb * h_b / (2.0 * np.where(d_eff > 0, d_eff, 1.0)),
                          np.inf)
        tau = h_b / (2.0 * nb) * _xi(pe)
        nq = self.basis.X.shape[1]
        self._tau = tau
        sig_q = np.repeat(sigma[:, None], nq, axis=1)
        tau_q = np.repeat(tau[:, None], nq, axis=1)
        om, U, Q = self.omega, self.U, self.Q
        Ds, Da = self.D_section, self.D_axial

        def bgrad(w, f):
            gf = grad(f)
            return -om * w.x[1] * gf[0] + om * w.x[0] * gf[1] + w.sig * U * gf[2]

        @BilinearForm
        def mass(u, v, w):
            return u * v

        @BilinearForm
        def mass_supg(u, v, w):
            return u * w.tau * bgrad(w, v)

        @BilinearForm
        def advection(u, v, w):
            return bgrad(w, u) * (v + w.tau * bgrad(w, v))

        @BilinearForm
        def diffusion(u, v, w):
            gu, gv = grad(u), grad(v)
            return Ds * (gu[0] * gv[0] + gu[1] * gv[1]) + Da * gu[2] * gv[2]

        kw = dict(tau=tau_q, sig=sig_q)
        M0 = asm(mass, self.basis).tocsr()
        self._Mt = asm(mass_supg, self.basis, **kw).tocsr()
        Kd = asm(diffusion, self.basis).tocsr()
        self.M = (M0 + self._Mt).tocsr()
        self.A = (asm(advection, self.basis, **kw) + Kd + Q * self.M).tocsr()
        self._recover = Ds > 0 or Da > 0
        if self._recover:
            self._setup_recovery()

    def _setup_recovery(self) -> None:
        """The diffusion term of the SUPG residual, ``-div(D grad A)``, vanishes on each P1
        tetrahedron; dropping it costs consistency (an ``O(tau D lambda)`` error, first
        order: measured). It is recovered plane by plane and line by line,
        ``D_s M2^-1 K2 A - D_a A_SS`` with the consistent section mass (exact for a section
        eigenmode; a 3D ``M_L^-1 K3 A`` is O(1) wrong on these tetrahedra, whose gradients
        mix two planes, and lumped 2D masses leave an O(h) error, again first order; along
        ``S`` second differences, the ghost-point one at the far ends). Applied matrix-free
        (``M2^-1`` is dense). On the source plane: the section part as anywhere (zeroing it
        there, an O(1) inconsistency in the first layer, is first order again: measured);
        the axial part by one-sided 4-point differences (the average of both sides for a
        both-ways source, where ``A`` has a kink but ``A_SS`` is symmetric)."""
        sec = self.section
        check_dense_size(sec.n_dofs, copies=3, what="tube's recovered section diffusion")
        K2 = asm(BilinearForm(lambda u, v, w: dot(grad(u), grad(v))), sec.basis).toarray()
        M2 = asm(BilinearForm(lambda u, v, w: u * v), sec.basis).toarray()
        self._rec2 = np.linalg.solve(M2, K2).T  # X @ rec2 = (M2^-1 K2 X^T)^T, dense
        self._rec1 = _second_difference(self.S, self.js, self._both_ways)

    def _recovered(self, x: np.ndarray) -> np.ndarray:
        X = x.reshape(self.n_ax, self.n_sec)
        R = np.zeros_like(X)
        if self.D_axial:
            R += self.D_axial * (self._rec1 @ X)
        if self.D_section:
            R += self.D_section * (X @ self._rec2)
        return R.ravel()

    def apply(self, x: np.ndarray) -> np.ndarray:
        """The operator ``A x`` ``(n,)`` (Galerkin, SUPG and the recovered diffusion)."""
        y = self.A @ x
        if self._recover:
            y += self._Mt @ self._recovered(x)
        return y

    def _restricted(self, a: float, c: float, dinv: np.ndarray | None = None):
        """``(a M + c A)`` on the free nodes, as a linear operator, rows scaled by
        ``dinv``."""
        f, n = self._free, self.n_unknowns

        def mv(y):
            x = np.zeros(n)
            x[f] = y
            out = (a * (self.M @ x) + c * self.apply(x))[f]
            return out if dinv is None else dinv * out

        return spla.LinearOperator((f.size, f.size), matvec=mv)

    def _data(self, a1: float, a2: float, a0: float, values=None) -> np.ndarray:
        if values is not None:
            return np.asarray(values, float)
        s = self.section
        return a0 + a1 * s.x1 + a2 * s.x2

    def steady(self, a1: float = 0.0, a2: float = 0.0, a0: float = 0.0, *,
               values: np.ndarray | None = None) -> None:
        """The steady state for constant data ``a0 + a1 x1 + a2 x2`` on the source plane,
        or nodal ``values`` ``(n_sec,)`` there (GMRES, preconditioned by an incomplete LU
        of the sparse part of the operator)."""
        t0 = time.perf_counter()
        x = np.zeros(self.n_unknowns)
        x[self._src] = self._data(a1, a2, a0, values)
        f = self._free
        rhs = -self.apply(x)[f]
        A_ff = self.A[f][:, f].tocsc()
        ilu = spla.spilu(A_ff, drop_tol=1e-5, fill_factor=20)
        pre = spla.LinearOperator(A_ff.shape, ilu.solve)
        op = self._restricted(0.0, 1.0) if self._recover else A_ff
        y, info = spla.gmres(op, rhs, M=pre, rtol=self.rtol, restart=50, maxiter=200)
        if info != 0:
            raise TissueError("steady", f"GMRES did not converge (info {info})")
        x[f] = y
        self.x = x
        self.timings["steady"] += time.perf_counter() - t0

    def step(self, dt: float, a1: float = 0.0, a2: float = 0.0, a0: float = 0.0, *,
             values: np.ndarray | None = None) -> None:
        """One Crank-Nicolson step to ``t + dt`` with the data at ``t + dt`` (as for
        :meth:`steady`), by Jacobi-preconditioned BiCGSTAB."""
        t0 = time.perf_counter()
        f = self._free
        h = 0.5 * dt
        if self._cn is None or self._cn[0] != dt:
            L = (self.M + h * self.A).tocsr()
            # Jacobi preconditioning applied as a row scaling: the scaled system has a
            # unit diagonal, so BiCGSTAB's absolute breakdown tests (eps^2) do not fire
            # on the tiny entries of a thin tube's mass matrix
            dinv = 1.0 / L[f][:, f].diagonal()
            if self._recover:
                op = self._restricted(1.0, h, dinv)
            else:
                op = (sp.diags(dinv) @ L[f][:, f]).tocsr()
            self._cn = (dt, op, dinv)
        _, op, dinv = self._cn
        new = np.zeros(self.n_unknowns)
        new[self._src] = self._data(a1, a2, a0, values)
        # rhs = (M - h A) x_old - (M + h A) x_dirichlet_new, on the free rows
        rhs = dinv * (self.M @ (self.x - new) - h * self.apply(self.x + new))[f]
        count = [0]

        def cb(_):
            count[0] += 1

        y, info = spla.bicgstab(op, rhs, x0=self.x[f], rtol=self.rtol, maxiter=2000,
                                callback=cb)
        if info != 0:
            raise TissueError("dt", f"BiCGSTAB did not converge (info {info})")
        new[f] = y
        self.x = new
        self.t += dt
        self.iterations = count[0]
        self.timings["steps"] += time.perf_counter() - t0

    def moments(self) -> np.ndarray:
        """``(int A, int x1 A, int x2 A)`` on every plane ``S_j``, ``(n_ax, 3)``: the trace
        of a P1 tetrahedral field on a plane of nodes is the P1 field of the section."""
        s = self.section
        X = self.x.reshape(self.n_ax, self.n_sec)
        return X @ np.stack([s.w0, s.w1, s.w2], axis=1)

    @property
    def volume(self) -> float:
        """``int 1`` over the tube (a check of the mesh and its orientation)."""
        return float(asm(BilinearForm(lambda u, v, w: u * v), self.basis).sum())
