"""Cross-sectional transport operator of a section and its Neumann eigenmodes.

Along the stem the section does not change, so the transport operator of SI Eqs. 36-47
splits into a section part and an axial part. The section part, on the P1 space of a
:class:`~tissue.Section`, is made of

- the mass matrix ``M_ij = int phi_i phi_j``;
- the Neumann stiffness ``K_ij = int grad phi_i . grad phi_j`` (no-flux epidermis: the
  natural condition of the weak form);
- the rotational advection of thigmotropism, ``div(A r omega e_theta)`` (SI Eq. 46), for
  ``omega = 1``: ``R_ij = int phi_i (r e_theta) . grad phi_j`` with
  ``r e_theta = (-x2, x1)``, divergence-free. This is the advective form
  ``v . grad A = div(A v)``; it rotates every P1 linear field exactly
  (``R x1 = -M x2``, ``R x2 = M x1``), so the linear profiles of SI Eqs. 37, 45 and the
  nutation profile turn without discretisation error. The rotation is tangent to the wall
  of a disk only; on other sections it crosses the epidermis (meant for discs, as SI Eq.
  46).

The generalised eigenproblem ``K phi = lambda M phi`` (dense, ``scipy.linalg.eigh(K, M)``;
fine for a few thousand dofs, refused up front by :func:`check_dense_size` when it would
not fit in memory) gives M-orthonormal modes ``Phi`` ``(n_dofs, n)`` with
``Phi^T M Phi = I``; mode 0 is the constant ``1/sqrt(area)``.

Truncation. A field ``f`` enters the axial problem only through its projection
``p_k = Phi_k^T M f``, and the moments ``int A, int x1 A, int x2 A`` of a state
``A = sum_k c_k Phi_k`` are ``sum_k c_k m_k`` with ``m_k = Phi_k^T (w0, w1, w2)``. Since
``w0 = M 1`` and ``w_i = M x_i`` exactly for P1, ``m_k`` are the projections of ``1, x1,
x2`` themselves, and ``sum_k p_k(x1)^2 = int x1^2 = I2`` (Parseval in the M-inner
product). Keeping the modes that carry all but a fraction ``tol`` of ``int 1^2``,
``int x1^2``, ``int x2^2`` therefore changes any moment of any state driven by linear
data by at most ``tol`` relative (Cauchy-Schwarz over the dropped modes, and ``|c_k|``
bounded by the data), exactly so without rotation, where modes evolve independently.
On a disk the continuous ``x1`` excites only the ``J1(j r/a) cos(theta)`` family with
weights ``8/(j^2 (j^2 - 1))`` (98.7 % in the first), but the mesh is not rotationally
symmetric, so the discrete ``x1`` spreads a little weight over many modes: measure with
:attr:`SectionModes.dropped`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from skfem import BilinearForm, asm
from skfem.helpers import dot, grad

from ._errors import TissueError, as_number

__all__ = ["SectionOperators", "SectionModes", "section_operators", "section_modes",
           "check_dense_size"]

#: Fixed cap of the dense section problems, bytes (the limit is the smaller of this and half
#: the memory available when the check runs).
DENSE_LIMIT_BYTES = 2 * 1024**3
# Peak of the dense mode solve in n^2 doubles: K and M (overwritten by LAPACK), the
# divide-and-conquer workspace (2 n^2), the kept eigenvectors and their weights.
_DENSE_COPIES = 6


def _available_bytes() -> float:
    """``MemAvailable`` of ``/proc/meminfo`` (Linux), else ``inf`` (only the fixed cap)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return float("inf")


def check_dense_size(n_dofs: int, copies: int = _DENSE_COPIES, what: str = "dense section "
                     "eigenproblem") -> None:
    """Refuse a dense ``(n_dofs, n_dofs)`` section problem that would not fit in memory.

    The estimate is ``copies * n_dofs^2 * 8`` bytes; the limit is the smaller of
    :data:`DENSE_LIMIT_BYTES` (2 GiB) and half of the memory available now.

    Raises
    ------
    TissueError
        (key ``h``: the mesh size set ``n_dofs``) with the estimate and the limit.
    """
    need = float(copies) * float(n_dofs) ** 2 * 8.0
    avail = 0.5 * _available_bytes()
    limit = min(float(DENSE_LIMIT_BYTES), avail)
    if need > limit:
        which = ("half the available memory" if avail < DENSE_LIMIT_BYTES
                 else "the fixed cap tissue._modes.DENSE_LIMIT_BYTES")
        raise TissueError("h", f"the section has {n_dofs:,} dofs: the {what} needs about "
                               f"{need / 1e9:.3g} GB ({copies} n^2 doubles), above the limit "
                               f"of {limit / 1e9:.3g} GB ({which}); use a coarser h "
                               f"(at most ~{int(math.sqrt(limit / (8.0 * copies))):,} dofs)")


