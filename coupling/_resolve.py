"""A scenario checked across its tables and resolved: :func:`check_cross` (what a run
can hold, stability, contact events, source rings, obstacles and lights clear of the
initial stem as it is curved, ...), :func:`resolve` (every default that depends on other
tables filled in) and the section defaults they share (:func:`inradius`,
:func:`section_defaults`).

Split from :mod:`coupling._specs` (the tables) and :mod:`coupling._stimulus_specs` (the
stimuli), which it reads, to keep each module under ~450 lines.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ._errors import ScenarioError
from ._limits import STABILITY_XI_DT, check_run_size
from ._specs import Scenario
from ._stimulus_specs import Gravitropism, Nutation, Phototropism, Thigmotropism

__all__ = ["check_cross", "inradius", "resolve", "section_defaults"]

# Smallest gravitropic source ring, relative to the section: the disk mesher aligns nodes
# on the ring, and below ~1e-7 a its triangles at the centre degenerate (found by
# fuzzing); 1e-4 a keeps three orders of magnitude from there.
_MIN_RING = 1e-4
# The fewest nodes rod.Equilibrium takes (it refuses fewer: with 3 nodes a loaded run was
# an internal error, its ValueError)
_MIN_LOADED_NODES = 4
# An obstacle overlaps the initial stem when its clearance (rod.clearance) is below
# -_TOUCH: the penetration the equilibrium itself accepts (rod.Equilibrium's gap_tol), so
# that a stem touching a pole or lying on the block's face is not refused for round-off.
_TOUCH = 1e-9


def check_cross(sc: Scenario) -> None:
    """Checks that involve several tables (:class:`ScenarioError` naming the key): among
    them what a run can hold (output times, steps, memory: :mod:`coupling._limits`) and
    the stability limit of the explicit schemes for autotropism."""
    size = check_run_size(sc.time.end, sc.time.dt, sc.time.output_interval, sc.rod.nodes,
                          sc.loaded)
    if size is not None:
        raise ScenarioError(*size)
    if sc.loaded and sc.rod.nodes < _MIN_LOADED_NODES:
        raise ScenarioError("rod.nodes", f"must be >= {_MIN_LOADED_NODES} with self-weight or "
                            f"an obstacle (the equilibrium solve), got {sc.rod.nodes}")
    xi = sc.growth.autotropism
    if xi * sc.time.dt >= STABILITY_XI_DT:
        raise ScenarioError("time.dt", f"xi dt = {xi * sc.time.dt:.3g} with "
                            f"growth.autotropism = {xi:g}: the explicit schemes (heun, euler) "
                            f"are stable for xi dt < {STABILITY_XI_DT:g}; use time.dt < "
                            f"{STABILITY_XI_DT / xi:.3g}")
    L = sc.rod.length
    g_end = 1.0 + sc.growth.rate * sc.time.end
    if sc.growth.model == "uniform" and g_end <= 0:
        raise ScenarioError("growth.rate", f"gives gamma = {g_end:.3g} <= 0 by time.end")
    poles = [ob for ob in sc.obstacle if ob.type == "pole"]
    for i, st in enumerate(sc.stimulus):
        if isinstance(st, Thigmotropism):
            if st.wrap == "contact" and not poles:
                raise ScenarioError(f"stimulus.{i}.wrap", "'contact' needs a pole "
                                    "([[obstacle]] type = 'pole')")
            if st.wrap == "freeze" and st.pole_radius is None:
                raise ScenarioError(f"stimulus.{i}.wrap", "'freeze' needs pole_radius (the "
                                    "pole's c of khat = cos^2 phi/(a + c), SI Sec. 8F)")
    for i, st in enumerate(sc.stimulus):
        waits = getattr(st, "until", None) == "contact" or getattr(st, "from_contact", False)
        if waits and not poles:
            key = "until" if isinstance(st, Nutation) else "from_contact"
            raise ScenarioError(f"stimulus.{i}.{key}", "a contact event needs a pole "
                                                       "([[obstacle]] type = 'pole')")
    if sc.transport.model == "fem":
        # the section's own scale: an ellipse's smaller semi-axis (its default r0 is half
        # of it, and a resolved scenario states that r0: checked against rod.radius, a run
        # on an ellipse wider than rod.radius wrote a scenario.toml it then refused)
        a = inradius(sc)
        scale = ("rod.section's inradius min(a, b)" if sc.rod.section.shape == "ellipse"
                 else "rod.radius")
        for i, st in enumerate(sc.stimulus):
            if isinstance(st, Gravitropism) and st.r0 is not None and st.r0 >= a:
                raise ScenarioError(f"stimulus.{i}.r0", f"must lie inside the section "
                                                        f"(< {scale} = {a:g})")
            if isinstance(st, Gravitropism) and st.r0 is not None and st.r0 < _MIN_RING * a:
                raise ScenarioError(f"stimulus.{i}.r0", f"must be >= {_MIN_RING:g} {scale} "
                                    f"= {_MIN_RING * a:.3g}: a source ring closer to the "
                                    f"centre cannot be meshed (degenerate triangles), got "
                                    f"{st.r0!r}")
    for i, st in enumerate(sc.stimulus):
        key = f"stimulus.{i}"
        if isinstance(st, Nutation) and st.source is not None and st.source > L:
            raise ScenarioError(f"{key}.source", f"must lie in [0, rod.length = {L}]")
        if isinstance(st, Thigmotropism):
            if st.contact > L:
                raise ScenarioError(f"{key}.contact", f"must lie in [0, rod.length = {L}]")
            if st.pole_radius is not None:
                ratio = 2.0 * st.omega * (sc.rod.radius + st.pole_radius) / st.U
                if abs(ratio) > 1:
                    raise ScenarioError(f"{key}.omega", "no helix fits the pole: "
                                        f"2 omega (a + c)/U = {ratio:.3g} > 1 (sin 2 phi of "
                                        "the wound helix, SI Sec. 8F)")
    _check_clear_of_stem(sc)  # last: it integrates the initial stem


def initial_shape(sc: Scenario):
    """The stem at ``t = 0`` before any load (:class:`rod.RodShape`): the uniform
    ``rod.initial_curvature`` integrated from the base (its position and its frame at
    ``t = 0``, tilt included) with ``gamma = 1``, on the time loop's grid
    (``rod.nodes`` points uniform in ``S``): the shape the loop starts from, and the
    first guess of the equilibrium with self-weight or obstacles."""
    from rod import FrameIntegrator  # here: a scenario without obstacles or lights needs none

    n = sc.rod.nodes
    S = np.linspace(0.0, sc.rod.length, n)  # the grid of coupling.Simulation
    uhat = np.zeros((n, 3))
    uhat[:, :2] = sc.rod.initial_curvature  # as Simulation.initial_state
    # order 2: exact for a uniform curvature as order 4 is (rod.FrameIntegrator), without
    # order 4's set-up (~1.5 ms at 101 nodes, paid at every load of a fit)
    frames = FrameIntegrator(S, order=2, jit=False)
    return frames(uhat, 1.0, base_R=sc.rod.base_frame(0.0),
                  base_r=np.asarray(sc.rod.base.position, float))


def _light_points(sc: Scenario, st: Phototropism) -> np.ndarray | None:
    """The light's positions over the run ``(m, 3)`` (``None``: a light without one)."""
    if st.light.path == "arc":
        ts = np.linspace(0.0, sc.time.end, 200)
        return np.array([st.light.position_at(t) for t in ts])
    p = st.light.position_at(0.0)
    return None if p is None else p[None, :]


