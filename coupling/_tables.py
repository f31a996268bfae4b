"""The model's specs as plain tables: every key with its value, defaults included.

A spec dataclass (:mod:`coupling._specs`) describes itself as a nested ``dict`` of plain
values (numbers, strings, booleans, lists, tables) under its TOML keys, and a whole
:class:`~coupling.Scenario` as the text of its resolved TOML file. This is what a
:class:`~coupling.Result` carries as its scenario's description (``to_xarray`` attributes)
and what the application writes to ``scenario.toml``; reading files and validating tables
are the application's (``tropism``).
"""

from __future__ import annotations

import dataclasses

import tomli_w

from ._resolve import resolve
from ._specs import Scenario

__all__ = ["field_key", "to_table", "scenario_table", "scenario_toml"]


def field_key(f: dataclasses.Field) -> str:
    """The TOML key of a spec field (its ``key`` metadata, else its name)."""
    return f.metadata.get("key") or f.name


def to_table(obj) -> dict:
    """The table of a spec dataclass, defaults included, ``None`` values left out.

    Parameters
    ----------
    obj
        A spec dataclass instance (``Rod``, ``Time``, ..., or a whole ``Scenario``).

    Returns
    -------
    dict
        Its fields under their TOML keys; nested specs become tables, tuples lists.
    """
    out = {}
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        if value is None:
            continue
        out[field_key(f)] = _plain(value)
    return out


def _plain(value):
    if dataclasses.is_dataclass(value):
        return to_table(value)
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def scenario_table(sc: Scenario) -> dict:
    """The resolved table of a scenario: every key with its value, defaults included
    (:func:`coupling.resolve`); each stimulus table starts with its ``type``."""
    if not isinstance(sc, Scenario):  # (a table or a file name: an AttributeError deep in)
        raise TypeError(f"a Scenario is needed (tropism.load_scenario gives one), "
                        f"got {type(sc).__name__}")
    sc = resolve(sc)
    table = to_table(sc)
    # the discriminating "type" first, for the reader
    table["stimulus"] = [{"type": st.type, **to_table(st)} for st in sc.stimulus]
    table["obstacle"] = [to_table(ob) for ob in sc.obstacle]
    if not table["obstacle"]:
        del table["obstacle"]
    if not table["stimulus"]:
        del table["stimulus"]
    return table


def scenario_toml(sc: Scenario) -> str:
    """TOML text of the resolved scenario (loading it gives an equal scenario)."""
    return tomli_w.dumps(scenario_table(sc))