@dataclass(frozen=True, eq=False)
class SectionOperators:
    """P1 matrices of a section, each ``(n_dofs, n_dofs)`` sparse CSR.

    Attributes
    ----------
    M
        Mass, ``int phi_i phi_j``.
    K
        Neumann stiffness, ``int grad phi_i . grad phi_j``.
    R
        Rotation for ``omega = 1``, ``int phi_i (-x2, x1) . grad phi_j`` (SI Eq. 46).
    """

    M: sp.csr_matrix
    K: sp.csr_matrix
    R: sp.csr_matrix


@BilinearForm
def _mass(u, v, w):
    return u * v


@BilinearForm
def _stiffness(u, v, w):
    return dot(grad(u), grad(v))


@BilinearForm
def _rotation(u, v, w):
    gu = grad(u)
    return (-w.x[1] * gu[0] + w.x[0] * gu[1]) * v


def section_operators(section) -> SectionOperators:
    """Assemble ``M, K, R`` on ``section.basis`` (default quadrature: exact for P1)."""
    b = section.basis
    return SectionOperators(M=asm(_mass, b).tocsr(), K=asm(_stiffness, b).tocsr(),
                            R=asm(_rotation, b).tocsr())


@dataclass(frozen=True, eq=False)
class SectionModes:
    """A set of M-orthonormal Neumann eigenmodes of a section (all, or a truncated set).

    Build with :func:`section_modes`.

    Attributes
    ----------
    section
        The :class:`~tissue.Section`.
    operators
        Its :class:`SectionOperators`.
    eigenvalues
        ``lambda_k`` of ``K phi = lambda M phi``, ``(K,)``, increasing.
    vectors
        Nodal values of the modes, ``(n_dofs, K)``, ``vectors.T @ M @ vectors = I``.
    index
        Position of each kept mode in the full spectrum, ``(K,)``.
    n_total
        Number of FEM modes (``n_dofs``).
    dropped
        Relative weight left out for ``1, x1, x2``, ``(3,)``:
        ``1 - sum_kept p_k(f)^2 / int f^2``. Zero (round-off) with all modes.
    tol
        The truncation tolerance, or ``None`` (all modes).
    """

    section: object
    operators: SectionOperators
    eigenvalues: np.ndarray
    vectors: np.ndarray
    index: np.ndarray
    n_total: int
    dropped: np.ndarray
    tol: float | None

    @property
    def K(self) -> int:
        """Number of modes."""
        return int(self.eigenvalues.size)

    @property
    def fields(self) -> np.ndarray:
        """The modes as section fields, ``(K, n_dofs)``."""
        return self.vectors.T

    @cached_property
    def moment_matrix(self) -> np.ndarray:
        """``m_k = (int Phi_k, int x1 Phi_k, int x2 Phi_k)``, ``(K, 3)``: the moments of a
        state ``c @ fields`` are ``c @ moment_matrix`` (SI Eq. 24)."""
        s = self.section
        return self.vectors.T @ np.stack([s.w0, s.w1, s.w2], axis=1)

    def project(self, f: np.ndarray) -> np.ndarray:
        """M-orthogonal projection ``Phi^T M f`` of a nodal field ``f`` ``(n_dofs,)``,
        ``(K,)``."""
        return self.vectors.T @ (self.operators.M @ np.asarray(f, float))

    def project_load(self, b: np.ndarray) -> np.ndarray:
        """Coefficients ``Phi^T b`` of a load vector ``b_i = int q phi_i`` ``(n_dofs,)``
        (the projection of the density ``q``), ``(K,)``."""
        return self.vectors.T @ np.asarray(b, float)

    def linear_profile(self, a1: float, a2: float, a0: float = 0.0) -> np.ndarray:
        """Coefficients ``(K,)`` of ``a0 + a1 x1 + a2 x2``: the Dirichlet profiles of light
        ``-kappa I (e1 x1 + e2 x2)`` (SI Eq. 37), nutation ``kappa (cos theta x1 +
        sin theta x2)`` and touch ``-kappa (cos psi_c x1 + sin psi_c x2)`` (SI Eq. 45).

        Exact in the M-inner product: ``p = Phi^T (a0 w0 + a1 w1 + a2 w2)``.
        """
        a1, a2, a0 = (as_number(k, v) for k, v in (("a1", a1), ("a2", a2), ("a0", a0)))
        m = self.moment_matrix
        return a0 * m[:, 0] + a1 * m[:, 1] + a2 * m[:, 2]

    def rotation(self) -> np.ndarray:
        """``W = Phi^T R Phi`` ``(K, K)``: the rotational advection of SI Eq. 46 for
        ``omega = 1`` in modal coordinates."""
        return self.vectors.T @ (self.operators.R @ self.vectors)

    def expand(self, coeffs: np.ndarray) -> np.ndarray:
        """Nodal values ``(..., n_dofs)`` of coefficients ``(..., K)``."""
        return np.asarray(coeffs) @ self.vectors.T

    def truncated(self, tol: float) -> SectionModes:
        """The smallest subset carrying all but ``tol`` of ``int 1``, ``int x1^2``,
        ``int x2^2`` each (see the module notes); degenerate partners are kept together."""
        return _select(self, tol)


