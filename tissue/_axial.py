"""Auxin transport along the stem from a source section, for any D >= 0 (SI Eqs. 36-47).

The problem
-----------
In current coordinates (section ``x = (x1, x2)``, current arc length ``s``) the auxin of
one stimulus obeys (SI Eqs. 36, 40, 46)::

    dA/dt + div(-D grad A + A v) = -Q A + q(x),    v = U sigma e_s + omega r e_theta,

with ``sigma = -1`` basipetal from a tip source, ``sigma = sign(s - s_c)`` both ways from a
contact or mid-stem source, ``q`` the source/sink density of SI Eqs. 40-42 (a section
field, the same at every ``s``), no flux through the epidermis, the Dirichlet profile
``A = a0 + a1 x1 + a2 x2`` on the source section (SI Eqs. 37, 45, nutation) and an outflow
condition (no diffusive flux) at the far end(s). ``D`` may differ across (``D_section``)
and along (``D_axial``) the stem.

Growth in material coordinates
------------------------------
The stem grows axially only (``G = diag(1, 1, 1 + g)``, SI Eq. 15): a material slice
``dS`` has current length ``gamma dS`` and an unchanged cross-section. ``U`` is the polar
transport speed relative to the tissue, so in material coordinates auxin moves at
``dS/dt = sigma U / gamma``. The auxin in a material slice is ``gamma A dS dx``; its
balance, with the axial flux ``J = sigma U A - D dA/ds`` through a material section and
``d/ds = (1/gamma) d/dS``, is::

    d(gamma A)/dt + d/dS(sigma U A - (D_axial/gamma) dA/dS)
        + gamma div_x(-D_section grad_x A + omega r e_theta A) = gamma (-Q A + q).   (*)

Expanding ``d(gamma A)/dt = gamma dA/dt + (dgamma/dt) A`` shows the dilution by growth:
a material slice stretching at the rate ``(dgamma/dt)/gamma`` dilutes its auxin at that
rate. For uniform growth ``gamma(t)`` the characteristic ``dS/dt = U/gamma`` and the
dilution give ``A = data(t0) exp(-Q (t - t0)) gamma(t0)/gamma(t)`` (tests/analytical_axial),
which the closed-form laws (delay ``(l - s)/U`` in current length, no dilution) match to
first order in the growth over one delay. ``dilution=False`` drops the
``(dgamma/dt) A`` term, for comparisons with them.

Separation
----------
The section operator ``L = Q + D_section K + omega R`` (:mod:`tissue._modes`) does not
depend on ``S``. In the M-orthonormal modes ``A = sum_k c_k(S, t) Phi_k(x)`` the problem
becomes one 1D problem per mode, coupled only through ``G = Q I + D_section diag(lambda) +
omega W`` ``(K, K)``; ``G = V diag(mu) V^-1`` (real and diagonal without rotation, complex
and well conditioned with it) makes them independent: ``z = V^-1 c``, one scalar 1D
advection-diffusion-reaction problem per ``mu_k``.

Axial discretisation
--------------------
P1 along ``S`` on the given grid (the rod's nodes or a refinement; the source is inserted
as a node). Streamline-upwind Petrov-Galerkin: test functions ``psi_i = phi_i + beta_e
sigma_e h_e phi_i'`` on element ``e`` with ``beta_e = (coth Pe - 1/Pe)/2``, ``Pe = U
gamma h/(2 D_axial)`` (the optimal 1D weight), applied to the whole residual (time
derivative and reaction included), hence consistent. At ``D_axial = 0`` exactly,
``beta = 1/2``: the upwind Petrov-Galerkin scheme of pure advection with inflow Dirichlet
data at the source, second order (its nodal stencil is centred at the element
midpoints). Weighted by ``gamma``, with ``beta`` set once from the initial ``gamma``, the
semi-discrete system per mode is::

    d/dt(P(gamma) z) + (C + K(gamma) + mu P(gamma)) z = P(gamma) 1 f,

``P`` the Petrov-Galerkin mass, ``C`` the advection, ``K`` the axial diffusion, all
tridiagonal; every mode shares them and only ``mu`` differs, so all modes are stacked into
one tridiagonal system of ``K n_ax`` unknowns (decoupled blocks) and factorised once by
LAPACK ``?gttrf`` while ``dt`` and ``gamma`` do not change.

Time stepping: Crank-Nicolson on the conservative form (the default; second order, but
only A-stable: stiff modes ``mu dt >> 1`` change sign each step) or TR-BDF2 with
``gamma = 2 - sqrt(2)`` (L-stable, second order; both stages share one matrix). The
Dirichlet data and ``gamma`` at the TR-BDF2 stage are linear interpolants.

Initial state: the discrete steady state for the data at ``t = 0`` (:meth:`steady`), the
'constant history' of the closed-form laws (SI Sec. 8C), so both start identically.

Cost (fem-mode fig5, 99 modes x 201 nodes): a TR-BDF2 step is two LAPACK ``?gttrs``
solves of the stacked system (0.23 ms each) and three stacked products; the 1D element
diagonals are computed once per ``gamma`` and shared by all modes
(:mod:`tissue._axial_elements`). This module is ~550 lines because it is one class and the
derivation of its scheme above.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import get_lapack_funcs, schur

from ._axial_elements import (
    _as_array,
    _beta,
    _check,
    _finite_or_refuse,
    _Stacked,
    _Tri,
    axial_grid,
)
from ._errors import TissueError, as_number

__all__ = ["AxialTransport", "axial_grid"]

_G = 2.0 - math.sqrt(2.0)  # TR-BDF2 stage fraction
_W2 = (1.0 - _G) / (2.0 - _G)  # = _G / 2: both stages share one matrix
# A stretch outside this range is no stem (and 5e-324 made the element lengths underflow)
_GAMMA_RANGE = (1e-6, 1e6)
# A Schur form whose strictly upper part is below this fraction of its largest diagonal
# entry is taken as diagonal: what is dropped is then a round-off-sized perturbation of G
# (~5 eps measured on a normal G), not a change of the model.
NORMAL_TOL = 1e-12


def _diagonalise(G: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``G = V diag(mu) V^-1``: the modes' decoupling (module notes, Separation).

    Without section diffusion (``D_section = 0``), or on a section whose modes the
    rotation maps among themselves, ``G = Q I + D_section diag(lambda) + omega W`` is
    normal (``W`` is skew) and its eigenvectors can be chosen orthonormal. LAPACK's
    ``geev`` does not choose them so where eigenvalues repeat (``W``'s come in pairs on a
    disk): it returns some basis of each eigenspace, seen as far from orthogonal as
    ``cond(V) = 24`` on a coarse disk. The complex Schur form ``G = Z T Z^H`` is diagonal
    for a normal ``G``, with ``Z`` unitary: it is taken when ``T`` is diagonal to
    ``NORMAL_TOL``, with ``V^-1 = Z^H`` exactly. Otherwise (a non-normal ``G``) the
    eigenvectors are ``geev``'s, as are real ones (a rotation too weak to leave the real
    line)."""
    mu, V = np.linalg.eig(G)
    if np.iscomplexobj(mu):
        T, Z = schur(G.astype(complex), output="complex")
        upper = np.abs(np.triu(T, 1)).max(initial=0.0)
        if upper <= NORMAL_TOL * np.abs(np.diag(T)).max():
            return np.diag(T).copy(), Z, Z.conj().T
    return mu, V, np.linalg.inv(V)


