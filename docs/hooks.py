"""MkDocs hooks: the pages that must not drift from the code are generated at build time.

- ``<!-- gen:scenario-keys -->``: every scenario key, from the spec dataclasses of
  ``coupling`` (type, default, check and doc of each field's metadata);
- ``<!-- gen:cli -->``: the help of every ``tropism`` command, from its parser;
- ``<!-- gen:sweep-example -->``: the commented template of ``tropism sweep --example``;
- ``<!-- gen:validation -->``: ``validation/README.md`` with its figures copied in.

A field without a doc (in its ``spec_field(doc=...)`` or in :data:`DOCS` below) or an
entry of :data:`DOCS` naming no field is logged as a warning, which fails
``mkdocs build --strict`` (``tests/test_docs.py``).
"""

from __future__ import annotations

import dataclasses
import logging
import re
import typing
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
log = logging.getLogger("mkdocs.hooks.tropism")

# Meaning of the fields whose spec declares no doc, by "Class.field". Keep these short;
# a doc given in the spec (coupling/_specs.py, _stimulus_specs.py: spec_field(doc=...))
# takes precedence.
DOCS = {
    "Scenario.name": "the run's name (default output folder runs/NAME)",
    "Scenario.description": "one line shown by tropism presets",
    "Scenario.time": "`[time]`: the time span and steps",
    "Scenario.rod": "`[rod]`: the stem",
    "Scenario.growth": "`[growth]`: axial growth and autotropism",
    "Scenario.mechanics": "`[mechanics]`: gravity, loads, stiffness",
    "Scenario.transport": "`[transport]`: closed-form laws or finite elements",
    "Scenario.stimulus": "`[[stimulus]]`: one table per stimulus; their rates add (SI Eq. 50)",
    "Scenario.obstacle": "`[[obstacle]]`: corners and poles",
    "Scenario.output": "`[output]`: what the run folder gets",
    "Rod.initial_curvature": "(uhat1, uhat2) at t = 0, uniform along the stem",
    "Rod.base": "`[rod.base]`: the clamped base's position and frame",
    "Rod.base_rotation": "`[rod.base_rotation]`: a tilted, spinning base",
    "Rod.section": "`[rod.section]`: the cross-section's shape (fem mode)",
    "Base.position": "r(0), the base point",
    "Base.d3": "the base tangent (normalised)",
    "Base.d1": "the first director at the base (orthogonal to d3; d2 = d3 x d1)",
    "BaseRotation.tilt": "tilt of the base about the global y axis [rad]",
    "BaseRotation.rate": "spin of the base about its tangent: angle 2 pi rate t",
    "SectionSpec.shape": "disk (radius rod.radius), ellipse (a, b) or mesh (a file)",
    "SectionSpec.a": "ellipse semi-axis along d1",
    "SectionSpec.b": "ellipse semi-axis along d2",
    "SectionSpec.mesh": "a triangle mesh file meshio reads (shape = 'mesh')",
    "Growth.model": "'uniform' (gamma = 1 + rate t) or 'tip' (the tip-focused law)",
    "Transport.model": "'closed-form' (the D = 0 laws) or 'fem' (auxin by finite elements)",
    "Transport.D_section": "diffusivity across the stem (default D)",
    "Transport.D_axial": "diffusivity along the stem (default D)",
    "Transport.n_rho": "Chebyshev points in |f| of the gravitropic drift response",
    "Light.position": "a point light at this position",
    "Light.direction": "a light at infinity: unit vector towards it",
    "Light.path": "'arc': a light moving on p(t) = (R cos wt, Y, R sin wt)",
    "Light.R": "radius of the arc",
    "Light.Y": "height (y) of the arc",
    "Gravitropism.type": "'gravitropism'",
    "Phototropism.light": "`[stimulus.light]`: position, direction or path",
    "Phototropism.intensity": "'constant' or 'day-night': I = max(0, sin omega t)",
    "Phototropism.type": "'phototropism'",
    "Nutation.U": "axial auxin speed",
    "Nutation.Q": "turnover",
    "Nutation.theta0": "initial phase of the oscillator",
    "Nutation.omega": "angular speed of the oscillator",
    "Nutation.alpha": "amplitude of the non-uniform part of the phase",
    "Nutation.omega_hat": "angular speed of the non-uniform part",
    "Nutation.type": "'nutation'",
    "Thigmotropism.U": "axial auxin speed",
    "Thigmotropism.Q": "turnover",
    "Thigmotropism.type": "'thigmotropism'",
    "Obstacle.type": "'corner' (a canopy x <= px, y >= py) or 'pole' (vertical)",
    "Obstacle.point": "the corner, or a point on the pole's axis",
    "Obstacle.radius": "the pole's radius",
}

