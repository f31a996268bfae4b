"""``tropism export``: a run as one file for other tools (netCDF, CSV, Parquet).

netCDF holds the whole :meth:`~coupling.Result.to_xarray` dataset (every node at every
output time, the scenario's TOML as an attribute); CSV and Parquet the tidy table of
:meth:`~coupling.Result.to_dataframe` (one row per output time: tip, tangent, metrics).
"""

from __future__ import annotations

from pathlib import Path

from coupling import Result, ScenarioError

from ._options import check_not_empty, output_target, takes_result
from ._run_folder import EXPORT_SUFFIXES, is_run_file
from ._scenario_io import plain_name
from ._vtk import atomic_path

__all__ = ["FORMATS", "export_result"]

FORMATS = {"netcdf": ".nc", "csv": ".csv", "parquet": ".parquet"}
assert tuple(FORMATS.values()) == EXPORT_SUFFIXES  # (which run --overwrite removes)


def _need(module: str, extra: str = "export"):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ScenarioError("fmt", f"needs {module}: pip install 'tropism[{extra}]'") \
            from err


@takes_result
def export_result(res: Result, fmt: str, path: str | Path | None = None) -> Path:
    """Write ``res`` as one file.

    Parameters
    ----------
    res
        The run (:func:`tropism.load_run` or a finished :func:`tropism.simulate`).
    fmt
        ``"netcdf"`` (the dataset of :meth:`Result.to_xarray`), ``"csv"`` or ``"parquet"``
        (the table of :meth:`Result.to_dataframe`).
    path
        Output file; default ``<run folder>/<scenario name>.<nc|csv|parquet>`` (the
        current folder for a result not read from a folder).

    Returns
    -------
    Path
        The file written.
    """
    if fmt not in FORMATS:
        raise ScenarioError("fmt", f"must be one of {', '.join(FORMATS)}; got {fmt!r}")
    if path is None:
        folder = Path(res.outdir) if res.outdir is not None else Path(".")
        path = folder / f"{plain_name(res.scenario.name)}{FORMATS[fmt]}"
    check_not_empty(path, "path", "name the file (or leave it out for the run folder's "
                                  "NAME" + FORMATS[fmt] + ")")
    other = {v: k for k, v in FORMATS.items()}.get(Path(str(path)).suffix.lower())
    if other is not None and other != fmt:  # (csv into t.nc was written without a word)
        raise ScenarioError("path", f"{str(path)!r} ends in {Path(str(path)).suffix}, the "
                                    f"{other} format's: name it *{FORMATS[fmt]} for {fmt}, "
                                    f"or export as {other}")
    path = output_target("path", path, "an output")
    if res.outdir is not None and is_run_file(Path(res.outdir), path):
        raise ScenarioError("path", f"{path} is one of the run's own files; name "
                                        "another file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ScenarioError("path", f"cannot create {path.parent} "
                                        f"({err.strerror or err})") from None
    for module in {"netcdf": ("xarray", "netCDF4"), "csv": ("pandas",)}.get(
            fmt, ("pandas", "pyarrow")):
        _need(module)
    # a full disk or a failing library leaves no partial file (netCDF's "HDF error" did)
    try:
        with atomic_path(path, FORMATS[fmt]) as tmp:
            if fmt == "netcdf":
                res.to_xarray().to_netcdf(tmp, engine="netcdf4")
            elif fmt == "csv":
                res.to_dataframe().to_csv(tmp, index=False)  # (floats as repr: exact)
            else:
                res.to_dataframe().to_parquet(tmp, index=False)
    except (OSError, RuntimeError) as err:  # (netCDF4 reports a full disk as RuntimeError)
        why = err.strerror if isinstance(err, OSError) and err.strerror else err
        raise ScenarioError("path", f"could not write {path} ({why})") from None
    return path
