"""The data file of a fit: a CSV with a header, read, checked and split by series."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coupling import MAX_MAGNITUDE, MIN_POSITIVE

from .._options import file_problem
from ._params import FitError

__all__ = ["Data", "read_data"]


@dataclass(frozen=True)
class Data:
    """The data of one series, sorted by time (replicates keep their file order).

    ``values`` ``(rows, k)`` with ``k = 1`` (tip angle) or 3 (``x, y, z``); ``sigma``
    ``(rows,)`` or ``None``; ``line`` the file's line number of each row (for messages).
    """

    label: str
    t: np.ndarray
    values: np.ndarray
    sigma: np.ndarray | None
    line: np.ndarray



def read_data(path: Path, obs) -> dict[str, Data]:
    """The CSV data by series: columns ``t``, the observable's (``obs.columns``: ``value``
    or ``x, y, z``), optional ``sigma`` and ``series``; other columns are ignored.

    Every number is checked as a scenario's are (:mod:`coupling._limits`): finite,
    ``|x| <= MAX_MAGNITUDE`` (1e12), and a ``sigma`` ``>= MIN_POSITIVE`` (1e-12), so that
    a weighted residual stays below 1e24 and its square, summed, far inside the float
    range."""
    problem = file_problem(path, "a data file")
    if problem is not None:
        raise FitError("data", f"{str(path)!r} {problem}")
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise FitError(str(path), f"not UTF-8 text ({err.reason} at byte {err.start})") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or not rows[0]:
        raise FitError(str(path), "empty: a header line (t, ...) and data rows are needed")
    header = [h.strip() for h in rows[0]]
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise FitError(f"{path}: column {dup[0]}", "appears twice in the header")
    need = ("t", *obs.columns)
    for c in need:
        if c not in header:
            raise FitError(f"{path}: column {c}", f"missing (kind = '{obs.kind}' needs "
                                                  f"{', '.join(need)}; the header has "
                                                  f"{', '.join(header)})")
    cols = {c: header.index(c) for c in (*need, "sigma", "series") if c in header}
    body = [(i + 1, r) for i, r in enumerate(rows) if i > 0 and any(x.strip() for x in r)]
    if not body:
        raise FitError(str(path), "has a header but no data rows")
    num = {c: np.empty(len(body)) for c in (*need, "sigma") if c in cols}
    labels = []
    for j, (line, r) in enumerate(body):
        if len(r) != len(header):
            raise FitError(f"{path}: line {line}", f"{len(r)} fields, the header has "
                                                   f"{len(header)}")
        for c, arr in num.items():
            s = r[cols[c]].strip()
            try:
                if "_" in s:  # (Python's float reads "5_4" as 54; a CSV number has none)
                    raise ValueError(s)
                v = float(s)
            except ValueError:
                raise FitError(f"{path}: line {line}, column {c}",
                               f"{s!r} is not a number") from None
            if not math.isfinite(v):
                raise FitError(f"{path}: line {line}, column {c}",
                               f"{s!r} is not a finite number")
            if abs(v) > MAX_MAGNITUDE:
                raise FitError(f"{path}: line {line}, column {c}",
                               f"{s!r} is beyond {MAX_MAGNITUDE:g} in magnitude, the most "
                               "any number of a scenario may have (beyond, the squares and "
                               "products of the fit's residuals overflow)")
            if c == "sigma" and 0 < v < MIN_POSITIVE:
                raise FitError(f"{path}: line {line}, column sigma",
                               f"{s!r} is below {MIN_POSITIVE:g}, the least a positive "
                               "number of a scenario may be (the residuals are divided "
                               "by sigma: smaller overflows them)")
            arr[j] = v
        labels.append(r[cols["series"]].strip() if "series" in cols else "")
    lines = np.array([line for line, _ in body])
    if np.any(num["t"] < 0):
        j = int(np.argmax(num["t"] < 0))
        raise FitError(f"{path}: line {lines[j]}, column t", "times must be >= 0 (the "
                                                             "scenario starts at t = 0)")
    if "sigma" in num and np.any(num["sigma"] <= 0):
        j = int(np.argmax(num["sigma"] <= 0))
        raise FitError(f"{path}: line {lines[j]}, column sigma", "must be > 0")
    labels = np.array(labels, dtype=object)
    out = {}
    for label in dict.fromkeys(labels):
        sel = np.nonzero(labels == label)[0]
        sel = sel[np.argsort(num["t"][sel], kind="stable")]
        if num["t"][sel].max() <= 0:
            raise FitError(f"series {label!r}" if label else str(path),
                           "every time is 0: data after t = 0 are needed")
        out[label] = Data(label=label, t=num["t"][sel],
                          values=np.column_stack([num[c][sel] for c in obs.columns]),
                          sigma=num["sigma"][sel] if "sigma" in num else None,
                          line=lines[sel])
    return out
