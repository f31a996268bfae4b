"""The model's parameters: typed, validated, frozen specs with their defaults.

One frozen dataclass per table of a scenario (``Rod``, ``Time``, ``Growth``,
``Mechanics``, ``Transport``, ``Obstacle``, ``Output``; one per stimulus in
:mod:`coupling._stimulus_specs`) and the whole :class:`Scenario`. Each field declares its
default, check and doc (:mod:`coupling._fields`); cross-field checks sit in
``__post_init__`` and :func:`~coupling.check_cross` (those involving several tables), and
:func:`~coupling.resolve` fills in the defaults that depend on other tables (a gravitropic
source ring at half the inradius, a nutation source at the tip, ...), so that a resolved
scenario states every value a run uses; both are in :mod:`coupling._resolve`. Reading and
writing scenario files is the application's (``tropism``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from rod import rotation_about

from ._errors import ScenarioError
from ._fields import (
    Vec3,
    _nonzero3,
    at_least,
    in_range,
    nonnegative,
    one_of,
    positive,
    spec_field,
)
from ._limits import unit
from ._stimulus_specs import Stimulus

__all__ = [
    "Base",
    "BaseRotation",
    "SectionSpec",
    "Rod",
    "Time",
    "Growth",
    "Mechanics",
    "Transport",
    "Obstacle",
    "Output",
    "Scenario",
]

# Two unit vectors count as orthogonal when |a . b| is below this (input typed by hand
# to ~8 digits, e.g. cos(pi/3), must pass).
_ORTHO_TOL = 1e-6


_STIMULUS_TYPES = ("gravitropism", "phototropism", "nutation", "thigmotropism")


def _known_types(v) -> str | None:
    bad = [x for x in v if x not in _STIMULUS_TYPES]
    return f"unknown stimulus type(s) {bad}; known: {list(_STIMULUS_TYPES)}" if bad else None


@dataclass(frozen=True)
class Base:
    """Clamped base (SI Eq. 12): position and frame at ``S = 0``; ``d2 = d3 x d1``."""

    position: Vec3 = spec_field((0.0, 0.0, 0.0), length=3, doc="r(0), the base point")
    d3: Vec3 = spec_field((0.0, 0.0, 1.0), length=3, check=_nonzero3, direction=True,
                          doc="the base tangent (normalised)")
    d1: Vec3 = spec_field((1.0, 0.0, 0.0), length=3, check=_nonzero3, direction=True,
                          doc="the first director at the base (orthogonal to d3; d2 = d3 x d1)")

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

    tilt: float = spec_field(0.0, doc="tilt of the base about the global y axis [rad]", si="Eq. 53")
    rate: float = spec_field(0.0,
                             doc="spin of the base about its tangent: angle 2 pi rate t",
                             si="Eqs. 54-55")


@dataclass(frozen=True)
class SectionSpec:
    """Cross-section shape (SI Eq. 14: recentred, principal axes along d1, d2).

    ``disk`` of radius ``rod.radius``; ``ellipse`` with semi-axes ``a`` (along ``d1``)
    and ``b``; or ``mesh``, a triangle mesh file meshio reads. Used in fem mode.
    """

    shape: str = spec_field("disk", check=one_of("disk", "ellipse", "mesh"),
                            doc="disk (radius rod.radius), ellipse (a, b) or mesh (a file)")
    a: float | None = spec_field(None, check=positive, doc="ellipse semi-axis along d1")
    b: float | None = spec_field(None, check=positive, doc="ellipse semi-axis along d2")
    mesh: str | None = spec_field(None, doc="a triangle mesh file meshio reads (shape = 'mesh'); "
                                  "a relative path is read from the scenario file's folder "
                                  "(from the current folder in a preset, a table or --set), "
                                  "and written absolute to the run folder's scenario.toml")

    def __post_init__(self):
        if self.shape == "ellipse":
            for k in ("a", "b"):
                if getattr(self, k) is None:
                    raise ScenarioError(k, "missing required key for shape = 'ellipse'")
        if self.shape == "mesh" and self.mesh is None:
            raise ScenarioError("mesh", "missing required key for shape = 'mesh'")
        if self.shape != "mesh" and self.mesh is not None:
            raise ScenarioError("mesh", "set shape = 'mesh' to read a mesh file")
        if self.shape != "ellipse":  # (a disk's a = 0.05 was ignored without a word)
            for k in ("a", "b"):
                if getattr(self, k) is not None:
                    raise ScenarioError(k, f"is an ellipse's semi-axis: set shape = 'ellipse' "
                                           f"to use it (a {self.shape} section ignores it)")


@dataclass(frozen=True)
class Rod:
    length: float = spec_field(1.0, check=positive, doc="L, initial length", si="Sec. 8")
    radius: float = spec_field(0.02, check=positive, doc="a, disk radius", si="Eq. 14")
    nodes: int = spec_field(201, check=at_least(3), doc="material points, uniform in S")
    initial_curvature: tuple[float, ...] = spec_field((0.0, 0.0), length=2,
                                                      doc="(uhat1, uhat2) at t = 0, uniform along "
                                                          "the stem",
                                                      si="Eqs. 16-17")
    base: Base = spec_field(Base(),
                            doc="`[rod.base]`: the clamped base's position and frame",
                            si="Eq. 12")
    base_rotation: BaseRotation = spec_field(BaseRotation(),
                                             doc="`[rod.base_rotation]`: a tilted, spinning base",
                                             si="Eqs. 53-55")
    section: SectionSpec = spec_field(SectionSpec(),
                                      doc="`[rod.section]`: the cross-section's shape (fem mode)",
                                      si="Eq. 14")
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
                                            doc="output interval (default end/100)",
                                            computed="end/100")
    scheme: str = spec_field("heun", check=one_of("heun", "euler"),
                             doc="'heun' (2nd order) or 'euler' (forward Euler, as the SI)",
                             si="Sec. 8")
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

    model: str = spec_field("uniform", check=one_of("uniform", "tip"),
                            doc="'uniform' (gamma = 1 + rate t) or 'tip' (the tip-focused law)",
                            si="Eqs. 20, 42")
    rate: float = spec_field(0.0, doc="uniform d gamma/dt", si="Eq. 20")
    autotropism: float = spec_field(0.0, check=nonnegative, doc="xi of SI Eq. 22")
    beta: float = spec_field(1.0, check=nonnegative, doc="tip law: growth sensitivity", si="Eq. 42")
    delta_C: float = spec_field(0.0, doc="tip law: net source C_in - C_out", si="Eq. 42")
    Q: float = spec_field(1.0, check=positive, doc="tip law: turnover", si="Eq. 42")
    U: float = spec_field(1.0, check=positive, doc="tip law: transport speed", si="Eq. 42")
    A_star: float = spec_field(0.0, doc="tip law: growth threshold", si="Eq. 42")

    def __post_init__(self):
        if self.model == "tip" and self.rate:
            raise ScenarioError("rate", "is the uniform law's; set model = 'uniform' or drop it")


def _diffusivity(v) -> str | None:
    """``0`` (no diffusion) or a diffusivity the solvers divide by (Peclet numbers)."""
    if v == 0:
        return None
    return nonnegative(v) or positive(v)


def _fraction(v) -> str | None:
    """In ``(0, 1)``."""
    return positive(v) or (None if v < 1 else f"must be < 1 (a fraction), got {v!r}")


def _poisson(v) -> str | None:
    return None if -1.0 < v <= 0.5 else f"must lie in (-1, 0.5], got {v!r}"


@dataclass(frozen=True)
class Mechanics:
    """Loads and stiffness. With ``self_weight > 0`` or an obstacle (a corner, a pole)
    the rod's equilibrium is solved at every step (SI Secs. 1, 6, Eq. 56), else
    ``u = uhat``.

    Stiffness (SI Eq. 11), nondimensional by the bending stiffness of the disk:
    ``K1 = K2 = 1``, ``K3 = mu J / (E I) = 1/(1 + poisson)``.
    """

    gravity: Vec3 = spec_field((0.0, 0.0, -1.0), length=3, check=_nonzero3, direction=True,
                               doc="direction of gravity (normalised)", si="Eqs. 33-34")
    self_weight: float = spec_field(0.0, check=nonnegative, doc="G of SI Eq. 56")
    poisson: float = spec_field(0.5, check=_poisson, doc="Poisson ratio (K3 = 1/(1+nu))",
                                si="Eq. 11")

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

    model: str = spec_field("closed-form", check=one_of("closed-form", "fem"),
                            doc="'closed-form' (the D = 0 laws) or 'fem' (auxin by finite "
                                "elements)")
    D: float = spec_field(0.0, check=_diffusivity, doc="auxin diffusivity (fem only)",
                          si="Eqs. 27, 36")
    D_section: float | None = spec_field(None, check=_diffusivity,
                                         doc="diffusivity across the stem (default D)",
                                         si="Eq. 27",
                                         computed="D")
    D_axial: float | None = spec_field(None, check=_diffusivity,
                                       doc="diffusivity along the stem (default D)",
                                       si="Eq. 36",
                                       computed="D")
    h: float | None = spec_field(None, check=positive, doc="section mesh size",
                                 computed="radius/12")
    n_rho: int = spec_field(13, check=in_range(2, 200, "Chebyshev points converge "
                                               "spectrally; each is a FEM solve"),
                                               doc="Chebyshev points in |f| of the gravitropic "
                                                   "drift response",
                                               si="Eq. 27")
    scheme: str = spec_field("trbdf2", check=one_of("trbdf2", "cn"),
                             doc="time scheme of the axial transport")
    axial_refine: int = spec_field(2, check=in_range(1, 64, "each multiplies the axial "
                                                          "unknowns"),
                                   doc="axial elements per rod segment")
    mode_tol: float = spec_field(1e-6, check=_fraction,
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
                                           "closed-form laws are the SI's zero-diffusion "
                                           "laws)")

    @property
    def diffusivity_section(self) -> float:
        return self.D if self.D_section is None else self.D_section

    @property
    def diffusivity_axial(self) -> float:
        return self.D if self.D_axial is None else self.D_axial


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

    Both are solid from the start: one that overlaps the stem at ``t = 0`` (its initial
    shape, curved by ``rod.initial_curvature``; the block reaching the centreline, a pole's
    surface closer than ``a`` to it) is refused naming ``obstacle.N.point``.
    """

    type: str = spec_field(check=one_of("corner", "pole"),
                           doc="'corner' (a canopy x <= px, y >= py) or 'pole' (a solid "
                               "cylinder; vertical unless axis is given)",
                           si="Sec. 6")
    point: Vec3 = spec_field(length=3, doc="the corner, or a point on the pole's axis", si="Sec. 6")
    radius: float | None = spec_field(None, check=positive, doc="the pole's radius")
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
    vtk: bool = spec_field(True, doc="write the VTK frames: rod.pvd and its .vtp series, and "
                                     "tissue.pvd in fem mode (false: none of them)")
    tissue: bool = spec_field(True, doc="fem mode, with output.vtk: write tissue.pvd (the 3D "
                                        "stem with auxin, g)")
    tissue_stations: int = spec_field(21, check=at_least(2),
                                      doc="fem mode: cross-sections drawn along the stem")
    tissue_frames: int = spec_field(26, check=at_least(1),
                                    doc="fem mode: at most this many tissue frames: every "
                                        "k-th output time from t = 0 and the last (1: the "
                                        "last only)")


