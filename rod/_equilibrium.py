"""Static equilibrium of a growing, loaded Kirchhoff rod (SI Secs. 1, 6, 8D).

In material arc length ``S`` with growth stretch ``gamma(S)`` (SI Eqs. 3-4, 8-10):

    r' = gamma d3,   d_i' = gamma u x d_i,   n' = -gamma G e_g - f_c nu delta(S - S_c),
    m' = -gamma d3 x n,   m = K1 (u1 - uhat1) d1 + K2 (u2 - uhat2) d2 + K3 (u3 - uhat3) d3,

with the base clamped (SI Eq. 12) and the tip free, ``n(L) = m(L) = 0`` (SI Eq. 13).
``G = rho g L^3 / E_b`` is the self-weight of SI Eq. 56 (per unit current length, hence
``gamma G`` per unit reference length), ``e_g`` the unit direction of gravity, ``K`` the
nondimensional stiffnesses (``(1, 1, 1/(1 + nu))`` for a disk).

Formulation. Without contact the free tip gives the force in closed form,
``n(S) = G e_g Gamma(S)``, ``Gamma(S) = int_S^L gamma``, and then the moment too:
``m(S) = int_S^L gamma d3 x n dS'`` depends on the shape only. The unknown is the nodal
curvature ``u`` ``(n, 3)`` of the whole rod, and the discrete equilibrium is

    F_j(u) = K (u_j - uhat_j) - R_j^T m_j(u) = 0,                         j = 0 .. n-1,

with the shape ``(r, R)`` from the fourth-order Magnus integrator on ``S`` and ``m_j``
from a fourth-order tail quadrature: the tip conditions hold by construction and
``max_j |F_j|`` (moment units, ``E_b / L``) is the equilibrium residual. A point contact
adds the force ``f_c nu`` at ``S_c`` (the moment ``(r_c - r) x f_c nu`` for ``S < S_c``)
and two geometric conditions (see :mod:`rod._contact`); ``S_c, f_c`` become unknowns.

Newton. Linearising ``F`` gives a linear two-point problem for the spatial rotation
``dpsi`` (``dR = [dpsi]_x R``) and moment ``dm``: ``dpsi' = gamma R du``, ``dpsi(0) = 0``,
``dm' = gamma ((n.d3) I - d3 n^T) dpsi``, ``dm(L) = 0``, with ``du`` from ``dF = -F``.
It is solved by linear shooting: second-order transfer matrices of every segment,
composed by the prefix-product scan of :func:`rod._lie.prefix_compose` (``log2 n``
batched products, no loop over nodes), and one ``3 x 3`` solve for ``dm(0)`` (an
``11 x 11`` one with contact). That tangent is the continuum one discretised at second
order, not the exact derivative of the fourth-order residual: Newton converges linearly
with a rate ``O(h^2)`` (~1e-4 for 200 nodes) instead of quadratically, two iterations
per quasi-static step (three with a contact), at a cost ``O(n)`` instead of a dense
``3n x 3n`` solve. A backtracking line search and load continuation in ``G`` (for cold
starts under heavy loads, and when Newton fails) make it robust. The solver finds an
equilibrium, not necessarily a stable one: warm starts follow the branch they start on,
and a perfectly straight vertical column past Greenhill's load stays straight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._contact import Contact, Proximity, point_at
from ._errors import ContactError, EquilibriumError
from ._frames import FrameIntegrator, RodShape
from ._lie import cross, hat, prefix_compose

__all__ = ["Equilibrium", "EquilibriumState", "disk_stiffness", "tail_quadrature"]

_I3 = np.eye(3)
# Backtracking halvings of the Newton step before giving up.
_LINE_SEARCH = 8
_STALL = 100.0
# Moment scale below which the residual is measured in absolute terms (a rod with no
# load at all has m = 0 and F = K (u - uhat)).
_MOMENT_FLOOR = 1e-6
# Round-off level of the residual, relative to |K u| + |m|: F_j = K (u_j - uhat_j) -
# R_j^T m_j cannot be made smaller than a few ulps of its terms.
_ROUND_OFF = 100 * np.finfo(float).eps
# A penetration is resolved by a contact at the corner when the rod comes within this
# many times its depth of the edge: a straight chord cutting a right-angled corner at
# distance e penetrates between e/sqrt(2) and e deep, while a rod whose tip first touches
# a face penetrates a little, far from the edge.
_LOCAL = 3.0
# Load-continuation schedules tried, in order, when a Newton solve fails.
_CONTINUATION = (4, 16)
# Cold starts take load steps of at most this much G l^3 (l the current length): a
# quarter of Greenhill's 7.84, so that each step stays on the branch it starts from.
_DIRECT = 2.0


def disk_stiffness(nu: float = 0.5) -> tuple[float, float, float]:
    """Nondimensional ``(K1, K2, K3)`` of a disk (SI Eq. 11 over ``E I``):
    ``K3 = mu J / (E I) = 1 / (1 + nu)`` since ``J = 2 I``, ``mu = E / (2 (1 + nu))``."""
    return 1.0, 1.0, 1.0 / (1.0 + nu)


def tail_quadrature(n: int, h: float) -> np.ndarray:
    """``(n, n)`` matrix ``W`` with ``(W f)_j ~ int_{S_j}^{S_{n-1}} f dS``, fourth order.

    Each segment integral is that of the cubic through the four nearest nodes,
    ``h/24 (-f_{k-1} + 13 f_k + 13 f_{k+1} - f_{k+2})``, one-sided at the two end
    segments; the rows sum them from the tip. Needs ``n >= 4``.
    """
    seg = np.zeros((n - 1, n))
    for k in range(1, n - 2):
        seg[k, k - 1:k + 3] = (-1.0, 13.0, 13.0, -1.0)
    seg[0, 0:4] = (9.0, 19.0, -5.0, 1.0)
    seg[n - 2, n - 4:n] = (1.0, -5.0, 19.0, 9.0)
    seg *= h / 24.0
    W = np.zeros((n, n))
    W[:-1] = np.cumsum(seg[::-1], axis=0)[::-1]
    return W


@dataclass(frozen=True)
class EquilibriumState:
    """One equilibrium configuration.

    Attributes
    ----------
    u
        Curvature in the local frame, ``(n, 3)``.
    shape
        Centreline and frames (:class:`~rod.RodShape`).
    n, m
        Resultant force and moment in global components, ``(n, 3)`` each (SI Eqs. 8-9);
        ``n`` jumps by ``-f_c nu`` across ``S_c``.
    contact
        The active point contact, or ``None``.
    proximity
        Closest approach to each obstacle, ``tuple[Proximity, ...]`` in the order given.
    residual
        ``max_j |K (u_j - uhat_j) - R_j^T m_j|`` (and ``|r_c - p|``-type contact
        conditions), the equilibrium residual; the tip conditions hold by construction.
    iterations
        Newton iterations of this solve (0 when the guess already was in equilibrium).
    """

    u: np.ndarray
    shape: RodShape
    n: np.ndarray
    m: np.ndarray
    contact: Contact | None
    proximity: tuple
    residual: float
    iterations: int


@dataclass
class _Problem:
    """The data of one solve: everything but the unknowns."""

    uhat: np.ndarray
    gamma: np.ndarray
    G: float
    e_g: np.ndarray
    base_R: np.ndarray | None
    base_r: np.ndarray | None
    Gamma: np.ndarray  # int_S^L gamma, (n,)
    n_w: np.ndarray  # weight part of n, (n, 3)

    def scaled(self, G: float) -> _Problem:
        return _Problem(self.uhat, self.gamma, G, self.e_g, self.base_R, self.base_r,
                        self.Gamma, G * self.Gamma[:, None] * self.e_g)


@dataclass
class _Active:
    """Geometry of a contact at one iterate."""

    obstacle: object
    index: int
    S: float
    f: float
    k: int
    x: float
    r: np.ndarray
    t: np.ndarray  # dr/dS at S_c
    d3: np.ndarray
    dd3: np.ndarray  # d d3/dS at S_c
    nu: np.ndarray
    N_r: np.ndarray
    N_d: np.ndarray
    c: np.ndarray
    Dc_r: np.ndarray
    Dc_d: np.ndarray
    H: np.ndarray  # nodes before the contact, (n,) bool


@dataclass
class _Eval:
    u: np.ndarray
    shape: RodShape
    m: np.ndarray
    n: np.ndarray
    F: np.ndarray
    active: _Active | None
    residual: float  # absolute: max |F_j| and |c|
    f_abs: float  # max |F_j|
    c_abs: float  # max |c| (0 without contact)
    scale: float  # moment scale max(|m|, _MOMENT_FLOOR)
    floor: float  # round-off level of F

    def merit(self, scale: float, length: float) -> float:
        """Residual relative to a given moment scale and the rod's length."""
        return max(self.f_abs / scale, self.c_abs / length)


