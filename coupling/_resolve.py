"""A scenario checked across its tables and resolved: :func:`check_cross` (what a run
can hold, stability, contact events, source rings, poles and lights clear of the initial
stem, ...), :func:`resolve` (every default that depends on other tables filled in) and
the section defaults they share (:func:`inradius`, :func:`section_defaults`).

Split from :mod:`coupling._specs` (the tables) and :mod:`coupling._stimulus_specs` (the
stimuli), which it reads, to keep each module under ~450 lines.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._errors import ScenarioError
from ._limits import STABILITY_XI_DT, check_run_size, unit
from ._specs import Scenario
from ._stimulus_specs import Gravitropism, Nutation, Phototropism, Thigmotropism

__all__ = ["check_cross", "inradius", "resolve", "section_defaults"]

# Smallest gravitropic source ring, relative to the section: the disk mesher aligns nodes
# on the ring, and below ~1e-7 a its triangles at the centre degenerate (found by
# fuzzing); 1e-4 a keeps three orders of magnitude from there.
_MIN_RING = 1e-4


def check_cross(sc: Scenario) -> None:
    """Checks that involve several tables (:class:`ScenarioError` naming the key): among
    them what a run can hold (output times, steps, memory: :mod:`coupling._limits`) and
    the stability limit of the explicit schemes for autotropism."""
    size = check_run_size(sc.time.end, sc.time.dt, sc.time.output_interval, sc.rod.nodes,
                          sc.loaded)
    if size is not None:
        raise ScenarioError(*size)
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
        a = sc.rod.radius
        for i, st in enumerate(sc.stimulus):
            if isinstance(st, Gravitropism) and st.r0 is not None and st.r0 >= a:
                raise ScenarioError(f"stimulus.{i}.r0", f"must lie inside the section "
                                                        f"(< rod.radius = {a})")
            if isinstance(st, Gravitropism) and st.r0 is not None and st.r0 < _MIN_RING * a:
                raise ScenarioError(f"stimulus.{i}.r0", f"must be >= {_MIN_RING:g} rod.radius "
                                    f"= {_MIN_RING * a:.3g}: a source ring closer to the "
                                    f"centre cannot be meshed (degenerate triangles), got "
                                    f"{st.r0!r}")
    R0 = sc.rod.base_frame(0.0)
    r0 = np.asarray(sc.rod.base.position, float)
    for i, ob in enumerate(sc.obstacle):
        if ob.type == "pole":
            # poles are solid (contract): the initial straight stem must start outside
            axis = -np.asarray(sc.mechanics.g) if ob.axis is None else unit(ob.axis)
            d = _segment_line_distance(r0, R0[:, 2], L, np.asarray(ob.point, float), axis)
            if d < ob.radius + sc.rod.radius:
                raise ScenarioError(f"obstacle.{i}.point", f"the pole overlaps the stem at "
                                    f"t = 0 (axis {d:.3g} from the centreline, less than "
                                    f"radius + rod.radius = {ob.radius + sc.rod.radius:.3g})")
    for i, st in enumerate(sc.stimulus):
        key = f"stimulus.{i}"
        if isinstance(st, Phototropism):
            p = st.light.position_at(0.0)
            if st.light.path == "arc":
                ts = np.linspace(0.0, sc.time.end, 200)
                pts = np.array([st.light.position_at(t) for t in ts])
            elif p is not None:
                pts = p[None, :]
            else:
                pts = None
            if pts is not None:
                dist = _distance_to_segment(pts, r0, R0[:, 2], L)
                if dist <= sc.rod.radius:
                    raise ScenarioError(f"{key}.light", f"is inside the stem (distance {dist:.3g} "
                                                        f"<= radius {sc.rod.radius})")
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




def _distance_to_segment(points: np.ndarray, a: np.ndarray, d: np.ndarray, L: float) -> float:
    """Least distance of ``points`` ``(m, 3)`` from the segment ``a + S d``, ``0 <= S <= L``
    (``d`` a unit vector): the initial straight centreline, whatever its nodes."""
    S = np.clip((points - a) @ d, 0.0, L)
    return float(np.min(np.linalg.norm(points - a - S[:, None] * d, axis=-1)))


def _segment_line_distance(a: np.ndarray, d: np.ndarray, L: float, q: np.ndarray,
                           axis: np.ndarray) -> float:
    """Least distance of the segment ``a + S d`` (``0 <= S <= L``, ``d`` unit) from the
    line through ``q`` along the unit ``axis``."""
    w0 = (a - q) - ((a - q) @ axis) * axis  # components across the axis
    w1 = d - (d @ axis) * axis
    ww = float(w1 @ w1)
    S = 0.0 if ww < 1e-300 else min(max(-float(w0 @ w1) / ww, 0.0), L)
    return float(np.linalg.norm(w0 + S * w1))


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
    - a pole's ``axis``: vertical, against gravity.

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
    up = tuple(0.0 - float(x) for x in sc.mechanics.g)  # 0.0 - x: no -0.0 in the file
    obstacles = tuple(dataclasses.replace(ob, axis=up) if ob.type == "pole" and ob.axis is None
                      else ob for ob in sc.obstacle)
    time = sc.time
    if time.output_every is None:
        time = dataclasses.replace(time, output_every=time.output_interval)
    return dataclasses.replace(sc, stimulus=tuple(stimuli), obstacle=obstacles, time=time)