class AxialTransport:
    """Transport of one auxin field along the stem, in section modes x P1 along ``S``.

    Parameters
    ----------
    section_modes
        :class:`~tissue.SectionModes` of the section (all modes or a truncated set).
    S
        Axial grid in material arc length, ``(n_ax,)``, increasing, from the base ``0`` to
        ``L``: the rod's nodes or a refinement (:func:`axial_grid`). ``source`` is inserted
        if it is not a node (see :attr:`S`).
    U
        Polar transport speed relative to the tissue (current length per time), ``> 0``.
    Q
        Turnover, ``>= 0``.
    D_axial, D_section
        Diffusivity along and across the stem, ``>= 0``.
    omega
        Angular speed of the rotational flux ``omega r e_theta`` (SI Eq. 46).
    source
        Material arc length ``S_c`` of the source section (``L`` for a tip source).
    both_ways
        Flow away from the source on both sides (``sign(S - S_c)``, SI Eq. 46; use it for
        a source at the base too). Otherwise basipetal only: towards ``S = 0``, and no
        auxin above the source.
    production
        Load vector ``(n_dofs,)`` of the source/sink density ``q`` of SI Eqs. 40-42,
        ``b_i = int q phi_i`` per unit current length, e.g.
        ``C_in * section.ring_load(r0) - C_out * section.point_load()``.
    gamma
        Growth stretch at ``t = 0``: a number or ``(n_ax,)`` on :attr:`S`.
    scheme
        ``"cn"`` (Crank-Nicolson) or ``"trbdf2"``.
    dilution
        Keep the dilution by growth (module notes); ``False`` only with ``"cn"``.

    Attributes
    ----------
    S
        The axial grid ``(n_ax,)`` (the given one, with ``source`` inserted if needed:
        pass ``gamma_S`` to :meth:`step` when ``gamma`` is known on another grid).
    K
        Number of section modes.
    t
        Current time (advanced by committed steps).
    gamma
        Growth stretch on :attr:`S` at :attr:`t`, ``(n_ax,)``.
    condition
        Condition number of the eigenvectors of the modal section operator ``G`` (1
        without rotation).
    n_factorisations
        LU factorisations done so far (one per distinct ``(dt, gamma)``).

    Notes
    -----
    The state is expressed in :attr:`fields` ``(K, n_dofs)``: ``A(x, S) = coefficients(S)
    @ fields``. Set it with :meth:`steady`, advance with :meth:`step`.
    """

    def __init__(self, section_modes, S: np.ndarray, *, U: float, Q: float,
                 D_axial: float = 0.0, D_section: float = 0.0, omega: float = 0.0,
                 source: float, both_ways: bool = False,
                 production: np.ndarray | None = None, gamma: float | np.ndarray = 1.0,
                 scheme: str = "cn", dilution: bool = True):
        self.modes = section_modes
        self.U = _check("U", U, positive=True)
        self.Q = _check("Q", Q)
        self.D_axial = _check("D_axial", D_axial)
        self.D_section = _check("D_section", D_section)
        self.omega = as_number("omega", omega)
        if scheme not in ("cn", "trbdf2"):
            raise TissueError("scheme", f"must be 'cn' or 'trbdf2', got {scheme!r}")
        if scheme == "trbdf2" and not dilution:
            raise TissueError("dilution", "dilution=False needs scheme='cn'")
        self.scheme = scheme
        self.dilution = bool(dilution)
        self.both_ways = bool(both_ways)
        self._setup_grid(_as_array("S", S, 1), as_number("source", source))
        self._setup_section(production)
        rows = (np.arange(self.K)[:, None] * self.n_ax + self._fixed_idx[None, :]).ravel()
        self._fixed_flat = rows  # Dirichlet rows of the stacked system
        self._fixed_flat_up = rows[rows < self.K * self.n_ax - 1]  # their upper entries
        self._fixed_flat_lo = rows[rows > 0] - 1  # and their lower ones, T[row, row - 1]
        self._gamma_memo = None  # (inputs, result) of the last gamma given with gamma_S
        self.gamma = self._gamma_on_grid(gamma, None, "gamma")
        ge = 0.5 * (self.gamma[:-1] + self.gamma[1:])
        with np.errstate(over="ignore"):  # a subnormal D_axial: Pe = inf, beta = 1/2
            pe = (np.full(ge.shape, np.inf) if self.D_axial == 0
                  else self.U * ge * self._h / (2.0 * self.D_axial))
        self._beta_e = _beta(pe)
        self.t = 0.0
        self._z = np.zeros((self.K, self.n_ax), dtype=self._dtype)
        self._p = np.zeros(self.K)  # Dirichlet data at the current time, c-coordinates
        self._cache: dict = {}  # factorisations, insertion-ordered (oldest dropped)
        self._tris: dict = {}  # 1D element diagonals per gamma
        self._stacks: dict = {}  # the same, stacked for all modes
        self._interp_cache = None
        self._lapack = get_lapack_funcs(("gttrf", "gttrs"), dtype=self._dtype)
        self._pending = None
        self.n_factorisations = 0

    # -- set-up -------------------------------------------------------------------------

    def _setup_grid(self, S: np.ndarray, S_c: float) -> None:
        if S.ndim != 1 or S.size < 2 or not np.all(np.isfinite(S)) or np.any(np.diff(S) <= 0):
            raise TissueError("S", "the axial grid must be increasing, with 2 nodes or more")
        if not (S[0] - 1e-12 * (S[-1] - S[0]) <= S_c <= S[-1] + 1e-12 * (S[-1] - S[0])):
            raise TissueError("source", f"S_c = {S_c} is outside the stem [{S[0]}, {S[-1]}]")
        j = int(np.argmin(np.abs(S - S_c)))
        if abs(S[j] - S_c) > 1e-9 * (S[-1] - S[0]):
            S = np.sort(np.append(S, S_c))
            j = int(np.searchsorted(S, S_c))
        self.S = S
        self.source = float(S[j])
        self._js = j
        self._h = np.diff(S)
        mid = 0.5 * (S[:-1] + S[1:])
        self._sigma = np.where(mid > self.source, 1.0, -1.0)
        fixed = np.zeros(S.size, dtype=bool)
        fixed[j] = True
        if not self.both_ways:
            if j == 0:
                raise TissueError("source", "a basipetal source at the base carries nothing; "
                                            "use both_ways=True for a source at S = 0")
            fixed[j + 1:] = True  # no auxin above a basipetal source
        self._fixed = fixed
        self._fixed_idx = np.flatnonzero(fixed)
        self._dead = fixed.copy()
        self._dead[j] = False

    def _setup_section(self, production) -> None:
        m = self.modes
        lam = np.asarray(m.eigenvalues, float)
        K = lam.size
        if self.omega == 0.0:
            self._mu = self.Q + self.D_section * lam
            self._V = self._Vinv = None
            self._dtype = float
            self.condition = 1.0
        else:
            G = np.diag(self.Q + self.D_section * lam) + self.omega * m.rotation()
            mu, V, Vinv = _diagonalise(G)
            self._mu, self._V, self._Vinv = mu, V, Vinv
            # numpy's eig returns real arrays when every eigenvalue is real (a rotation so
            # weak, e.g. omega = 1e-128, that it vanishes next to Q): stay real then
            self._dtype = np.result_type(mu.dtype, V.dtype)
            self.condition = float(np.linalg.cond(V))
        if production is None:
            self._f = None
        else:
            b = _as_array("production", production)
            if b.shape != (m.vectors.shape[0],):
                raise TissueError("production", f"need a load vector of shape "
                                                f"({m.vectors.shape[0]},), got {b.shape}")
            self._f = self._to_z(m.project_load(b))
        self.K = K

    def _to_z(self, c: np.ndarray) -> np.ndarray:
        """Modal coefficients ``(K, ...)`` to eigen-coordinates of ``G``."""
        return c if self._Vinv is None else self._Vinv @ c

    def _to_c(self, z: np.ndarray) -> np.ndarray:
        return z if self._V is None else (self._V @ z).real

    def _gamma_on_grid(self, gamma, gamma_S, key: str) -> np.ndarray:
        if gamma_S is not None:
            gS, g = _as_array("gamma_S", gamma_S, 1), _as_array(key, gamma, 1)
            # the time loop passes the same stretch at the same abscissae every stage while
            # the stem does not grow: the same values again, the last result (read-only)
            memo_key = (gS.shape, g.shape, gS.tobytes(), g.tobytes())
            if self._gamma_memo is not None and self._gamma_memo[0] == memo_key:
                return self._gamma_memo[1]
            if gS.shape != g.shape or np.any(np.diff(gS) <= 0):
                raise TissueError("gamma_S", "need increasing abscissae, one per gamma value")
            g = np.interp(self.S, gS, g)
            self._check_gamma(g, key)
            g.flags.writeable = False
            self._gamma_memo = (memo_key, g)
            return g
        else:
            g = _as_array(key, gamma)
            if g.ndim == 0:
                g = np.full(self.n_ax, float(g))
            elif g.shape != (self.n_ax,):
                raise TissueError(key, f"need a number, ({self.n_ax},) values on the axial "
                                       f"grid, or gamma_S, got shape {g.shape}")
        self._check_gamma(g, key)
        return g

    @staticmethod
    def _check_gamma(g: np.ndarray, key: str) -> None:
        if not np.all(np.isfinite(g)) or np.any(g < _GAMMA_RANGE[0]) or np.any(
                g > _GAMMA_RANGE[1]):
            raise TissueError(key, f"the growth stretch must be in [{_GAMMA_RANGE[0]:g}, "
                                   f"{_GAMMA_RANGE[1]:g}] (current over material length)")

    # -- public properties ----------------------------------------------------------------

    @property
    def n_ax(self) -> int:
        """Number of axial nodes."""
        return int(self.S.size)

    @property
    def fields(self) -> np.ndarray:
        """The section fields the state is expressed in, ``(K, n_dofs)``."""
        return self.modes.fields

    @property
    def unknowns(self) -> int:
        """Modal unknowns evolved, ``K n_ax`` (the resolution is ``n_dofs n_ax``)."""
        return self.K * self.n_ax

    @property
    def state(self) -> np.ndarray:
        """Coefficients on the axial grid at the current time, ``(n_ax, K)``."""
        return self._to_c(self._z).T.copy()

    def profile(self, a1: float, a2: float, a0: float = 0.0) -> np.ndarray:
        """``profile_coeffs`` ``(K,)`` of the Dirichlet data ``a0 + a1 x1 + a2 x2``."""
        return self.modes.linear_profile(a1, a2, a0)

    # -- matrices -------------------------------------------------------------------------

    def _element_tris(self, gamma: np.ndarray) -> tuple[_Tri, _Tri]:
        """``P(gamma)`` and ``C + K(gamma)`` (module notes), tridiagonal ``(n_ax,)``, shared by
        all modes; cached for the last few ``gamma`` (a step uses up to three)."""
        key = gamma.tobytes()
        hit = self._tris.get(key)
        if hit is not None:
            return hit
        h, s, b = self._h, self._sigma, self._beta_e
        ge = 0.5 * (gamma[:-1] + gamma[1:])
        g = ge * h
        bs = 0.5 * b * s
        P = _Tri.from_elements(g * (1 / 3 - bs), g * (1 / 6 - bs), g * (1 / 6 + bs),
                               g * (1 / 3 + bs))
        U, k = self.U, self.D_axial / (ge * h)
        A = _Tri.from_elements(U * (-0.5 * s + b) + k, U * (0.5 * s - b) - k,
                               U * (-0.5 * s - b) - k, U * (0.5 * s + b) + k)
        if len(self._tris) >= 6:
            self._tris.pop(next(iter(self._tris)))
        self._tris[key] = (P, A)
        return P, A

    def _stacked(self, gamma: np.ndarray) -> tuple[_Stacked, _Stacked]:
        """``P(gamma)``, ``C + K(gamma)`` stacked for all modes, cached like the 1D ones."""
        key = gamma.tobytes()
        hit = self._stacks.get(key)
        if hit is None:
            P, A = self._element_tris(gamma)
            hit = (_Stacked(P, self.K), _Stacked(A, self.K))
            if len(self._stacks) >= 6:
                self._stacks.pop(next(iter(self._stacks)))
            self._stacks[key] = hit
        return hit

    def _apply_op(self, a: float, gE: np.ndarray, c: float, gA: np.ndarray,
                  z: np.ndarray) -> np.ndarray:
        """``(a P(gE) + c (C + K(gA) + mu P(gA))) z`` for ``z`` ``(K, n_ax)``, from the
        shared 1D diagonals (no ``(K, n_ax)`` diagonals are built): with ``gE = gA``,
        ``(a + c mu) (P z) + c (A z)``."""
        z = np.ascontiguousarray(z)
        PE, _ = self._stacked(gE)
        if c == 0.0:
            return a * PE.apply(z)
        PA, AA = self._stacked(gA)
        mu = self._mu[:, None]
        if gE is gA or np.array_equal(gE, gA):
            return (a + c * mu) * PA.apply(z) + c * AA.apply(z)
        return a * PE.apply(z) + c * (AA.apply(z) + mu * PA.apply(z))

    def _store(self, key, value) -> None:
        if len(self._cache) >= 4:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = value

    def _system(self, a: float, gE: np.ndarray, c: float, gA: np.ndarray):
        """Flat diagonals ``(K n - 1,), (K n,), (K n - 1,)`` of the stacked system
        ``a P(gE) + c (C + K(gA) + mu P(gA))`` with the Dirichlet rows, from the stacked
        1D diagonals (contiguous passes only)."""
        PE, _ = self._stacked(gE)
        PA, AA = self._stacked(gA)
        cmu = np.repeat(c * self._mu, self.n_ax)  # (K n,): row i belongs to mode i // n
        D = a * PE.d + c * AA.d + cmu * PA.d
        L = a * PE.l + c * AA.l + cmu[1:] * PA.l  # L[i] = T[i+1, i]: the mode of row i+1
        U = a * PE.u + c * AA.u + cmu[:-1] * PA.u  # U[i] = T[i, i+1]: the mode of row i
        D[self._fixed_flat] = 1.0
        U[self._fixed_flat_up] = 0.0
        L[self._fixed_flat_lo] = 0.0
        return L, D, U

    def _factor(self, a: float, gE: np.ndarray, c: float, gA: np.ndarray):
        """LAPACK ``?gttrf`` of the stacked system (:meth:`_system`), cached (a few keys:
        without growth the matrices of a step recur every step)."""
        key = (a, c, gE.tobytes(), gA.tobytes())
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        L, D, U = self._system(a, gE, c, gA)
        lu = self._lapack[0](L, D, U, overwrite_dl=1, overwrite_d=1, overwrite_du=1)
        if lu[-1] != 0:
            raise TissueError("dt", f"singular axial system (LAPACK info {lu[-1]})")
        self.n_factorisations += 1
        self._store(key, lu[:-1])
        return lu[:-1]

    def _production(self, gamma: np.ndarray) -> np.ndarray | float:
        """``P(gamma) 1 f`` ``(K, n_ax)``, or 0 without production."""
        if self._f is None:
            return 0.0
        P, _ = self._element_tris(gamma)
        return self._f[:, None] * P.rowsum()[None, :]

    def _solve(self, a, gE, c, gA, rhs: np.ndarray, data_z: np.ndarray) -> np.ndarray:
        """The stacked system's solution for ``rhs`` ``(K, n_ax)`` (a new array that the
        caller gives up: it is overwritten when it has the system's dtype and layout)."""
        lu = self._factor(a, gE, c, gA)
        if rhs.dtype != self._dtype or not rhs.flags.c_contiguous:
            rhs = np.array(rhs, dtype=self._dtype, order="C")
        rhs[:, self._fixed_idx] = 0.0
        rhs[:, self._js] = data_z
        x, info = self._lapack[1](*lu, rhs.reshape(-1, 1), overwrite_b=1)
        return x.reshape(self.K, self.n_ax)

    # -- API -------------------------------------------------------------------------------

    def _check_profile(self, p) -> np.ndarray:
        p = _as_array("profile_coeffs", p)
        if p.shape != (self.K,) or not np.all(np.isfinite(p)):
            raise TissueError("profile_coeffs", f"need ({self.K},) finite coefficients, "
                                                f"got shape {p.shape}")
        return p

    def steady(self, profile_coeffs: np.ndarray) -> None:
        """Set the state to the discrete steady state for constant Dirichlet data
        ``profile_coeffs`` ``(K,)`` and the current ``gamma`` (no growth before ``t``):
        the constant history of SI Sec. 8C. A step with the same data leaves it unchanged
        (to round-off) when nothing grows."""
        p = self._check_profile(profile_coeffs)
        g = self.gamma
        rhs = np.zeros((self.K, self.n_ax), dtype=self._dtype) + self._production(g)
        with np.errstate(over="ignore", invalid="ignore"):
            z = self._solve(0.0, g, 1.0, g, rhs, self._to_z(p))
        self._z = _finite_or_refuse(z, p, g)
        self._p = p.copy()
        self._pending = None

    def step(self, dt: float, profile_coeffs_new: np.ndarray, gamma=None, *,
             gamma_S: np.ndarray | None = None, commit: bool = True,
             at: np.ndarray | None = None):
        """Advance from :attr:`t` to ``t + dt`` with the Dirichlet data at ``t + dt``.

        Parameters
        ----------
        dt
            Time step, ``> 0``.
        profile_coeffs_new
            Source-section data at ``t + dt``, ``(K,)`` (:meth:`profile`).
        gamma
            Growth stretch at ``t + dt``: ``None`` (unchanged), a number, ``(n_ax,)`` on
            :attr:`S`, or values at the abscissae ``gamma_S`` (e.g. the rod nodes),
            interpolated linearly.
        commit
            ``False``: compute the step without accepting it (Heun's second stage needs
            the state at ``t + dt``); :meth:`commit` accepts it later.
        at
            With ``commit=False``: return the provisional coefficients at these material
            points ``(n_q,)`` only, as :meth:`coefficients` interpolates them.

        Returns
        -------
        None, or with ``commit=False`` the provisional coefficients ``(n_ax, K)`` on
        :attr:`S` (pass them as ``state`` to :meth:`coefficients`), or ``(n_q, K)`` at
        ``at``.
        """
        dt = _check("dt", dt, positive=True)
        p1 = self._check_profile(profile_coeffs_new)
        g0 = self.gamma
        g1 = g0 if gamma is None else self._gamma_on_grid(gamma, gamma_S, "gamma")
        z0 = self._z
        with np.errstate(over="ignore", invalid="ignore"):  # refused below, by key
            if self.scheme == "cn":
                z1 = self._cn(dt, g0, g1, z0, p1)
            else:
                z1 = self._trbdf2(dt, g0, g1, z0, p1)
        z1 = _finite_or_refuse(z1, p1, g1, dt)
        pending = (self.t + dt, z1, p1, g1)
        if commit:
            self._adopt(pending)
            return None
        self._pending = pending
        if at is not None and self._V is None:  # the same values, without (n_ax, K) first
            return self._coefficients(at, z1)
        state = self._to_c(z1).T.copy()
        return state if at is None else self.coefficients(at, state)

    def commit(self) -> None:
        """Accept the last provisional step (``step(..., commit=False)``)."""
        if self._pending is None:
            raise TissueError("commit", "no provisional step to commit")
        self._adopt(self._pending)

    def _adopt(self, pending) -> None:
        self.t, self._z, self._p, self.gamma = pending
        self._pending = None

    def _cn(self, dt, g0, g1, z0, p1):
        h = 0.5 * dt
        if self.dilution:
            gE0, gE1 = g0, g1
        else:
            gE0 = gE1 = 0.5 * (g0 + g1)
        rhs = self._apply_op(1.0, gE0, -h, g0, z0)
        if self._f is not None:
            rhs = rhs + h * (self._production(g0) + self._production(g1))
        return self._solve(1.0, gE1, h, g1, rhs, self._to_z(p1))

    def _trbdf2(self, dt, g0, g1, z0, p1):
        gs = g0 + _G * (g1 - g0)
        ps = self._p + _G * (p1 - self._p)
        c1 = 0.5 * _G * dt
        P0, A0 = self._stacked(g0)
        Pz0 = P0.apply(z0)  # used by both stages
        rhs = (1.0 - c1 * self._mu[:, None]) * Pz0 - c1 * A0.apply(z0)
        if self._f is not None:
            rhs = rhs + c1 * (self._production(g0) + self._production(gs))
        zs = self._solve(1.0, gs, c1, gs, rhs, self._to_z(ps))
        a_s = 1.0 / (_G * (2.0 - _G))
        a_0 = (1.0 - _G) ** 2 / (_G * (2.0 - _G))
        rhs = a_s * self._stacked(gs)[0].apply(zs) - a_0 * Pz0
        if self._f is not None:
            rhs = rhs + _W2 * dt * self._production(g1)
        return self._solve(1.0, g1, _W2 * dt, g1, rhs, self._to_z(p1))

    def _interp(self, S_query: np.ndarray):
        """Interval ``i`` and weight ``w`` of each query point, and the node indices when
        every point is a node (``w`` 0 or 1: the rod's nodes on a refined grid); the last
        query is cached (the rod asks at the same points every stage)."""
        Sq = _as_array("S_query", S_query, 1)
        key = Sq.tobytes()
        if self._interp_cache is not None and self._interp_cache[0] == key:
            return self._interp_cache[1]
        if Sq.ndim != 1 or np.any(Sq < self.S[0] - 1e-12) or np.any(Sq > self.S[-1] + 1e-12):
            raise TissueError("S_query", "query points must be a 1D array inside [0, L]")
        i = np.clip(np.searchsorted(self.S, Sq, side="right") - 1, 0, self.n_ax - 2)
        w = np.clip((Sq - self.S[i]) / self._h[i], 0.0, 1.0)
        nodes = i + (w > 0.5) if np.all((w == 0.0) | (w == 1.0)) else None
        self._interp_cache = (key, (i, w, nodes))
        return i, w, nodes

    def coefficients(self, S_query: np.ndarray, state: np.ndarray | None = None) -> np.ndarray:
        """Coefficients ``(n_q, K)`` at material points ``S_query`` ``(n_q,)`` (P1
        interpolation along ``S``): ``A(x, S_q) = coefficients @ fields``.

        ``state`` ``(n_ax, K)``: interpolate provisional coefficients from :meth:`step`
        instead of the current state.
        """
        if state is None:
            return self._coefficients(S_query, self._z)
        i, w, nodes = self._interp(S_query)
        c = np.asarray(state)
        if nodes is not None:  # the same values as the blend (weights 0 and 1), bitwise
            return c[nodes]
        return c[i] * (1.0 - w)[:, None] + c[i + 1] * w[:, None]

    def _coefficients(self, S_query: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Coefficients ``(n_q, K)`` at ``S_query`` of the eigen-coordinates ``z``
        ``(K, n_ax)``."""
        i, w, nodes = self._interp(S_query)
        zq = z[:, nodes] if nodes is not None else z[:, i] * (1.0 - w) + z[:, i + 1] * w
        return self._to_c(zq).T

    def moments(self, S_query: np.ndarray | None = None,
                state: np.ndarray | None = None) -> np.ndarray:
        """``(int A, int x1 A, int x2 A)`` over the section at ``S_query`` (default: the
        axial grid), ``(n_q, 3)`` (SI Eq. 24)."""
        Sq = self.S if S_query is None else S_query
        return self.coefficients(Sq, state) @ self.modes.moment_matrix

    def field(self, S_query: np.ndarray, state: np.ndarray | None = None) -> np.ndarray:
        """Nodal values of ``A`` on the section at ``S_query``, ``(n_q, n_dofs)``."""
        return self.coefficients(S_query, state) @ self.fields
