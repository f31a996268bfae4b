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

from ._schema import build

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "load_scenario",
    "scenario_from_table",
    "scenario_table",
    "scenario_to_toml",
    "apply_overrides",
    "preset_names",
    "preset_text",
    "preset_description",
    "close_match",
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
        raise ScenarioError("", f"no scenario file or preset named {name!r}{near}")
    return f.read_text()


def preset_description(name: str) -> str:
    """The ``description`` of a preset (one line)."""
    return tomllib.loads(preset_text(name)).get("description", "")


def close_match(name: str, names: list[str]) -> str:
    """A ``" (did you mean 'x'?)"`` hint for a misspelt name, or where to find the names."""
    near = difflib.get_close_matches(name, names, n=1)
    return f" (did you mean {near[0]!r}?)" if near else "; 'tropism presets' lists them"


def _parse_value(text: str):
    """A ``--set`` value as TOML (numbers, lists, booleans, quoted strings), else a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(table: dict, overrides: list[str] | dict | None) -> dict:
    """Return a copy of ``table`` with ``KEY=VALUE`` overrides applied (dotted keys).

    A numeric part indexes a list: ``stimulus.0.C`` a key of the first stimulus,
    ``rod.initial_curvature.1`` the second component of a vector (the list must exist:
    in the file, or in a resolved table). Errors name the key.
    """
    table = copy.deepcopy(table)
    if not overrides:
        return table
    items = overrides.items() if isinstance(overrides, dict) else None
    if items is None:
        items = []
        for ov in overrides:
            if "=" not in ov:
                raise ScenarioError(ov, "an override is KEY=VALUE (e.g. stimulus.0.C=2.5)")
            k, v = ov.split("=", 1)
            items.append((k.strip(), _parse_value(v.strip())))
    for key, value in items:
        parts = key.split(".")
        node = table
        for j, part in enumerate(parts[:-1]):
            where = ".".join(parts[: j + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ScenarioError(where, f"no entry {part!r} (the list has {len(node)})")
                node = node[int(part)]
            else:
                nxt = node.get(part)
                if nxt is None:
                    nxt = node[part] = {}
                if not isinstance(nxt, (dict, list)):
                    raise ScenarioError(where, "is a value, not a table")
                node = nxt
        last = parts[-1]
        if isinstance(node, list):  # a component of a vector: rod.initial_curvature.1=0.2
            if not last.isdigit() or int(last) >= len(node):
                raise ScenarioError(key, f"no entry {last!r} (the list has {len(node)})")
            if isinstance(node[int(last)], dict):
                raise ScenarioError(key, "cannot replace a whole list entry; set its keys")
            node[int(last)] = value
        else:
            node[last] = value
    return table


def _build_list(items, key: str, factory) -> tuple:
    if not isinstance(items, list):
        raise ScenarioError(key, f"must be an array of tables ([[{key}]])")
    return tuple(factory(item, f"{key}.{i}") for i, item in enumerate(items))


def _build_stimulus(item, where: str):
    if not isinstance(item, dict):
        raise ScenarioError(where, "must be a table")
    kind = item.get("type")
    if kind not in STIMULI:
        raise ScenarioError(f"{where}.type", f"must be one of {', '.join(map(repr, STIMULI))}; "
                                             f"got {kind!r}")
    return build(STIMULI[kind], item, where)


def scenario_from_table(table: dict) -> Scenario:
    """Validate a whole scenario table (as read from TOML) and build the resolved
    :class:`~coupling.Scenario`."""
    table = dict(table)
    stimuli = _build_list(table.pop("stimulus", []), "stimulus", _build_stimulus)
    obstacles = _build_list(table.pop("obstacle", []), "obstacle",
                            lambda item, where: build(Obstacle, item, where))
    sc = build(Scenario, table)
    sc = dataclasses.replace(sc, stimulus=stimuli, obstacle=obstacles)
    check_cross(sc)
    return resolve(sc)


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
    else:
        path = Path(source)
        if path.is_file():
            text = path.read_text()
            origin = str(path)
        elif path.suffix == ".toml" or os.sep in str(source):
            raise ScenarioError("", f"no scenario file {str(source)!r}")
        else:
            text = preset_text(str(source))
            origin = f"preset {source}"
        try:
            table = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ScenarioError("", f"{origin}: not valid TOML ({err})") from None
    return scenario_from_table(apply_overrides(table, overrides))


def scenario_table(sc: Scenario) -> dict:
    """The resolved table of a scenario: every key with its value, defaults included
    (:func:`coupling.scenario_table`)."""
    return _scenario_table(sc)


def scenario_to_toml(sc: Scenario) -> str:
    """TOML text of the resolved scenario (loading it gives an equal :class:`Scenario`)."""
    return scenario_toml(sc)