# Where the SI defines what a key means, by "Class.field" (a doc naming "SI Eq. N" or
# "SI Sec. N" is read for itself).
SI = {
    "Rod.length": "Sec. 8", "Rod.radius": "Eq. 14", "Rod.base": "Eq. 12",
    "Rod.base_rotation": "Eqs. 53-55", "Rod.section": "Eq. 14",
    "Rod.initial_curvature": "Eqs. 16-17",
    "BaseRotation.tilt": "Eq. 53", "BaseRotation.rate": "Eqs. 54-55",
    "Time.scheme": "Sec. 8",
    "Growth.rate": "Eq. 20", "Growth.model": "Eqs. 20, 42", "Growth.beta": "Eq. 42",
    "Growth.delta_C": "Eq. 42", "Growth.Q": "Eq. 42", "Growth.U": "Eq. 42",
    "Growth.A_star": "Eq. 42",
    "Mechanics.gravity": "Eqs. 33-34", "Mechanics.poisson": "Eq. 11",
    "Transport.D": "Eqs. 27, 36", "Transport.D_section": "Eq. 27",
    "Transport.D_axial": "Eq. 36", "Transport.n_rho": "Eq. 27",
    "Gravitropism.C": "Eqs. 33-34", "Gravitropism.k": "Eq. 27", "Gravitropism.Q": "Eq. 27",
    "Gravitropism.C_in": "Eq. 27", "Gravitropism.C_out": "Eq. 27", "Gravitropism.r0": "Eq. 27",
    "Gravitropism.A_star": "Eqs. 18, 35",
    "Phototropism.C": "Eq. 39", "Phototropism.U": "Eqs. 36, 39", "Phototropism.Q": "Eq. 39",
    "Phototropism.light": "Eq. 37", "Phototropism.intensity": "Sec. 8C",
    "Light.path": "Sec. 8C",
    "Nutation.C": "Eqs. 43-44", "Nutation.U": "Eqs. 43-44", "Nutation.Q": "Eqs. 43-44",
    "Nutation.source": "Sec. 4D", "Nutation.theta0": "Eqs. 43-44",
    "Nutation.omega": "Eqs. 43-44", "Nutation.alpha": "Eqs. 43-44",
    "Nutation.omega_hat": "Eqs. 43-44", "Nutation.until": "Sec. 8G",
    "Thigmotropism.C": "Eqs. 57-58", "Thigmotropism.U": "Eqs. 57-58",
    "Thigmotropism.Q": "Eqs. 57-58", "Thigmotropism.omega": "Eqs. 45-46",
    "Thigmotropism.contact": "Eqs. 57-58", "Thigmotropism.angle": "Eqs. 57-58",
    "Thigmotropism.pole_radius": "Sec. 8F", "Thigmotropism.from_contact": "Sec. 8G",
    "Obstacle.type": "Sec. 6", "Obstacle.point": "Sec. 6",
}

