"""Shared pieces of the validation scripts: the check table and the command line."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tropism.analytical import fitted_order as fitted_order  # the one rate fit


@dataclass
class Check:
    name: str
    error: float
    tolerance: float
    note: str = ""

    @property
    def ok(self) -> bool:
        if math.isinf(self.tolerance):  # a finding: reported, never failed
            return True
        return bool(np.isfinite(self.error)) and self.error <= self.tolerance


def parser(doc: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    p.add_argument("--quick", action="store_true", help="coarser, faster version")
    p.add_argument("--outdir", type=Path, default=None, help="folder for tables and figures")
    return p


def report(title: str, checks: list[Check], outdir: Path | None = None) -> int:
    """Print the table; write it to ``outdir/<title>.md``; 0 if every check passed."""
    w = max(len(c.name) for c in checks)
    lines = [f"{'check':<{w}}  {'error':>10}  {'tolerance':>10}  status  note",
             "-" * (w + 40)]
    for c in checks:
        status = "ok" if c.ok else "FAIL"
        lines.append(f"{c.name:<{w}}  {c.error:10.3e}  {c.tolerance:10.3e}  {status:<6}  {c.note}")
    text = f"{title}\n\n" + "\n".join(lines)
    print(text)
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
        safe = "".join(ch if ch.isalnum() else "_" for ch in title.lower()).strip("_")
        (outdir / f"{safe}.txt").write_text(text + "\n")
    failed = [c.name for c in checks if not c.ok]
    if failed:
        print(f"\n{len(failed)} check(s) exceed their tolerance: {', '.join(failed)}")
        return 1
    print(f"\nall {len(checks)} checks within tolerance")
    return 0


def angle_between(a, b) -> float:
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))


def write_sections(name: str, sections: list[tuple[str, list[str]]], outdir: Path | None) -> None:
    """Print Markdown sections ``(heading, lines)`` and write them to ``outdir/<name>.md``."""
    text = []
    for heading, lines in sections:
        text += [f"## {heading}", "", *lines, ""]
    print("\n".join(text))
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / f"{name}.md").write_text("\n".join(text))