def _times_hat(C: np.ndarray, v: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``C @ [v]_x`` for stacks ``C`` ``(n, 3, 3)`` and ``v`` ``(n, 3)`` or ``(3,)``,
    column by column (``[v]_x e_j = v x e_j``), written into ``out`` ``(n, 3, 3)``."""
    v = np.broadcast_to(v, (C.shape[0], 3))
    x, y, z = v[:, 0, None], v[:, 1, None], v[:, 2, None]
    out[:, :, 0] = z * C[:, :, 1] - y * C[:, :, 2]
    out[:, :, 1] = x * C[:, :, 2] - z * C[:, :, 0]
    out[:, :, 2] = y * C[:, :, 0] - x * C[:, :, 1]
    return out


def _block_scan(A: np.ndarray, B: np.ndarray):
    """Prefix products of ``[[A_k, 0], [B_k, I]]``, ``A`` ``(m, d, d)``, ``B`` ``(m, q, d)``.

    ``P_j = T_0 ... T_j = [[A_0 ... A_j, 0], [B'_j, I]]``, by the Hillis-Steele scan of
    :func:`rod._lie.prefix_compose` on the two nonzero blocks only:
    ``[[A1, 0], [B1, I]] [[A2, 0], [B2, I]] = [[A1 A2, 0], [B1 A2 + B2, I]]``.
    """
    A, B = A.copy(), B.copy()
    k, m = 1, A.shape[0]
    while k < m:
        B[k:] = B[:-k] @ A[k:] + B[k:]
        A[k:] = A[:-k] @ A[k:]
        k *= 2
    return A, B


class Equilibrium:
    """Static equilibrium solver on a fixed uniform material grid.

    Build once per discretisation, call :meth:`solve` at every time (warm-started from
    the previous state).

    Parameters
    ----------
    S
        Uniform material grid ``(n,)``, ``n >= 4``.
    K
        Nondimensional stiffnesses ``(K1, K2, K3)`` (SI Eqs. 10-11), positive.
    radius
        Stem radius ``a``, used by obstacles that see the stem's surface (the pole).
    order
        Order of the frame integrator (:class:`~rod.FrameIntegrator`).
    tol
        Convergence: residual below ``tol`` times the largest moment ``max |m|`` (or
        ``1e-6``, whichever is larger) plus its round-off level, ``100 eps (|K u| +
        |m|)``; contact conditions below ``tol L``.
    max_iter
        Newton iterations allowed per solve.
    gap_tol
        A rod penetrating an obstacle by less than this is taken as touching.
    """

    def __init__(self, S: np.ndarray, K=(1.0, 1.0, 2.0 / 3.0), *, radius: float = 0.0,
                 order: int = 4, tol: float = 1e-10, max_iter: int = 30,
                 gap_tol: float = 1e-9):
        S = np.asarray(S, dtype=float)
        if S.size < 4:
            raise ValueError("the equilibrium solver needs at least 4 nodes")
        self.frames = FrameIntegrator(S, order)
        self.S, self.h, self.n = S, self.frames.h, S.size
        self.K = np.asarray(K, dtype=float)
        if self.K.shape != (3,) or np.any(self.K <= 0):
            raise ValueError(f"K must be three positive stiffnesses, got {K!r}")
        self.radius = float(radius)
        self.tol, self.max_iter, self.gap_tol = tol, max_iter, gap_tol
        self.W = tail_quadrature(self.n, self.h)
        self.length = float(S[-1] - S[0])

    # -- the discrete equations ----------------------------------------------------------

    def _problem(self, uhat, gamma, G, g_dir, base_R, base_r) -> _Problem:
        uhat = np.asarray(uhat, dtype=float)
        if uhat.shape != (self.n, 3):
            raise ValueError(f"uhat must have shape ({self.n}, 3), got {uhat.shape}")
        gamma = np.array(np.broadcast_to(np.asarray(gamma, dtype=float), (self.n,)))
        e_g = np.asarray(g_dir, dtype=float)
        norm = np.linalg.norm(e_g)
        if not norm > 0:
            raise ValueError("g_dir must be a nonzero vector")
        if not (np.isfinite(G) and G >= 0):
            raise ValueError(f"G must be finite and >= 0, got {G!r}")
        Gamma = self.W @ gamma
        p = _Problem(uhat, gamma, float(G), e_g / norm, base_R, base_r, Gamma, None)
        return p.scaled(float(G))

    def _evaluate(self, p: _Problem, u: np.ndarray, spec=None) -> _Eval:
        shape = self.frames(u, p.gamma, base_R=p.base_R, base_r=p.base_r)
        R, r = shape.R, shape.r
        if p.G:
            w = self.W @ ((p.gamma * p.Gamma)[:, None] * R[:, :, 2])
            m = cross(w, p.G * p.e_g[None, :])
        else:
            m = np.zeros((self.n, 3))
        nf = p.n_w
        active = None
        if spec is not None:
            ob, index, Sc, fc = spec
            k, x, rc, t, tt = point_at(shape, p.gamma, Sc)
            nt = np.linalg.norm(t)
            d3 = t / nt
            dd3 = (tt - (tt @ d3) * d3) / nt
            nu, N_r, N_d = ob.direction(rc, d3)
            c, Dc_r, Dc_d = ob.constraint(rc, d3, self.radius)
            H = self.S < Sc
            Fc = fc * nu
            m[H] += cross(rc[None, :] - r[H], Fc[None, :])
            nf = nf.copy()
            nf[H] += Fc
            active = _Active(ob, index, Sc, fc, k, x, rc, t, d3, dd3, nu, N_r, N_d, c, Dc_r,
                             Dc_d, H)
        Ku = self.K * u
        F = Ku - self.K * p.uhat - np.einsum("nji,nj->ni", R, m)
        f_abs = float(np.abs(F).max())
        m_abs = float(np.abs(m).max())
        c_abs = 0.0 if active is None else float(np.abs(active.c).max())
        floor = _ROUND_OFF * (float(np.abs(Ku).max()) + m_abs)
        return _Eval(u, shape, m, nf, F, active, max(f_abs, c_abs), f_abs, c_abs,
                     max(m_abs, _MOMENT_FLOOR), floor)

    def _converged(self, ev: _Eval) -> bool:
        return (ev.f_abs <= self.tol * ev.scale + ev.floor
                and ev.c_abs <= (self.tol + _ROUND_OFF) * self.length)

    def _stalled(self, ev: _Eval) -> bool:
        """Within ``_STALL`` times the tolerance: when no step reduces the residual any
        more there, the iterate is converged to the round-off of the residual itself
        (seen at ~5 tol on heavy, strongly curved rods), not a failure to be restarted by
        continuation, which could jump to another branch."""
        return (ev.f_abs <= _STALL * (self.tol * ev.scale + ev.floor)
                and ev.c_abs <= _STALL * (self.tol + _ROUND_OFF) * self.length)

    def residual(self, u: np.ndarray, uhat: np.ndarray, gamma=1.0, G: float = 0.0,
                 g_dir=(0.0, 0.0, -1.0), base_R=None, base_r=None) -> np.ndarray:
        """The discrete equilibrium residual ``F_j = K (u_j - uhat_j) - R_j^T m_j(u)``,
        ``(n, 3)``, without contact (SI Eqs. 8-10 integrated from the free tip, Eq. 13)."""
        p = self._problem(uhat, gamma, G, g_dir, base_R, base_r)
        return self._evaluate(p, np.asarray(u, dtype=float)).F

    def jacobian(self, u: np.ndarray, uhat: np.ndarray, gamma=1.0, G: float = 0.0,
                 g_dir=(0.0, 0.0, -1.0), base_R=None, base_r=None, *,
                 components=(0, 1, 2), eps: float = 1e-6, central: bool = True) -> np.ndarray:
        """Finite-difference Jacobian ``dF/du`` of :meth:`residual` (no contact).

        ``components`` selects the curvature components differentiated and returned
        (``(0,)``: the ``u1`` block, ``(n, n)``); all three give ``(3n, 3n)`` in the order
        of ``u.ravel()``. Central differences (error ~``eps^2``; the residual is smooth)
        or forward ones (half the evaluations). ``F`` is the gradient of the elastic and
        gravitational energy in a ``gamma``-weighted metric: an equilibrium is stable when
        every eigenvalue is positive.
        """
        p = self._problem(uhat, gamma, G, g_dir, base_R, base_r)
        return self._jacobian(p, np.asarray(u, dtype=float), components, eps, central)

    def _jacobian(self, p: _Problem, u: np.ndarray, components=(0, 1, 2), eps: float = 1e-6,
                  central: bool = True, F0: np.ndarray | None = None) -> np.ndarray:
        comp = list(components)
        cols = [(j, c) for j in range(self.n) for c in comp]
        J = np.empty((self.n * len(comp), len(cols)))
        if not central and F0 is None:
            F0 = self._evaluate(p, u).F
        for k, (j, c) in enumerate(cols):
            up = u.copy()
            up[j, c] += eps
            Fp = self._evaluate(p, up).F[:, comp].ravel()
            if central:
                um = u.copy()
                um[j, c] -= eps
                J[:, k] = (Fp - self._evaluate(p, um).F[:, comp].ravel()) / (2 * eps)
            else:
                J[:, k] = (Fp - F0[:, comp].ravel()) / eps
        return J

    # -- Newton ------------------------------------------------------------------------

    def _tangent(self, p: _Problem, ev: _Eval):
        """Newton direction ``(du, dS_c, df_c)`` from the linearised two-point problem."""
        n, h = self.n, self.h
        R, d3, g, m, a = ev.shape.R, ev.shape.R[:, :, 2], p.gamma, ev.m, ev.active
        Kinv = 1.0 / self.K
        C = (R * (g[:, None, None] * Kinv)) @ R.transpose(0, 2, 1)
        fpsi = -g[:, None] * np.einsum("nij,nj->ni", R, ev.F * Kinv)
        nd = np.einsum("ni,ni->n", p.n_w, d3)
        B = g[:, None, None] * (nd[:, None, None] * _I3 - d3[:, :, None] * p.n_w[:, None, :])
        if a is None:
            d, q = 6, 1  # state (dpsi, dm); forcing columns: F
        else:
            d, q = 9, 7  # state (dpsi, dr, dm_weight); forcing: F, dr_c, dF_c
        A = np.zeros((n, d, d))
        _times_hat(C, m, A[:, :3, :3])
        A[:, :3, d - 3:] = C
        A[:, d - 3:, :3] = B
        Bq = np.zeros((n, d, q))
        Bq[:, :3, 0] = fpsi
        if a is not None:
            Fc = a.f * a.nu
            CH = C * a.H[:, None, None]
            _times_hat(CH, Fc, A[:, :3, 3:6])
            Bq[:, :3, 1:4] = -A[:, :3, 3:6]
            _times_hat(CH, a.r[None, :] - ev.shape.r, Bq[:, :3, 4:7])
            gd = g[:, None] * d3  # -gamma [d3]_x
            A[:, 3, 1], A[:, 3, 2] = gd[:, 2], -gd[:, 1]
            A[:, 4, 0], A[:, 4, 2] = -gd[:, 2], gd[:, 0]
            A[:, 5, 0], A[:, 5, 1] = gd[:, 1], -gd[:, 0]
        Ab, Bb = 0.5 * (A[:-1] + A[1:]), 0.5 * (Bq[:-1] + Bq[1:])
        # segment transfer z_{k+1} = Phi_k z_k + Psi_k xi, second order (xi = (1, q))
        Phi = h * Ab + (0.5 * h * h) * (Ab @ Ab)
        Phi[:, np.arange(d), np.arange(d)] += 1.0
        Psi = h * Bb + (0.5 * h * h) * (Ab @ Bb)
        w = np.zeros(d + q)
        w[d] = 1.0
        if a is None:
            # (M_j ... M_0)^T with M = [[Phi, Psi], [0, I]]: one prefix product of 7 x 7
            T = np.zeros((n - 1, d + q, d + q))
            T[:, :d, :d] = Phi.transpose(0, 2, 1)
            T[:, d:, :d] = Psi.transpose(0, 2, 1)
            T[:, d, d] = 1.0
            P = prefix_compose(T, inplace=True)
            X, Y = P[:, :d, :d], P[:, d:, :d]
            try:
                w[3:6] = np.linalg.solve(X[-1][3:6, 3:6].T, -Y[-1][0, 3:6])
            except np.linalg.LinAlgError:
                raise EquilibriumError("singular tangent (a buckling point?)",
                                       ev.residual) from None
            dS = df = 0.0
        else:
            X, Y = _block_scan(Phi.transpose(0, 2, 1), Psi.transpose(0, 2, 1))
            w, dS, df = self._contact_system(X, Y, w, a, ev.residual)
        # the state at node j + 1 is z_0 @ X[j] + xi @ Y[j]
        z = np.empty((n, d))
        z[0] = w[:d]
        z[1:] = np.einsum("a,jai->ji", w[:d], X) + np.einsum("a,jai->ji", w[d:], Y)
        dpsi, dm = z[:, :3], z[:, d - 3:]
        if a is not None:
            dm = dm.copy()
            qr, qF = w[d + 1:d + 4], w[d + 4:d + 7]
            Fc = a.f * a.nu
            extra = cross(np.broadcast_to(qr, (n, 3)) - z[:, 3:6], np.broadcast_to(Fc, (n, 3)))
            extra += cross(a.r[None, :] - ev.shape.r, np.broadcast_to(qF, (n, 3)))
            dm[a.H] += extra[a.H]
        du = (np.einsum("nji,nj->ni", R, dm + cross(m, dpsi)) - ev.F) * Kinv
        return du, dS, df

    def _contact_system(self, X, Y, w, a: _Active, merit):
        """The ``11 x 11`` system for ``x = (dm_weight(0), dr_c, dF_c, dS_c, df_c)``.

        Rows: ``dm(L) = 0``; ``dr_c = dr(S_c) + r'(S_c) dS_c``; ``dF_c = df_c nu +
        f_c (N_r dr_c + N_d dd3_c)``; the linearised contact conditions
        ``Dc_r dr_c + Dc_d dd3_c = -c``; with ``dd3_c = dpsi(S_c) x d3_c + d3_c' dS_c`` and
        the state at ``S_c`` interpolated linearly between its two nodes.
        """
        d = 9

        def lin(j):  # state at node j = L[j] @ x[:9] + z0[j]
            if j == 0:
                L = np.zeros((d, 9))
                L[6:9, 0:3] = _I3
                return L, np.zeros(d)
            return np.concatenate([X[j - 1][6:9], Y[j - 1][1:7]]).T, Y[j - 1][0]

        L_end, z_end = lin(self.n - 1)
        L0, z0 = lin(a.k)
        L1, z1 = lin(a.k + 1)
        Lc, zc = (1 - a.x) * L0 + a.x * L1, (1 - a.x) * z0 + a.x * z1
        Dpsi = -hat(a.d3)  # dpsi -> dpsi x d3_c
        M = np.zeros((11, 11))
        rhs = np.zeros(11)
        M[0:3, 0:9] = L_end[6:9]
        rhs[0:3] = -z_end[6:9]
        M[3:6, 3:6] = _I3
        M[3:6, 0:9] -= Lc[3:6]
        M[3:6, 9] = -a.t
        rhs[3:6] = zc[3:6]
        M[6:9, 6:9] = _I3
        M[6:9, 3:6] -= a.f * a.N_r
        M[6:9, 0:9] -= a.f * a.N_d @ Dpsi @ Lc[0:3]
        M[6:9, 9] = -a.f * a.N_d @ a.dd3
        M[6:9, 10] = -a.nu
        rhs[6:9] = a.f * a.N_d @ Dpsi @ zc[0:3]
        M[9:11, 3:6] = a.Dc_r
        M[9:11, 0:9] += a.Dc_d @ Dpsi @ Lc[0:3]
        M[9:11, 9] = a.Dc_d @ a.dd3
        rhs[9:11] = -a.c - a.Dc_d @ Dpsi @ zc[0:3]
        try:
            x = np.linalg.solve(M, rhs)
        except np.linalg.LinAlgError:
            raise EquilibriumError("singular contact tangent", merit) from None
        w[6:9] = x[0:3]
        w[10:16] = x[3:9]
        return w, float(x[9]), float(x[10])

    def _newton(self, p: _Problem, u: np.ndarray, contact=None):
        """Newton with backtracking from ``u`` (and ``contact = (obstacle, index, S_c,
        f_c)``). Returns ``(_Eval, iterations)``; raises :class:`EquilibriumError`."""
        ev = self._evaluate(p, u, contact)
        it = 0
        while not self._converged(ev):
            if it >= self.max_iter:
                raise EquilibriumError(f"no convergence in {it} Newton iterations",
                                      ev.residual, it)
            du, dS, df = self._tangent(p, ev)
            alpha = 1.0
            for _ in range(_LINE_SEARCH):
                spec = None
                if ev.active is not None:
                    a = ev.active
                    Sc = a.S + alpha * dS
                    if not self.S[0] <= Sc <= self.S[-1]:
                        alpha *= 0.5
                        continue
                    spec = (a.obstacle, a.index, Sc, a.f + alpha * df)
                with np.errstate(all="ignore"):
                    trial = self._evaluate(p, ev.u + alpha * du, spec)
                # both at the same moment scale, the larger: a contact creates the moment
                scale = max(ev.scale, trial.scale) if np.isfinite(trial.scale) else ev.scale
                merit = trial.merit(scale, self.length)
                if np.isfinite(merit) and (merit < ev.merit(scale, self.length)
                                           or self._converged(trial)):
                    break
                alpha *= 0.5
            else:
                exact = self._exact_step(p, ev) if ev.active is None else None
                if exact is not None:
                    trial = exact
                elif self._stalled(ev):
                    break  # converged to round-off a little above the tolerance
                else:
                    raise EquilibriumError("the Newton step does not reduce the residual "
                                           "(load step too large, or a singular tangent)",
                                           ev.residual, it)
            ev = trial
            it += 1
        return ev, it

    def _exact_step(self, p: _Problem, ev: _Eval) -> _Eval | None:
        """Fallback when the approximate tangent's step fails its line search: a Newton
        step with the finite-difference Jacobian of the whole residual (``3n`` evaluations
        and a dense solve, ~20 ms at 101 nodes). The approximate tangent contracts at a
        rate ~h^2 (a few iterations per step) but degrades near a singular configuration
        (a heavy rod near a fold), where the exact Jacobian still converges; failing
        there, the caller restarts by continuation, which may change branch."""
        u0 = ev.u.reshape(-1)
        F0 = ev.F.reshape(-1)
        eps = 1e-7 * max(1.0, float(np.abs(u0).max()))
        J = self._jacobian(p, ev.u, eps=eps, central=False, F0=ev.F)
        try:
            step = np.linalg.solve(J, -F0)
        except np.linalg.LinAlgError:
            return None
        alpha = 1.0
        for _ in range(_LINE_SEARCH):
            with np.errstate(all="ignore"):
                trial = self._evaluate(p, (u0 + alpha * step).reshape(ev.u.shape))
            scale = max(ev.scale, trial.scale) if np.isfinite(trial.scale) else ev.scale
            if np.isfinite(trial.f_abs) and (trial.merit(scale, self.length)
                                             < ev.merit(scale, self.length)
                                             or self._converged(trial)):
                return trial
            alpha *= 0.5
        return None

    def _free(self, p: _Problem, u: np.ndarray, cold: bool):
        """No-contact solve from ``u``.

        A cold start under a heavy load (``G l^3`` above ``_DIRECT``, ``l`` the current
        length) follows the primary branch from the unloaded rod by load continuation (at
        most 32 steps),
        rather than letting Newton from ``u = uhat`` land on whichever equilibrium is
        nearest (past Greenhill's load: the unstable, near-upright one). If Newton fails,
        load continuation from ``u = uhat`` with 4, then 16 load steps.
        """
        heavy = p.G * p.Gamma[0] ** 3
        if cold and heavy > _DIRECT:
            try:
                return self._continuation(p, min(math.ceil(heavy / _DIRECT), 32))
            except EquilibriumError:
                pass
        try:
            return self._newton(p, u)
        except EquilibriumError as err:
            if p.G == 0:
                raise
            first = err
        spent = first.iterations
        for steps in _CONTINUATION:
            try:
                ev, it = self._continuation(p, steps)
                return ev, spent + it
            except EquilibriumError as err:
                spent += err.iterations
        raise EquilibriumError(f"{first.reason}; load continuation in G failed too",
                               first.residual, spent)

    def _continuation(self, p: _Problem, steps: int):
        """Newton at ``G k / steps``, ``k = 1 .. steps``, each from the previous one."""
        v, spent = p.uhat, 0
        for k in range(1, steps + 1):
            try:
                ev, it = self._newton(p.scaled(p.G * k / steps), v)
            except EquilibriumError as err:
                err.iterations += spent
                raise
            spent, v = spent + it, ev.u
        return ev, spent

    # -- the entry point -----------------------------------------------------------------

    def solve(self, uhat: np.ndarray, gamma=1.0, G: float = 0.0, g_dir=(0.0, 0.0, -1.0),
              base_R: np.ndarray | None = None, base_r: np.ndarray | None = None,
              obstacles=(), guess: EquilibriumState | None = None) -> EquilibriumState:
        """Equilibrium under self-weight ``G`` and point contact with ``obstacles``.

        Parameters
        ----------
        uhat
            Intrinsic curvature ``(n, 3)`` in the local frame.
        gamma
            Growth stretch ``(n,)`` or a scalar.
        G
            Self-weight ``rho g L^3 / E_b`` (SI Eq. 56), ``>= 0``.
        g_dir
            Direction of gravity ``(3,)`` (normalised here), pointing down.
        base_R, base_r
            Clamped frame ``(3, 3)`` and position ``(3,)`` at ``S = 0`` (SI Eq. 12).
        obstacles
            :class:`~rod.Corner` / :class:`~rod.Pole` instances. At most one contact is
            active at a time: it is kept while its force ``f_c >= 0``, released when it
            would turn adhesive, and made when the free rod would penetrate an obstacle.
        guess
            The previous state (warm start of ``u`` and of the contact).

        Returns
        -------
        EquilibriumState

        Raises
        ------
        EquilibriumError
            Newton failed (the reason says why); :class:`ContactError` for a contact
            problem outside the model.
        """
        p = self._problem(uhat, gamma, G, g_dir, base_R, base_r)
        obstacles = tuple(obstacles)
        total = 0
        if G == 0 and not obstacles:
            ev = self._evaluate(p, p.uhat.copy())  # no load: u = uhat exactly
            return self._state(p, ev, obstacles, 0)
        u0 = p.uhat.copy() if guess is None else np.asarray(guess.u, dtype=float)
        c = None if guess is None else guess.contact
        if c is not None and c.obstacle < len(obstacles):
            try:
                ev, it = self._newton(p, u0, (obstacles[c.obstacle], c.obstacle, c.S, c.force))
                total += it
                if ev.active.f >= 0.0:
                    return self._accept(p, ev, obstacles, total)
                u0 = ev.u  # the force would turn adhesive: release
            except EquilibriumError as err:
                total += err.iterations  # e.g. the contact point slid off the tip: release
        ev, it = self._free(p, u0, cold=guess is None)
        total += it
        prox = self._proximity(p, ev, obstacles)
        gaps = [pr.gap for pr in prox]
        if not obstacles or min(gaps) >= -self.gap_tol:
            return self._state(p, ev, obstacles, total, prox)
        i = int(np.argmin(gaps))
        if abs(prox[i].feature_gap) > _LOCAL * -gaps[i] + self.gap_tol:
            raise ContactError(f"the free rod penetrates obstacle {i} by {-gaps[i]:.3g} at "
                               f"{abs(prox[i].feature_gap):.3g} from its edge: face contact "
                               "is not modelled (SI Sec. 6: point contact at the corner "
                               "only)", ev.residual, total)
        ev, it = self._newton(p, ev.u, (obstacles[i], i, prox[i].S, 0.0))
        total += it
        if ev.active.f < 0.0:
            raise ContactError(f"the free rod penetrates obstacle {i} (gap {gaps[i]:.3g} at "
                               f"S = {prox[i].S:.4g}) but the contact force would be "
                               f"adhesive (f_c = {ev.active.f:.3g})", ev.residual, total)
        return self._accept(p, ev, obstacles, total)

    def _proximity(self, p, ev, obstacles):
        return tuple(ob.proximity(ev.shape, p.gamma, self.radius) for ob in obstacles)

    def _accept(self, p, ev: _Eval, obstacles, total: int) -> EquilibriumState:
        """Check that nothing but the contact point touches an obstacle."""
        a = ev.active
        away = np.abs(self.S - a.S) > 2.0 * self.h
        for j, ob in enumerate(obstacles):
            gaps = ob.node_gaps(ev.shape.r, self.radius)
            if j == a.index:
                gaps = gaps[away]
            if gaps.size and gaps.min() < -self.gap_tol:
                raise ContactError(f"with contact on obstacle {a.index} at S_c = {a.S:.4g}, "
                                   f"the rod still penetrates obstacle {j} by "
                                   f"{-gaps.min():.3g}: only one point contact is modelled",
                                   ev.residual, total)
        return self._state(p, ev, obstacles, total)

    def _state(self, p, ev: _Eval, obstacles, total: int, prox=None) -> EquilibriumState:
        if prox is None:
            prox = self._proximity(p, ev, obstacles)
        contact = None
        if ev.active is not None:
            a = ev.active
            pr: Proximity = prox[a.index]
            contact = Contact(obstacle=a.index, S=a.S, force=a.f, direction=a.nu, point=a.r,
                              psi=pr.psi)
        return EquilibriumState(u=ev.u, shape=ev.shape, n=ev.n, m=ev.m, contact=contact,
                                proximity=prox, residual=ev.residual, iterations=total)
