"""tropism: plant tropism as a growing Kirchhoff rod driven by auxin transport.

The application and public face of the project (Moulton, Oliveri & Goriely, PNAS 2020):
scenario files and presets, runs in memory or into run folders, and the ``tropism``
command.

>>> import tropism
>>> res = tropism.run("fig5-Q1-C2.5")              # doctest: +SKIP
>>> res.tip[-1]                                    # doctest: +SKIP

Every name is loaded from its module on first use (the stub ``__init__.pyi`` lists them),
so that ``import tropism`` and every command start fast; ``tropism.fit`` and
``tropism.FitResult``, for instance, bring scipy's statistics, which take a second to
import. Plots (:mod:`tropism.plot`), renders (:mod:`tropism.render`) and sweeps
(:mod:`tropism.sweep`) are modules of their own, imported by name (they need matplotlib,
pyvista, dask).

>>> fr = tropism.fit("my-fit.toml", "runs/my-fit")  # doctest: +SKIP
>>> fr.stats.params["stimulus.0.C"].ci95             # doctest: +SKIP
"""

import lazy_loader as _lazy

from coupling._siblings import pin_siblings as _pin_siblings

_pin_siblings()  # (before `import rod` in a run folder, which holds rod/ and tissue/)
_attached, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)


def __getattr__(name: str):
    if name == "__version__":  # importlib.metadata costs ~50 ms of every command's start
        from importlib.metadata import PackageNotFoundError, version

        try:
            v = version("tropism")
        except PackageNotFoundError:  # pragma: no cover - running from a source tree
            v = "0+unknown"
        globals()["__version__"] = v
        return v
    return _attached(name)
