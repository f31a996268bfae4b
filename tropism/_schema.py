"""A small typed-schema engine: TOML tables -> frozen dataclasses, with errors naming the key.

Each field of a spec dataclass declares its type in the annotation and, in its metadata,
an optional check (``positive``, ``at_least(3)``, ``one_of(...)``; see
:mod:`coupling._fields`). ``build`` walks a table, refuses unknown keys (suggesting the
nearest known one), missing required keys, wrong types, NaN and infinities, and returns
the dataclass; ``to_table`` (the model's own, :mod:`coupling._tables`, re-exported here)
writes it back with every default filled in.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Mapping
from typing import Any

from coupling import ScenarioError, to_table

__all__ = ["build", "to_table"]


def _key(f: dataclasses.Field) -> str:
    return f.metadata.get("key") or f.name


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _number(value, where: str, integer: bool = False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if integer else "a number"
        raise ScenarioError(where, f"must be {kind}, got {value!r}")
    if integer:
        if isinstance(value, float):
            if not value.is_integer():
                raise ScenarioError(where, f"must be an integer, got {value!r}")
            value = int(value)
        return int(value)
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(where, f"must be finite, got {value!r}")
    return value


def _convert(tp, value, where: str, meta: Mapping):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if value is None:
            return None
        return _convert(inner[0], value, where, meta)
    if tp is float:
        return _number(value, where)
    if tp is int:
        return _number(value, where, integer=True)
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(where, f"must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(where, f"must be a string, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(where, f"must be a list, got {value!r}")
        n = meta.get("length")
        if n is not None and len(value) != n:
            raise ScenarioError(where, f"must have {n} entries, got {len(value)}")
        item = args[0]
        if item is Any:
            return tuple(value)
        return tuple(_convert(item, v, f"{where}[{i}]", {}) for i, v in enumerate(value))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ScenarioError(where, f"must be a table, got {value!r}")
        return build(tp, value, where)
    raise TypeError(f"unsupported spec type {tp!r}")  # a programming error, not user input


def build(cls, table: Mapping, prefix: str = ""):
    """Validate ``table`` against the spec dataclass ``cls`` and construct it.

    Raises
    ------
    ScenarioError
        Naming the dotted key of the first problem found.
    """
    if not isinstance(table, Mapping):
        raise ScenarioError(prefix, f"must be a table, got {table!r}")
    fields = {_key(f): f for f in dataclasses.fields(cls) if f.init}
    for k in table:
        if k not in fields:
            near = difflib.get_close_matches(str(k), list(fields), n=1)
            hint = f" (did you mean '{_join(prefix, near[0])}'?)" if near else ""
            raise ScenarioError(_join(prefix, str(k)), f"unknown key{hint}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for k, f in fields.items():
        where = _join(prefix, k)
        if k not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ScenarioError(where, "missing required key")
            continue
        value = _convert(hints[f.name], table[k], where, f.metadata)
        check = f.metadata.get("check")
        if check is not None and value is not None:
            problem = check(value)
            if problem:
                raise ScenarioError(where, problem)
        kwargs[f.name] = value
    try:
        return cls(**kwargs)
    except ScenarioError as err:
        # cross-field checks in __post_init__ name keys relative to their own table
        if prefix:
            raise ScenarioError(_join(prefix, err.key), err.detail) from None
        raise
