"""Scenario files: TOML files or presets -> validated :class:`~coupling.Scenario` and back.

``load_scenario`` accepts a path, a preset name or a table, applies ``--set`` overrides
(dotted keys, list indices as numbers: ``stimulus.0.C=2.5``) and returns a
:class:`~coupling.Scenario` with every default filled in (:func:`coupling.resolve`).
``scenario_to_toml`` writes it back (``tomli_w``) so that the resolved file reproduces the
run.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import os
import sys
import types
import typing
from importlib import resources
from pathlib import Path

from coupling import (
    STIMULI,
    Obstacle,
    Scenario,
    ScenarioError,
    check_cross,
    resolve,
    scenario_toml,
)
from coupling import scenario_table as _scenario_table

from ._options import file_problem
from ._schema import build, check_values, field_key, show, toml_key

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "anchor_paths",
    "load_scenario",
    "scenario_from_table",
    "scenario_table",
    "scenario_to_toml",
    "apply_overrides",
    "preset_names",
    "preset_text",
    "preset_description",
    "close_match",
    "check_depth",
    "read_text_file",
    "tomllib",
]


def preset_names() -> list[str]:
    """Names of the presets shipped with the package, sorted."""
    root = resources.files("tropism") / "presets"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def preset_text(name: str) -> str:
    """The TOML text of a preset, as shipped."""
    root = resources.files("tropism") / "presets"
    f = root / f"{name}.toml"
    if not f.is_file():
        near = close_match(name, preset_names())
        raise ScenarioError(name, f"no scenario file or preset of this name{near}")
    return f.read_text()


def preset_description(name: str) -> str:
    """The ``description`` of a preset (one line)."""
    return tomllib.loads(preset_text(name)).get("description", "")


def close_match(name: str, names: list[str]) -> str:
    """A ``" (did you mean 'x'?)"`` hint for a misspelt name, or where to find the names."""
    near = difflib.get_close_matches(name, names, n=1)
    return f" (did you mean {near[0]!r}?)" if near else "; 'tropism presets' lists them"


def _parse_value(text: str, key: str = "--set"):
    """A ``--set`` value as TOML (numbers, lists, booleans, quoted strings), else a string;
    ``key`` names it in an error."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):
        return text
    except ValueError:  # an integer beyond Python's 4300-digit limit of int()
        raise ScenarioError(key, f"an integer of over 4300 digits: {text[:20]}...") from None


def plain_name(name: str) -> str:
    """A scenario's ``name`` as one plain file or folder name: path separators become
    ``_`` and a name of dots alone becomes ``scenario`` (a shared scenario file's
    ``name`` must not choose where files land, as ``"../../x"`` or an absolute path
    would)."""
    plain = name.replace("/", "_").replace("\\", "_").replace("\0", "_")
    return plain if plain.strip(".") else "scenario"


def default_folder(name: str, prefix: str = "") -> Path:
    """``runs/<prefix><name>``, the default output folder of a run or fit named ``name``
    (:func:`plain_name`)."""
    return Path("runs") / f"{prefix}{plain_name(name)}"


def _plain(value):
    """A numpy scalar or array of an override (a parameter loop's ``np.linspace``) as
    the Python number or list it holds; anything else as it is."""
    if type(value).__module__ == "numpy":
        tolist = getattr(value, "tolist", None)
        if tolist is not None:
            return tolist()
    return value


def _is_index(part: str) -> bool:
    return part.isascii() and part.isdigit()


# Tables that are a choice of kinds, whose keys depend on the kind: a table value replaces
# them whole (a light's position, direction, or path with R, Y, omega: setting
# {direction = ...} on a point light makes a light at infinity, not a light with both; a
# section's shape, disk, ellipse with a and b, or mesh with its file).
_WHOLE = frozenset({"light", "section"})


def _leaves(items):
    """``(parts, value)`` for each override ``(key, value)``, a table value taken apart
    into its own keys: ``rod = {nodes = 21}`` (and ``rod.nodes = 21`` unquoted in a
    ``[set]`` table, which TOML reads as that) sets ``rod.nodes`` and leaves the rest of
    ``[rod]`` as it is; replacing the whole table silently reset its other keys to their
    defaults. A table of :data:`_WHOLE` (a choice of kinds: a light, a section) and a list
    (a vector, the stimuli) are replaced whole; a table given for a list entry
    (``obstacle.0 = {...}``) sets the entry's keys. An empty table sets nothing, and is
    refused."""
    out = []

    def walk(parts, value):
        if isinstance(value, dict) and parts[-1] not in _WHOLE:
            if not value:
                raise ScenarioError(".".join(toml_key(p) for p in parts),
                                    "an empty table sets nothing: set the keys inside it")
            for k, v in value.items():
                walk([*parts, str(k)], v)
        else:
            out.append((parts, value))

    for key, value in items:
        walk(key.split("."), value)
    return out