def _dense_modes(section, ops: SectionOperators) -> tuple[np.ndarray, np.ndarray]:
    """All modes of the pencil ``K phi = lambda M phi`` by LAPACK's divide-and-conquer
    generalised symmetric solver (``scipy.linalg.eigh(K, M)``, driver ``gvd``), which
    returns ``Phi^T M Phi = I``. The sign of each mode is LAPACK's, except the constant
    mode, made positive."""
    check_dense_size(section.n_dofs)
    lam, Phi = sla.eigh(ops.K.toarray(), ops.M.toarray(), driver="gvd",
                        overwrite_a=True, overwrite_b=True, check_finite=False)
    if Phi[:, 0].sum() < 0:
        Phi[:, 0] *= -1
    lam[0] = max(lam[0], 0.0)
    return lam, Phi


def _weights(section, Phi: np.ndarray) -> np.ndarray:
    """Normalised squared projections of ``1, x1, x2``, ``(3, n)``."""
    s = section
    p = Phi.T @ np.stack([s.w0, s.w1, s.w2], axis=1)  # (n, 3)
    norms = np.array([s.area, s.I2, s.I1])
    return (p**2 / norms).T


def _select(modes: SectionModes, tol: float) -> SectionModes:
    tol = as_number("tol", tol, minimum=0.0)
    if not tol < 1.0:
        raise TissueError("tol", f"must be in [0, 1), got {tol}")
    w = _weights(modes.section, modes.vectors)  # (3, K)
    order = np.argsort(-w.max(axis=0), kind="stable")
    # dropped weight if the first j modes of `order` are kept: 1 - cumsum
    total = w.sum(axis=1, keepdims=True)
    kept_w = np.cumsum(w[:, order], axis=1) / total
    ok = np.all(1.0 - kept_w <= tol, axis=0)
    j = int(np.argmax(ok)) + 1 if ok.any() else order.size
    keep = np.zeros(modes.K, dtype=bool)
    keep[order[:j]] = True
    keep[0] = True  # the mean: carries int A (SI Eqs. 17, 20, 40-42)
    # keep near-degenerate partners (cos/sin pairs of a disk): rotation maps one onto the other
    lam = modes.eigenvalues
    scale = max(lam.max(), 1.0)
    for i in np.flatnonzero(keep):
        near = np.abs(lam - lam[i]) <= 1e-6 * max(lam[i], 1e-12 * scale)
        keep |= near
    idx = np.flatnonzero(keep)
    dropped = np.clip(1.0 - w[:, idx].sum(axis=1) / total[:, 0], 0.0, None)
    return SectionModes(section=modes.section, operators=modes.operators,
                        eigenvalues=modes.eigenvalues[idx], vectors=modes.vectors[:, idx],
                        index=modes.index[idx], n_total=modes.n_total, dropped=dropped,
                        tol=tol)


def section_modes(section, *, tol: float | None = 1e-6) -> SectionModes:
    """Neumann eigenmodes of a section, all of them or a truncated set.

    Parameters
    ----------
    section
        A :class:`~tissue.Section` (P1 mesh, centroid at 0, principal axes).
    tol
        Keep the fewest modes that carry all but ``tol`` (relative) of ``int 1``,
        ``int x1^2`` and ``int x2^2``: the moments of any state driven by linear profiles
        then change by at most ``tol`` relative (module notes). The default ``1e-6`` is far
        below the P1 error of the moments on practical meshes (``~(h/a)^2``: 1e-3 at
        ``h = a/20``) and keeps ~180 of 1,357 modes of a disk at ``h = a/20``. ``None``
        keeps all ``n_dofs`` modes (no modal truncation: the modal method is then exactly
        the tensor-product P1 x P1 discretisation).

    Returns
    -------
    SectionModes
        Eigenvalues ``(K,)`` and M-orthonormal vectors ``(n_dofs, K)``.

    Notes
    -----
    Dense ``O(n_dofs^3)``: about 0.2 s for 1,400 dofs, 12 s for 5,200.
    """
    check_dense_size(section.n_dofs)  # before assembling anything
    ops = section_operators(section)
    lam, Phi = _dense_modes(section, ops)
    n = lam.size
    w = _weights(section, Phi)
    full = SectionModes(section=section, operators=ops, eigenvalues=lam, vectors=Phi,
                        index=np.arange(n), n_total=n,
                        dropped=np.clip(1.0 - w.sum(axis=1), 0.0, None), tol=None)
    if tol is None:
        return full
    return full.truncated(tol)