@dataclass(frozen=True)
class Scenario:
    """A whole run: the contract's scenario file as typed, validated data."""

    time: Time = spec_field(doc="`[time]`: the time span and steps")
    name: str = spec_field("scenario", doc="the run's name (default output folder runs/NAME)")
    description: str = spec_field("", doc="one line shown by tropism presets")
    rod: Rod = spec_field(Rod(), doc="`[rod]`: the stem")
    growth: Growth = spec_field(Growth(), doc="`[growth]`: axial growth and autotropism")
    mechanics: Mechanics = spec_field(Mechanics(), doc="`[mechanics]`: gravity, loads, stiffness")
    transport: Transport = spec_field(Transport(),
                                      doc="`[transport]`: closed-form laws or finite elements")
    stimulus: tuple = spec_field((),
                                 doc="`[[stimulus]]`: one table per stimulus; their rates add (SI "
                                     "Eq. 50)")
    obstacle: tuple = spec_field((), doc="`[[obstacle]]`: corners and poles")
    output: Output = spec_field(Output(), doc="`[output]`: what the run folder gets")

    @property
    def loaded(self) -> bool:
        """Whether the rod's equilibrium is solved (self-weight, or any obstacle: corner or
        pole), else ``u = uhat``."""
        return self.mechanics.self_weight > 0 or bool(self.obstacle)

    @property
    def stimuli(self) -> tuple[Stimulus, ...]:
        return self.stimulus

    def replace(self, **changes) -> Scenario:
        return dataclasses.replace(self, **changes)