def override_paths(overrides: dict) -> list[tuple[str, ...]]:
    """The key paths a table of overrides sets, each a tuple of parts (``rod.nodes = 21``
    and ``rod = {nodes = 21}`` alike: ``("rod", "nodes")``), as :func:`apply_overrides`
    applies them: for checks that two tables of overrides set different keys."""
    return [tuple(parts) for parts, _ in _leaves([(str(k), v) for k, v in overrides.items()])]


def _index(part: str, node: list, where: str) -> int:
    """The list index a key part names (``0``, ``12``; ASCII digits only)."""
    n = len(node)
    if not _is_index(part):
        raise ScenarioError(where, f"{toml_key(part)} is not a list index (the list has {n} "
                                   f"entr{'y' if n == 1 else 'ies'})")
    if part != str(int(part)):  # one key per entry: stimulus.00.C was a second stimulus.0.C
        raise ScenarioError(where, f"write the index {part} as {int(part)}")
    if int(part) >= n:
        held = f"{n} entr{'y' if n == 1 else 'ies'}" + (
            "" if not n else " (0)" if n == 1 else f" (0 to {n - 1})")
        raise ScenarioError(where, f"index {int(part)} out of range: the list has {held}")
    return int(part)


_UNKNOWN = object()  # a key the spec does not have (validation names it)


def _spec_default(table: dict, parts: list[str]):
    """The default the scenario's spec gives the key ``parts``, as a list if it is a
    tuple (a vector, or an array of tables: ``[]``); ``None`` where it takes none or one
    resolved from the other keys; :data:`_UNKNOWN` for a key the spec does not have (or
    in a stimulus of no known type). ``table`` tells a stimulus' type."""
    cls, node, i = Scenario, table, 0
    while i < len(parts) and dataclasses.is_dataclass(cls):
        fields = {field_key(f): f for f in dataclasses.fields(cls) if f.init}
        f = fields.get(parts[i])
        if f is None:
            return _UNKNOWN
        node = node.get(parts[i]) if isinstance(node, dict) else None
        if i == len(parts) - 1:
            if f.default is dataclasses.MISSING:
                return None
            return list(f.default) if isinstance(f.default, tuple) else f.default
        if cls is Scenario and parts[i] in ("stimulus", "obstacle"):
            # an entry of an array of tables: its class (a stimulus' by its type)
            if not _is_index(parts[i + 1]) or not isinstance(node, list) \
                    or int(parts[i + 1]) >= len(node):
                return None
            node = node[int(parts[i + 1])]
            kind = node.get("type") if isinstance(node, dict) else None
            cls = Obstacle if parts[i] == "obstacle" else STIMULI.get(kind) \
                if isinstance(kind, str) else None
            i += 2
            continue
        tp = typing.get_type_hints(cls)[f.name]
        if typing.get_origin(tp) in (typing.Union, types.UnionType):
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
        cls = tp
        i += 1
    return _UNKNOWN


def _default_list(table: dict, parts: list[str], where: str) -> list | dict:
    """The value a list key ``parts`` takes when the table leaves it out, so that an
    index into it (``rod.initial_curvature.1``) sets one entry: the spec's default, or
    else the value resolved from the other keys (a pole's ``axis``: against gravity).
    A key the spec does not have gets an empty table, for validation to name."""
    value = _spec_default(table, parts)
    if value is _UNKNOWN:
        return {}
    if value is None:
        try:
            value = _scenario_table(scenario_from_table(copy.deepcopy(table)))
            for part in parts:
                value = value[int(part)] if isinstance(value, list) else value.get(part)
        except ScenarioError as err:
            raise ScenarioError(where, f"takes its value from the other keys, which are not "
                                       f"valid yet ({err.key}: {err.detail}); set the whole "
                                       "list") from None
        except (AttributeError, IndexError, ValueError):
            value = None
    if value is not None and not isinstance(value, list):
        raise ScenarioError(where, "is a value, not a list")
    if not isinstance(value, list):
        raise ScenarioError(where, "has no value to index (none is given and none is the "
                                   f"default); set the whole list ({where}=[...])")
    return copy.deepcopy(value)