def _check_clear_of_stem(sc: Scenario) -> None:
    """Obstacles and lights clear of the initial stem (:func:`initial_shape`, its real
    curved shape): a pole's surface (finite or not, any axis) at least ``rod.radius`` from
    the centreline, the corner's block (its faces, not only its edge) not reaching the
    centreline, as the equilibrium sees them (:func:`rod.clearance`); a light farther than
    ``rod.radius`` from the centreline (its chords between nodes). Built only when there
    are obstacles or lights, so a load without them costs nothing."""
    lights = [(i, pts) for i, st in enumerate(sc.stimulus) if isinstance(st, Phototropism)
              and (pts := _light_points(sc, st)) is not None]
    if not sc.obstacle and not lights:
        return
    with np.errstate(all="ignore"):  # a stem beyond what floats hold: the run's guard says so
        shape = initial_shape(sc)
    if not np.all(np.isfinite(shape.r)):
        return
    a = sc.rod.radius
    if sc.obstacle:
        from rod import clearance

        from ._mechanics import obstacle

        for i, spec in enumerate(_with_pole_axes(sc)):
            ob = obstacle(spec)
            gap = clearance(shape, [ob], 1.0, a)
            if not gap < -_TOUCH:
                continue
            if spec.type == "pole":
                c = spec.radius
                raise ScenarioError(f"obstacle.{i}.point", f"the pole overlaps the stem at t = 0 "
                                    f"(axis {gap + c + a:.3g} from the centreline, less than "
                                    f"radius + rod.radius = {c + a:.3g})")
            gaps = ob.node_gaps(shape.r)
            k = int(np.argmin(gaps))
            S = float(shape.S[k])
            if gaps[k] > gap:  # deepest between nodes: at the rod's point nearest the edge
                S = ob.proximity(shape, 1.0, a).S
            where = "the clamped base" if S == 0 else f"the centreline at S = {S:.3g}"
            px, py = spec.point[0], spec.point[1]
            raise ScenarioError(f"obstacle.{i}.point", f"the block x <= {px:g}, y >= {py:g} "
                                f"overlaps the stem at t = 0 ({where} is {-gap:.3g} inside "
                                "it)")
    if not lights:
        return
    from rod import nearest_on_polyline

    r = shape.r
    lo, hi = r.min(axis=0) - a, r.max(axis=0) + a  # the stem's box, fattened by a
    for i, pts in lights:
        near = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]  # only those in the box
        dist = float(nearest_on_polyline(r, near)[1].min()) if near.size else np.inf
        if dist <= a:
            raise ScenarioError(f"stimulus.{i}.light", f"is inside the stem (distance "
                                f"{dist:.3g} <= radius {a})")


