"""``tropism export``: a run as one file for other tools (netCDF, CSV, Parquet).

netCDF holds the whole :meth:`~coupling.Result.to_xarray` dataset (every node at every
output time, the scenario's TOML as an attribute); CSV and Parquet the tidy table of
:meth:`~coupling.Result.to_dataframe` (one row per output time: tip, tangent, metrics).
"""

from __future__ import annotations

from pathlib import Path

from coupling import Result, ScenarioError

__all__ = ["FORMATS", "export_result"]

FORMATS = {"netcdf": ".nc", "csv": ".csv", "parquet": ".parquet"}


def _need(module: str, extra: str = "export"):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ScenarioError("--format", f"needs {module}: pip install 'tropism[{extra}]'") \
            from err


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
        raise ScenarioError("--format", f"must be one of {', '.join(FORMATS)}; got {fmt!r}")
    if path is None:
        folder = Path(res.outdir) if res.outdir is not None else Path(".")
        path = folder / f"{res.scenario.name}{FORMATS[fmt]}"
    path = Path(path)
    if path.is_dir():
        raise ScenarioError("--output", f"{path} is a directory; name the file to write")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ScenarioError("--output", f"cannot create {path.parent} "
                                        f"({err.strerror or err})") from None
    if fmt == "netcdf":
        _need("xarray")
        _need("netCDF4")
        res.to_xarray().to_netcdf(path, engine="netcdf4")
        return path
    _need("pandas")
    df = res.to_dataframe()
    if fmt == "csv":
        df.to_csv(path, index=False, float_format="%.12g")
    else:
        _need("pyarrow")
        df.to_parquet(path, index=False)
    return path
