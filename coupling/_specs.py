"""The model's parameters: typed, validated, frozen specs with their defaults.

One frozen dataclass per table of a scenario (``Rod``, ``Time``, ``Growth``,
``Mechanics``, ``Transport``, one per stimulus, ``Obstacle``, ``Output``) and the whole
:class:`Scenario`. Each field declares its default, check and doc
(:mod:`coupling._fields`); cross-field checks sit in ``__post_init__`` and
:func:`check_cross` (those involving several tables), and :func:`resolve` fills in the
defaults that depend on other tables (a gravitropic source ring at half the inradius, a
nutation source at the tip, ...), so that a resolved scenario states every value a run
uses. Reading and writing scenario files is the application's (``tropism``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from rod import rotation_about

from ._errors import ScenarioError
from ._fields import at_least, in_range, nonnegative, one_of, positive, spec_field
from ._limits import STABILITY_XI_DT, check_run_size, unit

__all__ = [
    "Base",
    "BaseRotation",
    "SectionSpec",
    "Rod",
    "Time",
    "Growth",
    "Mechanics",
    "Transport",
    "Light",
    "Gravitropism",
    "Phototropism",
    "Nutation",
    "Thigmotropism",
    "Obstacle",
    "Output",
    "Scenario",
    "Stimulus",
    "STIMULI",
    "check_cross",
    "inradius",
    "resolve",
    "section_defaults",
]

Vec3 = tuple[float, ...]

# Smallest gravitropic source ring, relative to the section: the disk mesher aligns nodes
# on the ring, and below ~1e-7 a its triangles at the centre degenerate (found by
# fuzzing); 1e-4 a keeps three orders of magnitude from there.
_MIN_RING = 1e-4

# Two unit vectors count as orthogonal when |a . b| is below this (input typed by hand
# to ~8 digits, e.g. cos(pi/3), must pass).
_ORTHO_TOL = 1e-6


_STIMULUS_TYPES = ("gravitropism", "phototropism", "nutation", "thigmotropism")


def _known_types(v) -> str | None:
    bad = [x for x in v if x not in _STIMULUS_TYPES]
    return f"unknown stimulus type(s) {bad}; known: {list(_STIMULUS_TYPES)}" if bad else None


def _nonzero3(v) -> str | None:
    return None if math.hypot(*v) > 0 else "must be a nonzero vector"


@dataclass(frozen=True)
class Base:
    """Clamped base (SI Eq. 12): position and frame at ``S = 0``; ``d2 = d3 x d1``."""

    position: Vec3 = spec_field((0.0, 0.0, 0.0), length=3)
    d3: Vec3 = spec_field((0.0, 0.0, 1.0), length=3, check=_nonzero3, direction=True)
    d1: Vec3 = spec_field((1.0, 0.0, 0.0), length=3, check=_nonzero3, direction=True)

    def __post_init__(self):
        if math.hypot(*self.d3) > 0 and math.hypot(*self.d1) > 0:
            c = float(unit(self.d3) @ unit(self.d1))
            if abs(c) > _ORTHO_TOL:
                raise ScenarioError("d1", f"must be orthogonal to d3 (d1.d3 = {c:.3g})")

    def frame(self) -> np.ndarray:
        """``(3, 3)`` rotation with columns ``d1, d2, d3`` (d1 re-orthogonalised to d3)."""
        d3 = unit(self.d3)
        d1 = unit(self.d1)
        d1 = unit(d1 - (d1 @ d3) * d3)
        return np.column_stack([d1, np.cross(d3, d1), d3])


@dataclass(frozen=True)
class BaseRotation:
    """Rotating base of SI Sec. 8B (Eqs. 53-55).

    The base frame is first tilted by ``tilt`` about the global ``y`` axis (so the
    default vertical base gets ``d3 = (sin tilt, 0, cos tilt)``, ``d1 = e_phi``), then spun
    about its own ``d3`` by the angle ``2 pi rate t``.
    """

    tilt: float = spec_field(0.0)
    rate: float = spec_field(0.0)


@dataclass(frozen=True)
class SectionSpec:
    """Cross-section shape (SI Eq. 14: recentred, principal axes along d1, d2).

    ``disk`` of radius ``rod.radius``; ``ellipse`` with semi-axes ``a`` (along ``d1``)
    and ``b``; or ``mesh``, a triangle mesh file meshio reads. Used in fem mode.
    """

    shape: str = spec_field("disk", check=one_of("disk", "ellipse", "mesh"))
    a: float | None = spec_field(None, check=positive)
    b: float | None = spec_field(None, check=positive)
    mesh: str | None = spec_field(None)

    def __post_init__(self):
        if self.shape == "ellipse":
            for k in ("a", "b"):
                if getattr(self, k) is None:
                    raise ScenarioError(k, "missing required key for shape = 'ellipse'")
        if self.shape == "mesh" and self.mesh is None:
            raise ScenarioError("mesh", "missing required key for shape = 'mesh'")
        if self.shape != "mesh" and self.mesh is not None:
            raise ScenarioError("mesh", "set shape = 'mesh' to read a mesh file")


@dataclass(frozen=True)
class Rod:
    length: float = spec_field(1.0, check=positive, doc="L, initial length")
    radius: float = spec_field(0.02, check=positive, doc="a, disk radius")
    nodes: int = spec_field(201, check=at_least(3), doc="material points, uniform in S")
    initial_curvature: tuple[float, ...] = spec_field((0.0, 0.0), length=2)
    base: Base = spec_field(Base())
    base_rotation: BaseRotation = spec_field(BaseRotation())
    section: SectionSpec = spec_field(SectionSpec())
    magnus_order: int = spec_field(4, check=one_of(2, 4), doc="order of the frame integrator")

    def base_frame(self, t: float, at_zero: np.ndarray | None = None) -> np.ndarray:
        """Base frame at time ``t`` (SI Eqs. 53-55), ``(3, 3)`` columns ``d1, d2, d3``.

        ``at_zero``: the frame at ``t = 0`` if already known (saves recomputing it).
        """
        R = at_zero
        if R is None:
            R = self.base.frame()
            if self.base_rotation.tilt:
                R = rotation_about((0.0, 1.0, 0.0), self.base_rotation.tilt) @ R
        rate = self.base_rotation.rate
        if rate and t:
            c, s = math.cos(2.0 * math.pi * rate * t), math.sin(2.0 * math.pi * rate * t)
            R = R.copy()
            d1, d2 = R[:, 0].copy(), R[:, 1].copy()
            R[:, 0] = c * d1 + s * d2  # SI Eq. 54
            R[:, 1] = -s * d1 + c * d2  # SI Eq. 55
        return R

    @property
    def base_moves(self) -> bool:
        return self.base_rotation.rate != 0.0


@dataclass(frozen=True)
class Time:
    end: float = spec_field(check=positive, doc="final time")
    dt: float = spec_field(1e-3, check=positive, doc="time step")
    output_every: float | None = spec_field(None, check=positive,
                                            doc="output interval (default end/100)")
    scheme: str = spec_field("heun", check=one_of("heun", "euler"),
                             doc="'heun' (2nd order) or 'euler' (forward Euler, as the SI)")
    strict: bool = spec_field(False, doc="stop, instead of warning, at a step or a segment "
                                         "beyond what the schemes resolve")

    def __post_init__(self):
        if self.dt > self.end:
            raise ScenarioError("dt", f"must not exceed time.end = {self.end}, got {self.dt}")

    @property
    def output_interval(self) -> float:
        return self.output_every if self.output_every is not None else self.end / 100.0


@dataclass(frozen=True)
class Growth:
    """Axial growth (SI Eqs. 20, 35, 42) and autotropism (SI Eqs. 21-22).

    ``model = "uniform"``: ``gamma = 1 + rate t``. ``model = "tip"``: the tip-focused law
    SI Eq. 42, ``d gamma/dt = beta [exp(-Q (l - s)/U) (delta_C/Q - 1) - A_star]``.
    """

    model: str = spec_field("uniform", check=one_of("uniform", "tip"))
    rate: float = spec_field(0.0, doc="uniform d gamma/dt")
    autotropism: float = spec_field(0.0, check=nonnegative, doc="xi of SI Eq. 22")
    beta: float = spec_field(1.0, check=nonnegative, doc="tip law: growth sensitivity")
    delta_C: float = spec_field(0.0, doc="tip law: net source C_in - C_out")
    Q: float = spec_field(1.0, check=positive, doc="tip law: turnover")
    U: float = spec_field(1.0, check=positive, doc="tip law: transport speed")
    A_star: float = spec_field(0.0, doc="tip law: growth threshold")

    def __post_init__(self):
        if self.model == "tip" and self.rate:
            raise ScenarioError("rate", "is the uniform law's; set model = 'uniform' or drop it")


def _diffusivity(v) -> str | None:
    """``0`` (no diffusion) or a diffusivity the solvers divide by (Peclet numbers)."""
    if v == 0:
        return None
    return nonnegative(v) or positive(v)


def _poisson(v) -> str | None:
    return None if -1.0 < v <= 0.5 else f"must lie in (-1, 0.5], got {v!r}"


@dataclass(frozen=True)
class Mechanics:
    """Loads and stiffness. With ``self_weight > 0`` or a corner obstacle the rod's
    equilibrium is solved at every step (SI Secs. 1, 6, Eq. 56), else ``u = uhat``.

    Stiffness (SI Eq. 11), nondimensional by the bending stiffness of the disk:
    ``K1 = K2 = 1``, ``K3 = mu J / (E I) = 1/(1 + poisson)``.
    """

    gravity: Vec3 = spec_field((0.0, 0.0, -1.0), length=3, check=_nonzero3, direction=True,
                               doc="direction of gravity (normalised)")
    self_weight: float = spec_field(0.0, check=nonnegative, doc="G of SI Eq. 56")
    poisson: float = spec_field(0.5, check=_poisson, doc="Poisson ratio (K3 = 1/(1+nu))")

    @property
    def g(self) -> np.ndarray:
        return unit(self.gravity)


@dataclass(frozen=True)
class Transport:
    """How auxin is transported: the closed-form D = 0 laws, or finite elements.

    In fem mode: ``D`` the diffusivity (``D_section``/``D_axial`` override it across and
    along the stem), ``h`` the section mesh size (default ``radius/12``), ``n_rho`` the
    Chebyshev points in ``|f|`` of the gravitropic drift response (``tissue.DriftResponse``),
    ``scheme``, ``axial_refine`` and ``mode_tol`` of the axial transport
    (``tissue.AxialTransport``: section modes x SUPG P1 along the stem); ``fem`` the
    stimulus types solved by FEM (default all; the others keep their closed-form laws,
    SI Eq. 50: the rates add).
    """

    model: str = spec_field("closed-form", check=one_of("closed-form", "fem"))
    D: float = spec_field(0.0, check=_diffusivity, doc="auxin diffusivity (fem only)")
    D_section: float | None = spec_field(None, check=_diffusivity)
    D_axial: float | None = spec_field(None, check=_diffusivity)
    h: float | None = spec_field(None, check=positive, doc="section mesh size")
    n_rho: int = spec_field(13, check=in_range(2, 200, "Chebyshev points converge "
                                               "spectrally; each is a FEM solve"))
    scheme: str = spec_field("trbdf2", check=one_of("trbdf2", "cn"),
                             doc="time scheme of the axial transport")
    axial_refine: int = spec_field(2, check=in_range(1, 64, "each multiplies the axial "
                                                          "unknowns"),
                                   doc="axial elements per rod segment")
    mode_tol: float = spec_field(1e-6, check=lambda v: positive(v) or (
                                     None if v < 1 else f"must be < 1 (a fraction), got {v!r}"),
                                 doc="section modes kept: all but this fraction of the "
                                     "moments of 1, x1, x2")
    fem: tuple[str, ...] = spec_field(_STIMULUS_TYPES, check=lambda v: _known_types(v),
                                      doc="stimulus types solved by FEM in fem mode (the "
                                          "others keep their closed-form laws)")

    def __post_init__(self):
        if self.model == "closed-form":
            for k in ("D", "D_section", "D_axial"):
                if getattr(self, k):
                    raise ScenarioError(k, "diffusion needs transport.model = 'fem' (the "
                                           "closed-form laws are the D = 0 limit)")

    @property
    def diffusivity_section(self) -> float:
        return self.D if self.D_section is None else self.D_section

    @property
    def diffusivity_axial(self) -> float:
        return self.D if self.D_axial is None else self.D_axial


@dataclass(frozen=True)
class Light:
    """A light: a point ``position``, a plane wave from ``direction`` (unit vector towards
    the light), or ``path = "arc"``: ``p(t) = (R cos wt, Y, R sin wt)`` (SI Sec. 8C)."""

    position: Vec3 | None = spec_field(None, length=3)
    direction: Vec3 | None = spec_field(None, length=3, check=_nonzero3, direction=True)
    path: str | None = spec_field(None, check=one_of("arc"))
    R: float | None = spec_field(None, check=positive)
    Y: float | None = spec_field(None)
    omega: float | None = spec_field(None, doc="angular speed of the path / day-night cycle")

    def __post_init__(self):
        given = [k for k in ("position", "direction", "path") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ScenarioError("", "give exactly one of 'position', 'direction', 'path'"
                                f" (got {given or 'none'})")
        if self.path == "arc":
            for k in ("R", "Y", "omega"):
                if getattr(self, k) is None:
                    raise ScenarioError(k, "missing required key for path = 'arc'")
        else:
            for k in ("R", "Y"):
                if getattr(self, k) is not None:
                    raise ScenarioError(k, "only used with path = 'arc'")

    def position_at(self, t: float) -> np.ndarray | None:
        if self.position is not None:
            return np.asarray(self.position, float)
        if self.path == "arc":
            w = self.omega * t
            return np.array([self.R * math.cos(w), self.Y, self.R * math.sin(w)])
        return None


@dataclass(frozen=True)
class Gravitropism:
    """SI Eqs. 33-34: ``d uhat1/dt = C f2``, ``d uhat2/dt = -C f1``.

    In fem mode the auxin solves SI Eq. 27 on the section with drift ``k``, turnover
    ``Q``, ring source ``C_in`` at ``r0`` (default half the inradius) and central sink
    ``C_out``; the growth sensitivity is derived so that ``C`` keeps its meaning,
    ``beta = C I1 Q^2 / (k (C_in - C_out))`` (SI Sec. 4B), and ``A_star`` defaults to the
    mean auxin ``(C_in - C_out)/(Q area)`` (no axial growth, SI Eq. 35). The default
    ``Q = 40 k / a`` puts the transport length ``k/Q`` at a twentieth of the distance
    from the source to the wall, where the closed form holds (validation/section.py).
    """

    C: float = spec_field(doc="C_grav")
    k: float = spec_field(1.0, check=positive, doc="fem: drift rate")
    Q: float | None = spec_field(None, check=positive, doc="fem: turnover (default 40 k/a)")
    C_in: float = spec_field(1.0, doc="fem: ring source per section")
    C_out: float = spec_field(0.5, check=nonnegative, doc="fem: central sink per section")
    r0: float | None = spec_field(None, check=positive, doc="fem: ring radius (default a/2)")
    A_star: float | None = spec_field(None, doc="fem: growth threshold (default mean auxin)")
    latency: float = spec_field(0.0, check=nonnegative, doc="lag before the response starts: "
                                "none before t = latency (counted from the stimulus' start), "
                                "then the response to the stimulus as it was latency earlier")
    type: str = spec_field("gravitropism")

    def __post_init__(self):
        if not self.C_in > self.C_out:
            raise ScenarioError("C_in", f"must exceed C_out = {self.C_out} (net auxin "
                                        f"C_in - C_out > 0 drives the response)")


@dataclass(frozen=True)
class Phototropism:
    """SI Eq. 39 with the transport delay ``(l - s)/U``; intensity ``I(t)`` (SI Sec. 8C)."""

    C: float = spec_field(doc="C_photo")
    U: float = spec_field(check=positive, doc="axial auxin speed")
    light: Light = spec_field()
    Q: float = spec_field(0.0, check=nonnegative, doc="turnover")
    intensity: str = spec_field("constant", check=one_of("constant", "day-night"))
    latency: float = spec_field(0.0, check=nonnegative, doc="lag before the response starts: "
                                "none before t = latency (counted from the stimulus' start), "
                                "then the response to the stimulus as it was latency earlier")
    type: str = spec_field("phototropism")

    def __post_init__(self):
        if self.intensity == "day-night" and self.light.omega is None:
            raise ScenarioError("light.omega", "needed by intensity = 'day-night' "
                                               "(I = max(0, sin omega t))")


@dataclass(frozen=True)
class Nutation:
    """SI Eqs. 43-44, ``theta(t) = theta0 + omega t + alpha sin(omega_hat t)``."""

    C: float = spec_field(doc="C_circ")
    U: float = spec_field(check=positive)
    Q: float = spec_field(0.0, check=nonnegative)
    source: float | None = spec_field(None, check=nonnegative,
                                      doc="S_c, material position of the oscillator (default tip)")
    theta0: float = spec_field(0.0)
    omega: float = spec_field(1.0)
    alpha: float = spec_field(0.0)
    omega_hat: float = spec_field(0.0)
    until: str | None = spec_field(None, check=one_of("contact"),
                                   doc="'contact': switched off at the first pole contact")
    latency: float = spec_field(0.0, check=nonnegative, doc="lag before the response starts: "
                                "none before t = latency (counted from the stimulus' start), "
                                "then the response to the stimulus as it was latency earlier")
    type: str = spec_field("nutation")


@dataclass(frozen=True)
class Thigmotropism:
    """SI Eqs. 57-58 about the contact ``S_c`` at angle ``psi_c``, signal ``exp(-decay t)``
    (SI Eq. 61).

    How the stem wraps a pole, ``wrap``:

    - ``"contact"`` (the default when the scenario has a pole): the curvature keeps
      evolving and the solid pole's reaction keeps the stem outside it;
    - ``"freeze"`` (the default with a ``pole_radius`` and no pole obstacle): the SI's
      rule, Sec. 8F: the curvature of a node is frozen once it reaches the pole-limited
      ``khat`` (:func:`~coupling.pole_limited_curvature`).
    """

    C: float = spec_field(doc="C_thig")
    U: float = spec_field(check=positive)
    Q: float = spec_field(0.0, check=nonnegative)
    omega: float = spec_field(0.0, doc="rotational auxin speed in the section")
    contact: float = spec_field(0.0, check=nonnegative, doc="S_c")
    angle: float = spec_field(math.pi / 2, doc="psi_c")
    pole_radius: float | None = spec_field(None, check=positive, doc="c")
    decay: float = spec_field(0.0, check=nonnegative, doc="beta of SI Eq. 61")
    from_contact: bool = spec_field(False, doc="switched on at the first pole contact, with "
                                    "contact and angle taken from it; the stem below S_c "
                                    "then holds its shape (SI Sec. 8G)")
    wrap: str | None = spec_field(None, check=one_of("contact", "freeze"),
                                  doc="'contact': a solid pole limits the wrap; 'freeze': "
                                      "the curvature freezes at khat (SI Sec. 8F)")
    latency: float = spec_field(0.0, check=nonnegative, doc="lag before the response starts: "
                                "none before t = latency (counted from the stimulus' start), "
                                "then the response to the stimulus as it was latency earlier")
    type: str = spec_field("thigmotropism")


Stimulus = Gravitropism | Phototropism | Nutation | Thigmotropism
STIMULI = {
    "gravitropism": Gravitropism,
    "phototropism": Phototropism,
    "nutation": Nutation,
    "thigmotropism": Thigmotropism,
}


@dataclass(frozen=True)
class Obstacle:
    """A rigid, solid obstacle in the Kirchhoff equilibrium (frictionless unilateral
    contact, :class:`rod.Equilibrium`).

    - ``corner``: the canopy block ``x <= px, y >= py`` of SI Sec. 6 through ``point``:
      its edge and both faces are solid (the SI's point contact at the corner is the
      edge's sliding contact).
    - ``pole``: the cylinder of radius ``radius`` (the SI's ``c``) about the line through
      ``point`` along ``axis`` (default: vertical, against gravity), infinite, or with a
      ``length`` the capsule over the axis segment from ``point`` (SI Secs. 8F-8G). The
      centreline keeps at least ``radius + a`` from the axis (``a`` the rod radius).
    """

    type: str = spec_field(check=one_of("corner", "pole"))
    point: Vec3 = spec_field(length=3)
    radius: float | None = spec_field(None, check=positive)
    axis: Vec3 | None = spec_field(None, length=3, check=_nonzero3, direction=True,
                                   doc="pole: axis direction (default vertical)")
    length: float | None = spec_field(None, check=positive,
                                      doc="pole: length of a finite pole (default infinite)")

    def __post_init__(self):
        if self.type == "pole" and self.radius is None:
            raise ScenarioError("radius", "missing required key for a pole")
        if self.type == "corner":
            for k in ("radius", "axis", "length"):
                if getattr(self, k) is not None:
                    raise ScenarioError(k, "a corner has no " + k)


@dataclass(frozen=True)
class Output:
    vtk: bool = spec_field(True, doc="write rod.pvd and its .vtp series")
    tissue: bool = spec_field(True, doc="fem mode: write tissue.pvd (the 3D stem with auxin, g)")
    tissue_stations: int = spec_field(21, check=at_least(2),
                                      doc="fem mode: cross-sections drawn along the stem")
    tissue_frames: int = spec_field(26, check=at_least(1),
                                    doc="fem mode: at most this many tissue frames")


@dataclass(frozen=True)
class Scenario:
    """A whole run: the contract's scenario file as typed, validated data."""

    time: Time = spec_field()
    name: str = spec_field("scenario")
    description: str = spec_field("")
    rod: Rod = spec_field(Rod())
    growth: Growth = spec_field(Growth())
    mechanics: Mechanics = spec_field(Mechanics())
    transport: Transport = spec_field(Transport())
    stimulus: tuple = spec_field(())
    obstacle: tuple = spec_field(())
    output: Output = spec_field(Output())

    @property
    def stimuli(self) -> tuple[Stimulus, ...]:
        return self.stimulus

    def replace(self, **changes) -> Scenario:
        return dataclasses.replace(self, **changes)


def check_cross(sc: Scenario) -> None:
    """Checks that involve several tables (:class:`ScenarioError` naming the key): among
    them what a run can hold (output times, steps, memory: :mod:`coupling._limits`) and
    the stability limit of the explicit schemes for autotropism."""
    loaded = sc.mechanics.self_weight > 0 or any(ob.type == "corner" for ob in sc.obstacle)
    size = check_run_size(sc.time.end, sc.time.dt, sc.time.output_interval, sc.rod.nodes,
                          loaded)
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