def apply_overrides(table: dict, overrides: list[str] | dict | None) -> dict:
    """Return a copy of ``table`` with ``KEY=VALUE`` overrides applied (dotted keys).

    A key part that is a number indexes a list (``stimulus.0.C``); a list the table
    leaves out (a vector left to its default) is filled in first with the value it
    takes, so that ``rod.initial_curvature.1=0.5`` sets one entry of the default. A part
    that does not exist yet is created as a table, so that a new key reaches validation
    (which names it if it is unknown). An index past the end, setting a key inside a
    value, or replacing a list entry whole, is refused naming the key. A table value sets
    the keys it holds, the table's others left as they are, except a light's and a
    section's, replaced whole (:func:`_leaves`); an index is written without leading
    zeros.
    """
    check_depth(table, "scenario")
    table = copy.deepcopy(table)
    if not overrides:
        return table
    if isinstance(overrides, dict):  # (numpy numbers and arrays as the Python they hold)
        items = [(str(k), _plain(v)) for k, v in overrides.items()]
    elif isinstance(overrides, (list, tuple)):
        items = []
        for ov in overrides:
            if not isinstance(ov, str) or "=" not in ov:
                shown = ov if isinstance(ov, str) and ov.strip() else show(ov)
                raise ScenarioError(shown, "an override is KEY=VALUE (e.g. stimulus.0.C=2.5)")
            k, v = ov.split("=", 1)
            items.append((k.strip(), _parse_value(v.strip(), k.strip())))
    else:
        raise ScenarioError("overrides", f"must be a list of KEY=VALUE or a table, got "
                                         f"{show(overrides)}")
    for key, value in items:
        check_depth(value, key)
    for parts, value in _leaves(items):
        shown = [toml_key(p) for p in parts]
        node = table
        for j, part in enumerate(parts[:-1]):
            where = ".".join(shown[: j + 1])
            if isinstance(node, list):
                node = node[_index(part, node, where)]
            else:
                nxt = node.get(part)
                if nxt is None and _is_index(parts[j + 1]):
                    # a vector left to its default: filled in, so the index sets one entry
                    nxt = node[part] = _default_list(table, parts[: j + 1], where)
                elif nxt is None:
                    default = _spec_default(table, parts[: j + 1])
                    if isinstance(default, list):  # a vector: its parts are indices
                        _index(parts[j + 1], default, ".".join(shown[: j + 2]))
                    nxt = node[part] = {}
                node = nxt
            if not isinstance(node, (dict, list)):
                raise ScenarioError(where, "is a value, not a table")
        if isinstance(node, list):
            i = _index(parts[-1], node, ".".join(shown))
            if isinstance(node[i], dict):
                raise ScenarioError(".".join(shown), "cannot replace a whole list entry; set "
                                                     "its keys")
            node[i] = copy.deepcopy(value)  # an entry of a vector: rod.base.d3.0=1
        else:
            node[parts[-1]] = copy.deepcopy(value)
    return table


# deepest nesting of tables and lists a scenario may have: the deepest key of the schema
# is 4 levels down (stimulus.0.light.position); a value nested deeper than this is
# refused before anything recurses into it (Python's recursion limit is ~1000)
_MAX_DEPTH = 32


def check_depth(value, where: str) -> None:
    """Refuse tables and lists nested deeper than :data:`_MAX_DEPTH` (iteratively)."""
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if d > _MAX_DEPTH:
            raise ScenarioError(where or "scenario",
                                f"nested deeper than {_MAX_DEPTH} tables or lists")
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, (list, tuple)):
            stack.extend((x, d + 1) for x in v)


def _build_list(items, key: str, factory) -> tuple:
    if not isinstance(items, (list, tuple)):
        raise ScenarioError(key, f"must be an array of tables ([[{key}]]), got {show(items)}")
    return tuple(factory(item, f"{key}.{i}") for i, item in enumerate(items))


def _build_stimulus(item, where: str):
    if not isinstance(item, dict):
        raise ScenarioError(where, f"must be a table, got {show(item)}")
    kind = item.get("type")
    if not isinstance(kind, str) or kind not in STIMULI:
        raise ScenarioError(f"{where}.type", f"must be one of {', '.join(map(repr, STIMULI))}; "
                                             f"got {show(kind)}")
    return build(STIMULI[kind], item, where)


def scenario_from_table(table: dict) -> Scenario:
    """Validate a whole scenario table (as read from TOML) and build the resolved
    :class:`~coupling.Scenario`."""
    if not isinstance(table, dict):
        raise ScenarioError("scenario", f"must be a table, got {show(table)}")
    table = dict(table)
    stimuli = _build_list(table.pop("stimulus", []), "stimulus", _build_stimulus)
    obstacles = _build_list(table.pop("obstacle", []), "obstacle",
                            lambda item, where: build(Obstacle, item, where))
    sc = build(Scenario, table)
    sc = dataclasses.replace(sc, stimulus=stimuli, obstacle=obstacles)
    check_cross(sc)
    sc = resolve(sc)
    check_values(sc)  # the defaults resolve derived from other keys
    return sc


