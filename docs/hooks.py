"""MkDocs hooks: the pages that must not drift from the code are generated at build time.

- ``<!-- gen:scenario-keys -->``: every scenario key, from the spec dataclasses of
  ``coupling`` (type, default, check and doc of each field's metadata);
- ``<!-- gen:cli -->``: the help of every ``tropism`` command, from its parser;
- ``<!-- gen:sweep-example -->``: the commented template of ``tropism sweep --example``;
- ``<!-- gen:validation -->``: ``validation/README.md`` with its figures copied in.

Each field's meaning, SI reference and computed default live in its spec
(``spec_field(doc=..., si=..., computed=...)`` in ``coupling/_specs.py`` and
``coupling/_stimulus_specs.py``); a field without a doc is logged as a warning, which
fails ``mkdocs build --strict`` (``tests/test_docs.py``).
"""

from __future__ import annotations

import dataclasses
import logging
import re
import typing
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
log = logging.getLogger("mkdocs.hooks.tropism")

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
    if "_fraction" in names:
        return "in (0, 1)"
    if "_diffusivity" in names:
        return "0, or > 0"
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
    computed = f.metadata.get("computed")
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
    text = f.metadata.get("doc", "")
    if not text:
        log.warning("docs: scenario key %s has no doc (spec_field(doc=...))", key)
    return text


def _si(cls, f, doc: str) -> str:
    if f.metadata.get("si"):
        return f.metadata["si"]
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
        default = _default_text(cls, f)
        if prefix == "stimulus.N" and key == "type":  # (the spec's default is its kind: a
            default = "**required**"                  # file's type chooses the spec)
            cell = f"{cell}: this table's kind"
        rows.append(f"| `{key}` | {_type_text(tp, f.metadata)} | {default} | "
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