# Defaults computed from other keys when the scenario is loaded (coupling.resolve and
# the transport's own), by "Class.field"
COMPUTED = {
    "Time.output_every": "end/100", "Transport.h": "radius/12", "Transport.D_section": "D",
    "Transport.D_axial": "D", "Gravitropism.Q": "40 k/a", "Gravitropism.r0": "a/2",
    "Gravitropism.A_star": "the mean auxin", "Nutation.source": "the tip, rod.length",
}

_SI_RE = re.compile(r"SI ((?:Eqs?|Secs?)\. [0-9A-Z][0-9A-Z,\- ]*?)(?=[),;:]|$| [a-z(])")

# the tables of a scenario, in reading order: (heading, class, how it is written)
_STIMULUS_HEADINGS = {
    "gravitropism": "`[[stimulus]]` type = \"gravitropism\"",
    "phototropism": "`[[stimulus]]` type = \"phototropism\"",
    "nutation": "`[[stimulus]]` type = \"nutation\"",
    "thigmotropism": "`[[stimulus]]` type = \"thigmotropism\"",
}


def _check_text(check) -> str:
    """What a field's check allows, read from the check itself."""
    if check is None:
        return ""
    name = getattr(check, "__name__", "")
    cells = {}
    if getattr(check, "__closure__", None):
        cells = dict(zip(check.__code__.co_freevars,
                         (c.cell_contents for c in check.__closure__), strict=True))
    if name == "positive":
        return "> 0"
    if name == "nonnegative":
        return ">= 0"
    if "choices" in cells:
        return "one of " + ", ".join(f"`{c!r}`".replace("'", '"') for c in cells["choices"])
    if "lo" in cells:
        return f">= {cells['lo']}"
    names = check.__code__.co_names + (name,)
    if "_nonzero3" in names:
        return "nonzero vector"
    if "_poisson" in names:
        return "in (-1, 0.5]"
    if "_known_types" in names:
        return "stimulus types"
    log.warning("docs: no description of the check %r", name)
    return name


def _type_text(tp, meta) -> str:
    origin = typing.get_origin(tp)
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)) and args:
        return _type_text(args[0], meta)
    if tp is float:
        return "number"
    if tp is int:
        return "integer"
    if tp is bool:
        return "true/false"
    if tp is str:
        return "string"
    if tp is tuple:
        return "array of tables"
    if origin is tuple:
        n = meta.get("length")
        item = args[0] if args else None
        if item is str:
            return "list of strings"
        return f"{n} numbers" if n else "list"
    if dataclasses.is_dataclass(tp):
        return "table"
    return str(tp)


def _default_text(cls, f) -> str:
    computed = COMPUTED.get(f"{cls.__name__}.{f.name}")
    if computed:
        return f"{computed} (computed)"
    if f.default is dataclasses.MISSING:
        return "**required**"
    v = f.default
    if v is None:
        return "(see meaning)" if "default" in f.metadata.get("doc", "") else "unset"
    if dataclasses.is_dataclass(v):
        return "(table)"
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, tuple):
        if not v:
            return "none"
        return "`[" + ", ".join(f'"{x}"' if isinstance(x, str) else f"{x:g}" for x in v) + "]`"
    if isinstance(v, float):
        return f"`{v:.8g}`"
    return f"`{v}`"


def _doc(cls, f, seen: set) -> str:
    key = f"{cls.__name__}.{f.name}"
    seen.add(key)
    text = f.metadata.get("doc") or DOCS.get(key, "")
    if not text:
        log.warning("docs: scenario key %s has no doc (spec_field(doc=...) or DOCS)", key)
    return text


def _si(cls, f, doc: str) -> str:
    key = f"{cls.__name__}.{f.name}"
    if key in SI:
        return SI[key]
    m = _SI_RE.search(doc)
    return m.group(1).strip() if m else ""