def load_scenario(source: str | os.PathLike | dict | Scenario,
                  overrides: list[str] | dict | None = None) -> Scenario:
    """Load a scenario from a TOML path, a preset name, a table or a :class:`Scenario`.

    Parameters
    ----------
    source
        Path to a ``.toml`` file, the name of a preset (``tropism presets``), a table as
        read from TOML, or a scenario (overrides then apply to its resolved table).
    overrides
        ``["stimulus.0.C=2.5", ...]`` or ``{"stimulus.0.C": 2.5}``.

    Raises
    ------
    ScenarioError
        Naming the key (or the file) of the first problem found.
    """
    if isinstance(source, Scenario):
        table = scenario_table(source)
    elif isinstance(source, dict):
        table = source
    elif isinstance(source, (str, os.PathLike)):
        text, origin, folder = read_source(source)
        table = parse_toml(text, origin)
        if folder is not None:
            table = anchor_paths(table, folder)
    else:
        raise ScenarioError("scenario", "must be a file, a preset name, a table or a "
                                        f"Scenario, got {show(source)}")
    return scenario_from_table(apply_overrides(table, overrides))


def parse_toml(text: str, origin: str) -> dict:
    """The table of TOML ``text``, or a :class:`ScenarioError` naming ``origin`` (a file,
    a preset): invalid TOML, or nested too deeply for the parser's recursion."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(origin, f"not valid TOML ({err})") from None
    except RecursionError:
        raise ScenarioError(origin, "not valid TOML (nested too deeply)") from None
    except ValueError:  # tomllib's int() of over 4300 digits, Python's own limit
        raise ScenarioError(origin, "not valid TOML (an integer of over 4300 digits)") \
            from None


def read_text_file(path: Path, what: str = "scenario file") -> str:
    """The UTF-8 text of a file, or a :class:`ScenarioError` naming it (a directory, not
    a regular file, a file that cannot be read, bytes that are not UTF-8 text)."""
    problem = file_problem(path, f"a {what}")
    if problem is not None and path.exists():  # (a missing file: "cannot read" below)
        raise ScenarioError(str(path), problem)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise ScenarioError(str(path), f"cannot read the {what} ({err.strerror or err})") \
            from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(str(path), f"not a text file (not UTF-8: byte "
                                       f"0x{data[err.start]:02x} at offset {err.start})") from None
    return text.removeprefix("\ufeff")  # (a byte-order mark, as some editors save UTF-8)


def read_source(source) -> tuple[str, str, Path | None]:
    """``(text, origin, folder)`` of a scenario file (``folder``: the file's) or a preset
    name (``folder``: ``None``)."""
    path = Path(source)
    if path.is_file() or path.is_dir():
        return read_text_file(path), str(path), path.parent
    if path.exists():  # a device, a FIFO, a socket: /dev/null is not an empty file
        raise ScenarioError(str(source), file_problem(path, "a scenario file"))
    if path.suffix == ".toml" or os.sep in str(source):
        raise ScenarioError(str(source), "no scenario file at this path")
    return preset_text(str(source)), f"preset {source}", None


def anchor_paths(table: dict, folder: str | os.PathLike) -> dict:
    """``table`` (a scenario file's) with its relative file paths (``rod.section.mesh``)
    made absolute against ``folder``, the file's own folder: a scenario file names the
    files next to it, wherever it is run from. Anything not a path is left for
    validation to name."""
    section = table.get("rod", {}).get("section") if isinstance(table.get("rod"), dict) \
        else None
    mesh = section.get("mesh") if isinstance(section, dict) else None
    if not isinstance(mesh, str) or os.path.isabs(mesh):
        return table
    table = copy.copy(table)
    table["rod"] = {**table["rod"], "section": {**section,
                                                "mesh": os.path.abspath(Path(folder) / mesh)}}
    return table


def scenario_table(sc: Scenario) -> dict:
    """The resolved table of a scenario: every key with its value, defaults included
    (:func:`coupling.scenario_table`)."""
    return _scenario_table(sc)


def scenario_to_toml(sc: Scenario) -> str:
    """TOML text of the resolved scenario (loading it gives an equal :class:`Scenario`)."""
    return scenario_toml(sc)


def computed_unset(sc: Scenario) -> list[tuple[str, str]]:
    """``(dotted key, rule)`` of every key left unset whose default a run computes from
    other keys (``spec_field(computed=...)``: ``transport.h``, ``radius/12``): TOML has no
    null, so :func:`scenario_to_toml` cannot write them, and ``tropism show --resolved``
    lists them at its end, as comments."""
    out = []

    def walk(obj, prefix):
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            key = f"{prefix}{f.name}"
            if v is None and f.metadata.get("computed"):
                out.append((key, f.metadata["computed"]))
            elif dataclasses.is_dataclass(v):
                walk(v, key + ".")
            elif isinstance(v, tuple) and v and all(dataclasses.is_dataclass(x) for x in v):
                for i, x in enumerate(v):
                    walk(x, f"{key}.{i}.")

    walk(sc, "")
    return out
