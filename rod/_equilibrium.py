"""Static equilibrium of a growing, loaded Kirchhoff rod in unilateral contact with rigid
obstacles (SI Secs. 1, 6, 8D-8G; Eqs. 3-13, 51, 56).

The pieces, one module each: the discrete residual and its loads (:mod:`rod._residual`),
the Newton tangent by transfer matrices (:mod:`rod._tangent`), Newton with line search
and load continuation (:mod:`rod._newton`), the contact active set
(:mod:`rod._active_set`) and the obstacles' geometry (:mod:`rod._obstacles`). This module
is the entry point, :class:`Equilibrium`, and its result, :class:`EquilibriumState`.

Unknowns: the nodal curvature ``u`` ``(n, 3)``; a multiplier ``lambda_j >= 0`` per node in
contact with a smooth obstacle surface (a pole, a block face: the discrete line load of
SI Eq. 8); ``(S_c, f_c)`` per sliding point contact (the corner edge of SI Sec. 6, an
isolated touch on a pole: SI Eq. 51). The solver finds an equilibrium, not necessarily a
stable one: warm starts follow the branch they start on, and a perfectly straight vertical
column past Greenhill's load stays straight.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _jit
from ._active_set import ActiveSet, contact_sets, refresh
from ._contact import Contact
from ._errors import EquilibriumError
from ._frames import FrameIntegrator, RodShape
from ._kinematics import Kinematics
from ._lie import rodrigues
from ._newton import contact_solve, free_solve, newton
from ._residual import Eval, Problem, disk_stiffness, evaluate, tail_quadrature

__all__ = ["Equilibrium", "EquilibriumState", "disk_stiffness"]

# A cold start that fails, its free rod penetrating an obstacle deeper than this (times L),
# is tried again by _STEPS steps of penetration continuation.
_SHALLOW = 1e-3
_STEPS = 6
# A warm solve that fails follows the change of the data from the guess's in substeps
# down to 1/_FOLLOW_MIN of it (at most 2 _FOLLOW_MIN substeps).
_FOLLOW_MIN = 64


def _between(p0: Problem, p1: Problem, t: float, W: np.ndarray) -> Problem:
    """The problem at ``t`` of the way from ``p0`` to ``p1`` (see Equilibrium._follow)."""
    if t >= 1.0:
        return p1
    from scipy.spatial.transform import Rotation  # deferred: scipy is ~40 MB to import

    def lin(a, b):
        return None if a is None and b is None else (
            (1 - t) * (0 if a is None else a) + t * (0 if b is None else b))

    gamma = lin(p0.gamma, p1.gamma)
    e_g = lin(p0.e_g, p1.e_g)
    e_g = e_g / np.linalg.norm(e_g) if np.linalg.norm(e_g) > 0 else p1.e_g
    R0 = np.eye(3) if p0.base_R is None else np.asarray(p0.base_R, float)
    R1 = np.eye(3) if p1.base_R is None else np.asarray(p1.base_R, float)
    base_R = None if p0.base_R is None and p1.base_R is None else \
        R0 @ rodrigues(t * Rotation.from_matrix(R0.T @ R1).as_rotvec())
    base_r = lin(None if p0.base_r is None else np.asarray(p0.base_r, float),
                 None if p1.base_r is None else np.asarray(p1.base_r, float))
    G = float(lin(p0.G, p1.G))
    q = Problem(lin(p0.uhat, p1.uhat), gamma, G, e_g, base_R, base_r, W @ gamma, None,
                lin(p0.tip, p1.tip), p1.shift, p1.compliance)
    return q.scaled(G)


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
        Resultant force and moment in global components, ``(n, 3)`` each (SI Eqs. 8-9).
        ``n`` at a node is its value just beyond the node, ``n(S_j+)``: it jumps by
        ``-f nu`` across each contact; at the tip ``n(L)`` is the tip load (0 if free).
    contact
        The contact carrying the largest force (:class:`~rod.Contact`), or ``None``: the
        single contact of the point-contact model (SI Sec. 6); see ``contacts`` for all.
    proximity
        Closest approach to each obstacle, ``tuple[Proximity, ...]`` in the order given
        (a property, computed on first access).
    residual
        ``max_j |K (u_j - uhat_j) - R_j^T m_j|`` and the contact conditions (closed
        gaps, ``r(S_c) = p``-type conditions): the equilibrium residual; the tip
        conditions hold by construction.
    iterations
        Newton iterations of this solve (0 when the guess already was in equilibrium).
    contacts
        One :class:`~rod.ContactSet` per obstacle, in the order given (empty sets for
        obstacles not touched): active nodes, ``S`` range, count, forces, total force,
        line load, winding angle about a pole.
    gap
        Least signed gap of the nodes over all obstacles (``inf`` without obstacles):
        ``>= -gap_tol`` for every converged solve.
    """

    u: np.ndarray
    shape: RodShape
    n: np.ndarray
    m: np.ndarray
    contact: Contact | None
    residual: float
    iterations: int
    contacts: tuple = ()
    gap: float = float("inf")
    _obstacles: tuple = field(default=(), repr=False)
    _gamma: np.ndarray | None = field(default=None, repr=False)
    _radius: float = field(default=0.0, repr=False)
    # the data solved for (rod._residual.Problem): a later warm solve that fails
    # directly follows the change of the data from here (Equilibrium._follow)
    _problem: object = field(default=None, repr=False)

    @cached_property
    def proximity(self) -> tuple:
        """Closest approach to each obstacle, ``tuple[Proximity, ...]`` in the order given
        (computed on first access: a root search per obstacle)."""
        return tuple(ob.proximity(self.shape, self._gamma, self._radius)
                     for ob in self._obstacles)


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
        Newton iterations allowed per solve (per contact active set).
    gap_tol
        A node penetrating an obstacle by less than this is taken as touching: every
        converged state has all node gaps ``>= -gap_tol``.
    jit
        Compiled kernels (numba) for the frames and the contact tangent: ``None`` (the
        default) switches to them once the numpy path has done about their start-up's
        worth of work (:mod:`rod._jit`), ``True`` from the first call, ``False`` never.
        Both paths agree to round-off.
    """

    def __init__(self, S: np.ndarray, K=(1.0, 1.0, 2.0 / 3.0), *, radius: float = 0.0,
                 order: int = 4, tol: float = 1e-10, max_iter: int = 30,
                 gap_tol: float = 1e-9, jit: bool | None = None):
        S = np.asarray(S, dtype=float)
        if S.size < 4:
            raise ValueError("the equilibrium solver needs at least 4 nodes")
        self.frames = FrameIntegrator(S, order, jit=jit)
        # the contact tangent's kernels: counts breakpoint steps of the numpy tangent
        self._contact_switch = _jit.Switch(_jit.contact, "CONTACT_THRESHOLD", jit)
        self.S, self.h, self.n = S, self.frames.h, S.size
        self.K = np.asarray(K, dtype=float)
        if self.K.shape != (3,) or np.any(self.K <= 0):
            raise ValueError(f"K must be three positive stiffnesses, got {K!r}")
        self.radius = float(radius)
        self.tol, self.max_iter, self.gap_tol = tol, max_iter, gap_tol
        self.W = tail_quadrature(self.n, self.h)
        self.kinematics = Kinematics(self.n, self.h, self.frames.order)
        self.length = float(S[-1] - S[0])

    @property
    def jit(self) -> bool | None:
        """The contact tangent's ``jit`` (the frames keep their own, ``frames.jit``)."""
        return self._contact_switch.jit

    @jit.setter
    def jit(self, value: bool | None) -> None:
        self._contact_switch.jit = value

    def contact_kernel(self, steps: int):
        """The compiled contact-tangent module for a tangent of ``steps`` breakpoint
        steps, or ``None`` for the numpy path (see ``jit``)."""
        return self._contact_switch(steps)

    def _problem(self, uhat, gamma, G, g_dir, base_R, base_r, tip_force=None) -> Problem:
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
        tip = None
        if tip_force is not None:
            tip = np.asarray(tip_force, dtype=float)
            if tip.shape != (3,) or not np.all(np.isfinite(tip)):
                raise ValueError(f"tip_force must be a finite (3,) vector, got {tip_force!r}")
        Gamma = self.W @ gamma
        p = Problem(uhat, gamma, float(G), e_g / norm, base_R, base_r, Gamma, None, tip)
        return p.scaled(float(G))

    # -- the discrete equations (no contact) --------------------------------------------

    def residual(self, u: np.ndarray, uhat: np.ndarray, gamma=1.0, G: float = 0.0,
                 g_dir=(0.0, 0.0, -1.0), base_R=None, base_r=None) -> np.ndarray:
        """The discrete equilibrium residual ``F_j = K (u_j - uhat_j) - R_j^T m_j(u)``,
        ``(n, 3)``, without contact (SI Eqs. 8-10 integrated from the free tip, Eq. 13)."""
        p = self._problem(uhat, gamma, G, g_dir, base_R, base_r)
        return evaluate(self, p, np.asarray(u, dtype=float)).F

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

    def _jacobian(self, p: Problem, u: np.ndarray, components=(0, 1, 2), eps: float = 1e-6,
                  central: bool = True, F0: np.ndarray | None = None) -> np.ndarray:
        comp = list(components)
        cols = [(j, c) for j in range(self.n) for c in comp]
        J = np.empty((self.n * len(comp), len(cols)))
        if not central and F0 is None:
            F0 = evaluate(self, p, u).F
        for k, (j, c) in enumerate(cols):
            up = u.copy()
            up[j, c] += eps
            Fp = evaluate(self, p, up).F[:, comp].ravel()
            if central:
                um = u.copy()
                um[j, c] -= eps
                J[:, k] = (Fp - evaluate(self, p, um).F[:, comp].ravel()) / (2 * eps)
            else:
                J[:, k] = (Fp - F0[:, comp].ravel()) / eps
        return J

    # -- the entry point -----------------------------------------------------------------

    def solve(self, uhat: np.ndarray, gamma=1.0, G: float = 0.0, g_dir=(0.0, 0.0, -1.0),
              base_R: np.ndarray | None = None, base_r: np.ndarray | None = None,
              obstacles=(), guess: EquilibriumState | None = None, *,
              tip_force=None) -> EquilibriumState:
        """Equilibrium under self-weight ``G``, a tip load, and frictionless unilateral
        contact with ``obstacles``.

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
            :class:`~rod.Corner` / :class:`~rod.Pole` instances, all solid at once: the
            contact set is found by an active-set iteration (:mod:`rod._active_set`):
            contacts are made where the rod would penetrate, kept while compressive,
            released when they would pull.
        guess
            The previous state: warm start of ``u``, of the active set and of its
            multipliers.
        tip_force
            Dead load ``(3,)`` at the tip, global components: ``n(L) = tip_force``
            instead of the free tip of SI Eq. 13 (keyword-only).

        Returns
        -------
        EquilibriumState

        Raises
        ------
        EquilibriumError
            Newton failed (the reason says why); :class:`ContactError` when no admissible
            contact set was found (the base inside an obstacle, a cycling active set,
            a rod tangent to the corner edge).
        """
        p = self._problem(uhat, gamma, G, g_dir, base_R, base_r, tip_force)
        obstacles = tuple(obstacles)
        if G == 0 and p.tip is None and not obstacles:
            return self._state(evaluate(self, p, p.uhat.copy()), p, obstacles, 0)
        total = 0
        u0 = p.uhat.copy() if guess is None else np.asarray(guess.u, dtype=float)
        warm = None
        if obstacles and guess is not None:
            active = ActiveSet.from_contacts(guess.contacts, len(obstacles))
            try:
                ev, it = self._warm(p, u0, active, obstacles)
                return self._state(ev, p, obstacles, total + it)
            except EquilibriumError as err:
                total += err.iterations
                warm = err
            if guess._problem is not None:
                try:  # follow the change of the data from the guess's, in substeps
                    ev, it = self._follow(guess, p, obstacles)
                    return self._state(ev, p, obstacles, total + it)
                except EquilibriumError as err:
                    total += err.iterations  # start again from the free rod
        ev, it = free_solve(self, p, u0, cold=guess is None)
        total += it
        if not obstacles:
            return self._state(ev, p, obstacles, total)
        active = ActiveSet()
        if not refresh(self, ev.shape, p.gamma, active, obstacles, release=False,
                       between=True):
            return self._state(ev, p, obstacles, total)
        depth = [np.maximum(-ob.node_gaps(ev.shape.r, self.radius), 0.0) for ob in obstacles]
        free = ev
        try:
            ev, it = contact_solve(self, p, ev.u, active, obstacles)
            return self._state(ev, p, obstacles, total + it)
        except EquilibriumError as err:
            total += err.iterations
            if not max(float(d.max()) for d in depth) >= _SHALLOW * self.length:
                if warm is not None:
                    raise type(warm)(f"{warm.reason} (warm start); from the free rod: "
                                     f"{err.reason}", warm.residual, total) from None
                raise
            first = err if warm is None else warm
        try:  # a deep penetration: reach the contact gradually
            ev, it = self._penetration_continuation(p, free, obstacles, depth, _STEPS)
        except EquilibriumError as err:
            raise type(first)(f"{first.reason}; penetration continuation failed too "
                              f"({err.reason})", first.residual,
                              total + err.iterations) from None
        return self._state(ev, p, obstacles, total + it)

    def _warm(self, p: Problem, u: np.ndarray, active: ActiveSet, obstacles):
        """Solve from ``u`` and the active set ``active`` (a copy is changed): contact
        Newton if any contact, else free Newton and the contacts it then makes. The
        contacts of a converged state roll onto their neighbours, they do not move by a
        node at once (see :func:`rod._active_set.refresh`)."""
        if active:
            return contact_solve(self, p, u, active.copy(), obstacles, moves=False)
        ev, it = newton(self, p, u)
        active = ActiveSet()
        if not refresh(self, ev.shape, p.gamma, active, obstacles, release=False,
                       between=True):
            return ev, it
        try:
            ev, more = contact_solve(self, p, ev.u, active, obstacles)
        except EquilibriumError as err:
            err.iterations += it
            raise
        return ev, it + more

    def _follow(self, guess: EquilibriumState, p: Problem, obstacles):
        """Continuation in the data from the guess's (``p0``) to ``p``: the problem at
        ``t`` in ``(0, 1]`` interpolates ``uhat``, ``gamma``, ``G``, gravity's direction,
        the tip load and the base position linearly and the base frame along the geodesic
        ``R0 exp(t log(R0^T R1))``; each substep is warm-started from the last one (its
        curvature and active set). Adaptive: a substep that fails is halved (down to
        ``1/_FOLLOW_MIN`` of the change), one that converges lets the next double. A time
        loop's step that changes the active set a lot at once (a point contact spreading
        into a wrap) is taken in smaller pieces than the loop's own.

        Returns ``(Eval, iterations)``; raises :class:`EquilibriumError`."""
        p0 = guess._problem
        u = np.asarray(guess.u, dtype=float)
        active = ActiveSet.from_contacts(guess.contacts, len(obstacles))
        t, dt, spent, steps = 0.0, 0.5, 0, 0
        while t < 1.0:
            t1 = min(1.0, t + dt)
            steps += 1
            try:
                ev, it = self._warm(_between(p0, p, t1, self.W), u, active, obstacles)
            except EquilibriumError as err:
                spent += err.iterations
                dt *= 0.5
                if dt < 1.0 / _FOLLOW_MIN or steps > 2 * _FOLLOW_MIN:
                    raise type(err)(f"{err.reason} (following the change of the data "
                                    f"from the guess, stuck at {t:.3g} of it)",
                                    err.residual, spent) from None
                continue
            spent += it
            t, u = t1, ev.u
            active = ev.active if ev.active is not None else ActiveSet()
            dt = min(2.0 * dt, 0.5)
        return ev, spent

    def _penetration_continuation(self, p: Problem, ev: Eval, obstacles, depth, steps: int):
        """Contact from a free rod that penetrates the obstacles deeply (a cold start):
        the nodes may first keep ``(1 - t)`` of their initial penetration ``depth``, ``t =
        1/steps .. 1``, each solve warm-started from the previous one, so that the contact
        set grows as in a quasi-static loading rather than appearing all at once."""
        spent = 0
        active = ActiveSet()
        for k in range(1, steps + 1):
            pk = p.shifted(tuple((1.0 - k / steps) * d for d in depth)) if k < steps else p
            refresh(self, ev.shape, p.gamma, active, obstacles, release=False,
                    between=k == steps, shift=pk.shift)
            try:
                ev, it = contact_solve(self, pk, ev.u, active, obstacles)
            except EquilibriumError as err:
                err.iterations += spent
                raise
            spent += it
            active = ev.active
        return ev, spent

    def _state(self, ev: Eval, p: Problem, obstacles, total: int) -> EquilibriumState:
        shape, gamma = ev.shape, ev.gamma
        sets = contact_sets(self, ev, obstacles)
        primary = None
        best = -1.0
        for cs in sets:
            if cs.count and cs.force.max() > best:
                i = int(np.argmax(cs.force))
                best, primary = float(cs.force[i]), cs[i]
        gap = min((float(ob.node_gaps(shape.r, self.radius).min()) for ob in obstacles),
                  default=float("inf"))
        return EquilibriumState(u=ev.u, shape=shape, n=ev.n, m=ev.m, contact=primary,
                                residual=ev.residual, iterations=total, contacts=sets, gap=gap,
                                _obstacles=obstacles, _gamma=gamma, _radius=self.radius,
                                _problem=dataclasses.replace(p, compliance=0.0))
