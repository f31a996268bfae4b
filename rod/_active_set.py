"""The contact active set of the equilibrium solve: which contacts carry a force, and the
rules that add and release them (frictionless, unilateral: SI Eq. 51 generalised to a
distributed load, SI Eq. 8).

Two kinds of contact, both compressive (``f >= 0``) and both with their gap closed:

- nodal: node ``j`` on a smooth part of an obstacle (a pole's surface, a face of the
  block), force ``lambda_j nu_j``, condition ``g_j = 0``: the discrete line load of a rod
  wrapped on a pole or lying on a face, one unknown per node;
- sliding: a point ``S_c`` between nodes, force ``f nu``, two conditions on ``r(S_c)``,
  ``d3(S_c)`` (:mod:`rod._obstacles`), unknowns ``(S_c, f)``: the corner edge (SI Sec. 6),
  and an isolated touch on a pole, where a node-bound contact would misplace the force by
  up to ``h/2``.

Rules (a primal-dual active-set iteration inside Newton): after each Newton step, nodes
that penetrate an obstacle by more than ``gap_tol`` are added; a contact whose multiplier
is negative (it would pull) is released; a nodal face contact that slid off its face is
released. A penetration is classified by the obstacle (``classify``): the block's edge
when the rod cuts the corner, a sliding point on a pole when the touch is point-like
(the rod curves less than the pole), nodal otherwise; a sliding pole contact whose
neighbouring nodes penetrate (the rod starts wrapping) becomes nodal contacts at its two
nodes, its force split linearly. A warm start takes the active set and the multipliers of
the guess (:meth:`ActiveSet.from_contacts`).

One module of ~480 lines: the rules that add, move, spread and release contacts keep one
set of invariants of :class:`ActiveSet` between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._contact import ContactSet
from ._errors import ContactError
from ._hermite import frame_at, point_at

__all__ = ["ActiveSet", "Sliding", "refresh", "contact_sets"]

# A nodal contact on a pole with no other contact within this many nodes is an isolated
# touch (a sliding point when point-like), not part of a wrap.
_ISOLATED = 3


@dataclass
class Sliding:
    """A sliding point contact: obstacle index, feature, ``S_c``, ``f_c``."""

    ob: int
    feature: int
    S: float
    f: float


@dataclass
class ActiveSet:
    """Nodal contacts (arrays ``(n_A,)``, sorted by node) and sliding ones."""

    ob: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    node: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    feature: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    lam: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sliding: list = field(default_factory=list)

    @property
    def n_nodal(self) -> int:
        return int(self.node.size)

    def __bool__(self) -> bool:
        return bool(self.node.size or self.sliding)

    def copy(self) -> ActiveSet:
        return ActiveSet(self.ob.copy(), self.node.copy(), self.feature.copy(),
                         self.lam.copy(), [Sliding(s.ob, s.feature, s.S, s.f)
                                           for s in self.sliding])

    def stepped(self, alpha: float, dlam: np.ndarray, dsl: np.ndarray) -> ActiveSet:
        """The active set moved by ``alpha`` times a Newton step (``dsl`` ``(n_s, 2)``)."""
        return ActiveSet(self.ob, self.node, self.feature, self.lam + alpha * dlam,
                         [Sliding(s.ob, s.feature, s.S + alpha * d[0], s.f + alpha * d[1])
                          for s, d in zip(self.sliding, dsl, strict=True)])

    def signature(self) -> tuple:
        return (tuple(zip(self.ob.tolist(), self.node.tolist(), strict=True)),
                tuple((s.ob, s.feature) for s in self.sliding))

    def add_nodal(self, ob: int, nodes, features, lam=None) -> None:
        nodes = np.asarray(nodes, dtype=int)
        lam = np.zeros(nodes.size) if lam is None else np.asarray(lam, float)
        self.ob = np.concatenate([self.ob, np.full(nodes.size, ob)])
        self.node = np.concatenate([self.node, nodes])
        self.feature = np.concatenate([self.feature, np.asarray(features, dtype=int)])
        self.lam = np.concatenate([self.lam, lam])
        order = np.lexsort((self.ob, self.node))
        self.ob, self.node = self.ob[order], self.node[order]
        self.feature, self.lam = self.feature[order], self.lam[order]

    def keep(self, mask: np.ndarray) -> None:
        self.ob, self.node = self.ob[mask], self.node[mask]
        self.feature, self.lam = self.feature[mask], self.lam[mask]

    @classmethod
    def from_contacts(cls, contacts, n_obstacles: int) -> ActiveSet:
        """The active set of a previous state's contact sets (warm start)."""
        a = cls()
        for cs in contacts or ():
            if cs.obstacle >= n_obstacles:
                continue
            nodal = cs.nodes >= 0
            if nodal.any():
                a.add_nodal(cs.obstacle, cs.nodes[nodal], cs.feature[nodal], cs.force[nodal])
            a.sliding += [Sliding(cs.obstacle, int(ft), float(S), float(f)) for S, f, ft in
                          zip(cs.S[~nodal], cs.force[~nodal], cs.feature[~nodal], strict=True)]
        return a