def _with_pole_axes(sc: Scenario) -> tuple:
    """The obstacles with a pole's default axis filled in: vertical, against gravity."""
    up = tuple(0.0 - float(x) for x in sc.mechanics.g)  # 0.0 - x: no -0.0 in the file
    return tuple(dataclasses.replace(ob, axis=up) if ob.type == "pole" and ob.axis is None
                 else ob for ob in sc.obstacle)


def inradius(sc: Scenario) -> float:
    """Radius of the largest disk inside a disk or ellipse section (the section's scale)."""
    sec = sc.rod.section
    if sec.shape == "ellipse":
        return min(sec.a, sec.b)
    return sc.rod.radius


def section_defaults(sc: Scenario, spec: Gravitropism, inradius_: float | None = None):
    """``(r0, Q)`` of a gravitropism spec with its defaults filled in: the source ring at
    half the inradius ``a``, the turnover ``Q = 40 k / a`` (see :class:`Gravitropism`)."""
    a = inradius(sc) if inradius_ is None else inradius_
    r0 = 0.5 * a if spec.r0 is None else spec.r0
    Q = 40.0 * spec.k / a if spec.Q is None else spec.Q
    return r0, Q


def resolve(sc: Scenario) -> Scenario:
    """The scenario with every default that depends on other tables filled in.

    - ``time.output_every``: ``time.end / 100``;
    - gravitropism ``r0`` and ``Q`` (:func:`section_defaults`; on a meshed section they
      wait for the mesh, whose inradius is known only once it is read);
    - nutation ``source``: the tip, ``rod.length``;
    - thigmotropism ``wrap``: ``"contact"`` with a pole, else ``"freeze"`` with a
      ``pole_radius``, else none (nothing limits the curvature);
    - a pole's ``axis``: vertical, against gravity;
    - ``rod.section.mesh``: a relative path made absolute against the current folder,
      where the run reads it (a scenario file's own relative path is made absolute
      against the file's folder when it is loaded, before this), so that the resolved
      scenario reads the same file from anywhere.

    Idempotent; the values are those a run uses, so a resolved scenario runs the same.
    """
    stimuli = []
    for st in sc.stimulus:
        if isinstance(st, Gravitropism) and sc.rod.section.shape != "mesh":
            r0, Q = section_defaults(sc, st)
            st = dataclasses.replace(st, r0=r0, Q=Q)
        elif isinstance(st, Nutation) and st.source is None:
            st = dataclasses.replace(st, source=sc.rod.length)
        elif isinstance(st, Thigmotropism) and st.wrap is None:
            poles = any(ob.type == "pole" for ob in sc.obstacle)
            wrap = "contact" if poles else ("freeze" if st.pole_radius is not None else None)
            st = dataclasses.replace(st, wrap=wrap)
        stimuli.append(st)
    obstacles = _with_pole_axes(sc)
    time = sc.time
    if time.output_every is None:
        time = dataclasses.replace(time, output_every=time.output_interval)
    rod = sc.rod
    if rod.section.mesh is not None and not os.path.isabs(rod.section.mesh):
        rod = dataclasses.replace(rod, section=dataclasses.replace(
            rod.section, mesh=os.path.abspath(rod.section.mesh)))
    return dataclasses.replace(sc, rod=rod, stimulus=tuple(stimuli), obstacle=obstacles,
                               time=time)