def _table(cls, prefix: str, seen: set, nested: list) -> str:
    hints = typing.get_type_hints(cls)
    rows = ["| key | type | default | allowed | meaning | SI |", "|---|---|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        key = f.metadata.get("key") or f.name
        tp = hints[f.name]
        doc = _doc(cls, f, seen)
        if dataclasses.is_dataclass(tp) or (typing.get_origin(tp) in (typing.Union,)
                                            and any(dataclasses.is_dataclass(a)
                                                    for a in typing.get_args(tp))):
            inner = tp if dataclasses.is_dataclass(tp) else next(
                a for a in typing.get_args(tp) if dataclasses.is_dataclass(a))
            nested.append((f"{prefix}.{key}" if prefix else key, inner))
        cell = doc.replace("|", "\\|")
        rows.append(f"| `{key}` | {_type_text(tp, f.metadata)} | {_default_text(cls, f)} | "
                    f"{_check_text(f.metadata.get('check'))} | {cell} | {_si(cls, f, doc)} |")
    return "\n".join(rows)


def _first_paragraph(cls) -> str:
    doc = (cls.__doc__ or "").strip()
    if not doc or doc.startswith(cls.__name__ + "("):  # dataclass's generated signature
        return ""
    para = doc.split("\n\n")[0]
    return " ".join(line.strip() for line in para.splitlines()).replace("``", "`")


def _section(heading: str, cls, prefix: str, seen: set) -> list[str]:
    nested: list = []
    out = [f"### {heading}", ""]
    intro = _first_paragraph(cls)
    if intro:
        out += [intro, ""]
    out += [_table(cls, prefix, seen, nested), ""]
    for name, inner in nested:
        out += _section(f"`[{name}]`", inner, name, seen)
    return out


def scenario_keys() -> str:
    """The Markdown reference of every scenario key."""
    import coupling

    seen: set = set()
    sc = coupling.Scenario
    lines = _section("Top level", sc, "", seen)
    # nested tables of the top level are listed by _section already; then the lists
    for kind, cls in coupling.STIMULI.items():
        lines += _section(_STIMULUS_HEADINGS[kind], cls, "stimulus.N", seen)
    lines += _section("`[[obstacle]]`", coupling.Obstacle, "obstacle.N", seen)
    for key in DOCS.keys() | SI.keys() | COMPUTED.keys():
        if key not in seen:
            log.warning("docs: %s in docs/hooks.py names no scenario key", key)
    return "\n".join(lines)


def cli_help() -> str:
    """The help of ``tropism`` and of every command, as the terminal shows it."""
    import argparse
    import os

    from tropism.cli import build_parser

    os.environ["COLUMNS"] = "92"
    parser = build_parser()
    out = ["## `tropism`", "", "```text", parser.format_help().rstrip(), "```", ""]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out += [f"## `tropism {name}`", "", "```text", sub.format_help().rstrip(),
                        "```", ""]
    return "\n".join(out)


def sweep_example() -> str:
    from tropism.sweep import EXAMPLE

    return "```toml\n" + EXAMPLE.rstrip() + "\n```"


_VALIDATION_FIGURES = ("diffusion_study.png",)


def validation_page() -> str:
    text = (ROOT / "validation" / "README.md").read_text()
    text = text.split("\n", 1)[1]  # the page has its own title
    for fig in _VALIDATION_FIGURES:
        text = text.replace(f"]({fig})", f"](figures/{fig})")
    # the scripts and files it names live in the repository's validation/ folder
    return text


_MARKERS = {
    "<!-- gen:scenario-keys -->": scenario_keys,
    "<!-- gen:cli -->": cli_help,
    "<!-- gen:sweep-example -->": sweep_example,
    "<!-- gen:validation -->": validation_page,
}


def on_page_markdown(markdown, page, config, files, **kwargs):
    for marker, make in _MARKERS.items():
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown


def on_files(files, config, **kwargs):
    from mkdocs.structure.files import File

    for fig in _VALIDATION_FIGURES:
        files.append(File.generated(config, f"figures/{fig}",
                                    abs_src_path=str(ROOT / "validation" / fig)))
    return files