def _runs(mask: np.ndarray) -> list[np.ndarray]:
    """Contiguous runs of ``True`` in a boolean array, as index arrays."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return []
    return np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)


def refresh(eq, shape, gamma, active: ActiveSet, obstacles, *, release: bool,
            between: bool, single: bool = False, depth: float = 0.0, shift=None,
            moves: bool = True, avoid=None) -> bool:
    """Update ``active`` in place from the iterate ``shape``; ``True`` if it changed.

    ``release``: drop contacts with a negative multiplier. ``between``: the iterate is
    converged: also look for penetrations between nodes (Hermite closest points, a
    polynomial root search per obstacle), spread sliding pole contacts whose neighbours
    penetrate, and collapse a pole's only nodal contact into a sliding one. ``single``:
    one change at a time, the deepest penetration first, else the most pulling contact
    (used once bulk updates have cycled). ``depth``: only
    penetrations deeper than this are added (mid-Newton, ten times the current contact
    residual: a step's overshoot is not a contact). ``shift``: per obstacle, the
    penetration each node is still allowed (a cold start's continuation). ``moves``: a
    point-like nodal contact next to penetrating nodes may move to the deepest of them
    (:func:`_moved`); else they join it (a warm start: a touch carrying its force rolls
    onto the next node continuously, and the end it leaves peels off when it pulls).
    ``avoid``: with ``single``, signatures (:meth:`ActiveSet.signature`) already visited:
    the change made is the first, in the order of the rule above, that leads to a set not
    among them (:func:`_unseen`), if there is one.
    """
    changed = False
    n, S, r, tol = eq.n, eq.S, shape.r, eq.gap_tol
    for j, ob in enumerate(obstacles):
        mine = active.ob == j
        if mine.any():
            off = np.zeros(active.n_nodal, dtype=bool)
            off[mine] = ~ob.holds(r[active.node[mine]], active.feature[mine])
            if off.any():
                active.keep(~off)
                changed = True
    for s in list(active.sliding):
        if s.S >= S[-1] - 1e-9 * eq.h:  # slid onto the tip: an end contact
            active.sliding.remove(s)
            feat = obstacles[s.ob].face_of(r[-1:])
            active.add_nodal(s.ob, [n - 1], feat, [max(s.f, 0.0)])
            changed = True
    gaps = []
    for j, ob in enumerate(obstacles):
        g = ob.node_gaps(r, eq.radius)
        if g[0] < -tol:
            raise ContactError(f"the clamped base is inside obstacle {j} (gap {g[0]:.3g})")
        gaps.append(g if shift is None else g + shift[j])
    if single:  # one change: the deepest penetration, else the most pulling contact
        if avoid and _unseen(eq, shape, gamma, active, obstacles, gaps, release, between,
                             moves, avoid):
            return True
        worst = None
        for j, g in enumerate(gaps):
            pen = np.where(~_on(active, j, n) & (np.arange(n) > 0), g, np.inf)
            k = int(np.argmin(pen))
            if pen[k] < -tol and (worst is None or pen[k] < worst[2]):
                worst = (j, k, pen[k])
        if worst is not None:
            pen = np.zeros(n, dtype=bool)
            pen[worst[1]] = True
            _add(eq, shape, gamma, active, worst[0], obstacles[worst[0]], gaps[worst[0]], pen,
                 between, moves)
            return True
        if release and active.n_nodal and active.lam.min() < 0:
            ends = _ends(active)
            lam = np.where(ends, active.lam, np.inf) if ends.any() else active.lam
            active.keep(np.arange(active.n_nodal) != int(np.argmin(lam)))
            return True
        if release and any(s.f < 0 for s in active.sliding):
            active.sliding.remove(min(active.sliding, key=lambda s: s.f))
            return True
        if changed or not between:
            return changed
    else:
        if release:
            pull = _ends(active)  # (negative ones inside runs: see contact_solve)
            if pull.any():
                active.keep(~pull)
                changed = True
            kept = [s for s in active.sliding if s.f >= 0]
            changed |= len(kept) < len(active.sliding)
            active.sliding = kept
        for j, ob in enumerate(obstacles):
            pen = (gaps[j] < -max(tol, depth)) & ~_on(active, j, n)
            pen[0] = False
            if pen.any():
                changed |= _add(eq, shape, gamma, active, j, ob, gaps[j], pen, between, moves)
    if between and shift is None:
        for j, ob in enumerate(obstacles):
            if (gaps[j][1:] < -tol).any() or (active.ob == j).any() or \
                    any(s.ob == j for s in active.sliding):
                continue  # (already in contact: its contacts cover it)
            mine = [s for s in active.sliding if s.ob == j]
            pr = ob.proximity(shape, gamma, eq.radius)
            if pr.gap < -tol and not any(abs(s.S - pr.S) <= 2 * eq.h for s in mine):
                k = int(np.clip(round((pr.S - S[0]) / eq.h), 1, n - 1))
                on = _on(active, j, n)
                # next to nodal contacts this is the O(h^2) sag of a wrapped rod
                if not on[max(k - 2, 1):k + 3].any():
                    kind, feat, Sc = ob.classify(shape, gamma, eq.radius, np.array([k]),
                                                 -pr.gap, tol, between=True)
                    if kind == "sliding":
                        active.sliding.append(Sliding(j, feat, Sc, 0.0))
                        changed = True
    if between and shift is None and not changed and not single:  # (single: it would cycle)
        for j, ob in enumerate(obstacles):
            if ob.wraps:
                changed |= _collapse(eq, shape, gamma, active, j, ob)
    return changed


def _unseen(eq, shape, gamma, active: ActiveSet, obstacles, gaps, release: bool,
            between: bool, moves: bool, avoid) -> bool:
    """One change of ``active`` (in place; ``True`` if made) to a set not in ``avoid``:
    the penetrating nodes deepest first, then the pulling contacts most pulling first
    (ends of runs before the rest), released, then moved to a sliding point contact where
    the rod touches next to them (on a pole, a point-like touch), each tried on a copy.

    An anti-cycling rule: one change at a time can alternate between two sets, holding a
    node that pulls and releasing it to have it penetrate again, while the set that holds
    a neighbour instead, or the touch between the nodes (a wrap's end lying between two
    nodes, under large forces), is never tried."""
    n, tol = eq.n, eq.gap_tol
    adds = []  # (gap, obstacle, node)
    for j, g in enumerate(gaps):
        free = ~_on(active, j, n) & (np.arange(n) > 0) & (g < -tol)
        adds += [(float(g[k]), j, int(k)) for k in np.flatnonzero(free)]
    trials = [("add", j, k) for _, j, k in sorted(adds)]
    if release and active.n_nodal:
        ends = _ends(active)
        pull = sorted((not ends[i], float(active.lam[i]), int(i))
                      for i in np.flatnonzero(active.lam < 0))
        trials += [("release", None, i) for *_, i in pull]
        trials += [("slide", int(active.ob[i]), i) for *_, i in pull
                   if obstacles[int(active.ob[i])].wraps]
    if release:
        trials += [("unslide", None, i) for _, i in sorted(
            (s.f, i) for i, s in enumerate(active.sliding) if s.f < 0)]
    for kind, j, k in trials:
        trial = active.copy()
        if kind == "add":
            pen = np.zeros(n, dtype=bool)
            pen[k] = True
            try:
                _add(eq, shape, gamma, trial, j, obstacles[j], gaps[j], pen, between, moves)
            except ContactError:  # (refused by the obstacle: the rule below says so)
                continue
        elif kind == "release":
            trial.keep(np.arange(trial.n_nodal) != k)
        elif kind == "slide":  # the touch between the node and a neighbour, point-like
            Sc = obstacles[j].touch_point(shape, gamma, eq.radius, int(active.node[k]))
            if Sc is None or any(abs(s.S - Sc) <= eq.h for s in active.sliding if s.ob == j):
                continue
            trial.keep(np.arange(trial.n_nodal) != k)
            trial.sliding.append(Sliding(j, 0, Sc, 0.0))
        else:
            del trial.sliding[k]
        if trial.signature() not in avoid:
            active.ob, active.node, active.feature = trial.ob, trial.node, trial.feature
            active.lam, active.sliding = trial.lam, trial.sliding
            return True
    return False


def _ends(active: ActiveSet) -> np.ndarray:
    """``(n_A,)`` bool: nodal contacts with a negative multiplier among the two nodes at
    either end of their run (a node within two free on that obstacle). Releases peel
    runs from their ends:
    held at a node it should not be, a rod's multipliers oscillate in sign from there
    into the run, and releasing every negative one at once leaves every other node (a
    checkerboard that then flickers)."""
    key = np.sort(active.ob * (int(active.node.max(initial=0)) + 5) + active.node)
    raw = active.ob * (int(active.node.max(initial=0)) + 5) + active.node
    # the two nodes at each end: a rod pressed onto a surface up to its tip rings there
    end = np.zeros(active.n_nodal, dtype=bool)
    for d in (-2, -1, 1, 2):
        at = np.searchsorted(key, raw + d)
        end |= key[np.minimum(at, key.size - 1)] != raw + d
    return end & (active.lam < 0)


def _on(active: ActiveSet, j: int, n: int) -> np.ndarray:
    on = np.zeros(n, dtype=bool)
    on[active.node[active.ob == j]] = True
    return on


def _add(eq, shape, gamma, active: ActiveSet, j: int, ob, g: np.ndarray, pen: np.ndarray,
         between: bool, moves: bool = True) -> bool:
    """Contacts with obstacle ``j`` for the penetrating nodes ``pen`` ``(n,)``."""
    n, h, S, r, tol = eq.n, eq.h, eq.S, shape.r, eq.gap_tol
    on = _on(active, j, n)
    mine = [s for s in active.sliding if s.ob == j]
    changed = False
    for s in mine if between else ():  # once converged: the rod wraps on
        near = pen & (np.abs(S - s.S) <= 1.5 * h)
        if near.any() and ob.wraps:
            changed |= _spread(active, s, ob, shape, on, pen)
    mine = [s for s in active.sliding if s.ob == j]
    if not between:  # mid-Newton, a sliding contact covers its neighbourhood
        for s in mine:
            pen &= np.abs(S - s.S) > 1.5 * h
    for run in _runs(pen):
        lo, hi = max(run[0] - 1, 0), min(run[-1] + 1, n - 1)
        by_edge = any(S[lo] - h <= s.S <= S[hi] + h for s in mine)
        if moves and (on[lo] or on[hi]) and _moved(eq, shape, gamma, active, j, ob, run, on,
                                                   between):
            changed = True
            continue
        if on[lo] or on[hi] or by_edge:
            kind = "nodal"
        else:
            kind, feat, Sc = ob.classify(shape, gamma, eq.radius, run, -g[run].min(), tol)
        if kind == "sliding":
            active.sliding.append(Sliding(j, feat, Sc, 0.0))
            mine.append(active.sliding[-1])
        else:
            if not getattr(ob, "faces", True):
                raise ob.refuse(-g[run].min(), f"at S = {S[run[0]]:.4g} (next to its edge "
                                "contact)")
            if not (on[lo] or on[hi]):  # a new contact region
                run = ob.seed(shape, gamma, eq.radius, run)
            active.add_nodal(j, run, ob.face_of(r[run]))
            on[run] = True
        changed = True
    return changed


def _moved(eq, shape, gamma, active: ActiveSet, j: int, ob, run: np.ndarray, on,
           between: bool = False) -> bool:
    """A single nodal contact next to a run of penetrating nodes, where the touch is
    point-like: the contact moves to the deepest node (keeping its force) instead of
    the run joining it (holding a nearly straight rod on the surface at adjacent nodes
    takes large forces of both signs). Once converged (``between``), an isolated touch
    on a pole becomes a sliding point contact between the nodes instead."""
    n = eq.n
    side = run[0] - 1 if run[0] > 0 and on[run[0] - 1] else run[-1] + 1
    if (side - 1 >= 0 and on[side - 1] and side - 1 not in run) or \
            (side + 1 < n and on[side + 1] and side + 1 not in run):
        return False  # the neighbouring contact is part of a larger cluster
    both = np.union1d(run, [side])
    seed = ob.seed(shape, gamma, eq.radius, both)
    if seed.size != 1 or seed[0] == side:
        return False
    i = int(np.flatnonzero((active.ob == j) & (active.node == side))[0])
    lam = float(active.lam[i])
    # an isolated touch on a pole (no other contact within _ISOLATED nodes) sits between
    # the two nodes: moving the nodal contact to the deeper one makes the other
    # penetrate, and back (a cycle); the end contact of a wrap moves node by node
    others = np.flatnonzero(on)
    others = others[others != side]
    isolated = between and ob.wraps and not (np.abs(others - side) <= _ISOLATED).any()
    Sc = ob.touch_point(shape, gamma, eq.radius, int(seed[0])) if isolated else None
    if Sc is not None and not any(abs(s.S - Sc) <= _ISOLATED * eq.h for s in active.sliding
                                  if s.ob == j):
        active.keep(np.arange(active.n_nodal) != i)
        on[side] = False
        active.sliding.append(Sliding(j, 0, Sc, max(lam, 0.0)))
        return True
    active.keep(np.arange(active.n_nodal) != i)
    on[side] = False
    active.add_nodal(j, seed, ob.face_of(shape.r[seed]), [lam])
    on[seed] = True
    return True


def _collapse(eq, shape, gamma, active: ActiveSet, j: int, ob) -> bool:
    """The only contact on a pole, a node whose neighbours are clear, becomes a sliding
    point contact at the rod's point closest to the axis if the touch is point-like (the
    force then sits where the rod touches, not at the nearest node)."""
    mine = np.flatnonzero(active.ob == j)
    # the obstacle's only contact: a point among nodal contacts would sit in a wrap, where
    # the nodal discretisation of the line load is the consistent one
    if mine.size != 1 or any(s.ob == j for s in active.sliding):
        return False
    i = int(mine[0])
    k = int(active.node[i])
    if k >= eq.n - 1 or active.lam[i] < 0:
        return False
    g = ob.node_gaps(shape.r, eq.radius)
    if g[k - 1] <= 0 or g[k + 1] <= 0:
        return False
    Sc = ob.touch_point(shape, gamma, eq.radius, k)
    if Sc is None:
        return False
    active.sliding.append(Sliding(j, 0, Sc, float(active.lam[i])))
    active.keep(np.arange(active.n_nodal) != i)
    return True


def _spread(active: ActiveSet, s: Sliding, ob, shape, on, pen) -> bool:
    """A sliding pole contact whose neighbours penetrate becomes nodal contacts at its
    two nodes (the force split linearly in ``S``)."""
    h = shape.S[1] - shape.S[0]
    k = min(int((s.S - shape.S[0]) // h), shape.S.size - 2)
    x = (s.S - shape.S[k]) / h
    f = max(s.f, 0.0)
    nodes, lam = [], []
    for node, w in ((k, 1.0 - x), (k + 1, x)):
        if node == 0:
            continue
        if not on[node]:
            nodes.append(node)
            lam.append(f * w if k > 0 else f)
    active.sliding.remove(s)
    if nodes:
        active.add_nodal(s.ob, nodes, ob.face_of(shape.r[nodes]), lam)
        on[nodes] = True
        pen[nodes] = False
    return True


def contact_sets(eq, ev, obstacles) -> tuple[ContactSet, ...]:
    """The contacts of a converged iterate, one :class:`~rod.ContactSet` per obstacle."""
    shape, gamma, a = ev.shape, ev.gamma, ev.active
    out = []
    for j, ob in enumerate(obstacles):
        mine = np.flatnonzero(a.ob == j) if a is not None else np.zeros(0, dtype=int)
        k = a.node[mine] if a is not None else mine
        v = -ev.nodal_nu[mine] if a is not None else np.zeros((0, 3))
        R = shape.R[k]
        S, nodes = [shape.S[k]], [k]
        f = [a.lam[mine] if a is not None else np.zeros(0)]
        nu, pts = [-v], [shape.r[k]]
        feat = [a.feature[mine] if a is not None else np.zeros(0, dtype=int)]
        psi = [np.arctan2(np.einsum("ia,ia->i", v, R[:, :, 1]),
                          np.einsum("ia,ia->i", v, R[:, :, 0]))]
        trib = [gamma[k] * eq.h * np.where(k == eq.n - 1, 0.5, 1.0)]
        for s in ev.sliding if a is not None else ():
            if s.index != j:
                continue
            d1, d2 = frame_at(shape, s.k, s.x, s.d3)
            S.append([s.S])
            nodes.append([-1])
            f.append([s.f])
            nu.append([s.nu])
            pts.append([s.r])
            feat.append([s.feature])
            psi.append([math.atan2(-s.nu @ d2, -s.nu @ d1)])
            trib.append([np.nan])
        Sa = np.concatenate(S).astype(float)
        order = np.argsort(Sa, kind="stable")

        def arr(x, dtype=float, order=order):
            return np.concatenate([np.asarray(p_, dtype=dtype) for p_ in x])[order]

        def rows(x, order=order):  # (m, 3), also when empty
            return np.concatenate([np.asarray(p_, dtype=float).reshape(-1, 3)
                                   for p_ in x])[order]

        Sa = Sa[order]
        wind = _winding(ob, shape, gamma, Sa) if Sa.size > 1 and ob.wraps else 0.0
        out.append(ContactSet(obstacle=j, S=Sa, nodes=arr(nodes, dtype=int), force=arr(f),
                              direction=rows(nu), point=rows(pts),
                              feature=arr(feat, dtype=int), psi=arr(psi), winding=wind,
                              tributary=arr(trib)))
    return tuple(out)


def _winding(ob, shape, gamma, S: np.ndarray) -> float:
    """Angle swept about the pole's axis by the centreline from ``S[0]`` to ``S[-1]``:
    the nodes between and the two end points, projected on the plane normal to the axis,
    their angles unwrapped (each step far below pi at any usable resolution)."""
    e1, e2, _ = ob.basis()
    inner = (shape.S > S[0]) & (shape.S < S[-1])
    pts = np.vstack([point_at(shape, gamma, S[0])[2][None], shape.r[inner],
                     point_at(shape, gamma, S[-1])[2][None]])
    v = pts - np.asarray(ob.point, float)
    theta = np.unwrap(np.arctan2(v @ e2, v @ e1))
    return float(theta[-1] - theta[0])
