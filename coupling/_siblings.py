"""The top-level names ``tissue`` and ``rod`` pinned to the project's own packages.

A run folder holds ``rod/`` and ``tissue/``: its VTK frames. Under an editable install
(``pip install -e .``: setuptools' finder comes last in ``sys.meta_path``), a working
folder on ``sys.path`` (``python -c``, Jupyter, Dask's workers) made such a folder a
namespace package that hid the real one: ``tropism.load_run(".")`` inside a run folder
raised ``ImportError: cannot import name 'Corner' from 'rod' (unknown location)``, and a
sweep started there hung while its workers failed to read their tasks. A finder ahead of
the others resolves these names to the folders beside this package (the same folders a
regular install resolves them to), and forgets a namespace already made of one.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

__all__ = ["pin_siblings"]


class _Siblings:
    """A meta path finder (``find_spec`` is its protocol; the ``importlib.abc`` base class
    would import ``typing``, ~6 ms of ``import tropism``): ``names``, top level only, as
    the packages in ``root``."""

    def __init__(self, root: Path, names: tuple[str, ...]):
        self.root, self.names = root, names

    def find_spec(self, fullname, path=None, target=None):
        if path is not None or fullname not in self.names:
            return None
        init = self.root / fullname / "__init__.py"
        return importlib.util.spec_from_file_location(
            fullname, init, submodule_search_locations=[str(init.parent)])


def pin_siblings(names: tuple[str, ...] = ("tissue", "rod")) -> None:
    """Resolve ``names`` to the project's packages from now on (once per process)."""
    root = Path(__file__).resolve().parent.parent
    names = tuple(n for n in names if (root / n / "__init__.py").is_file())
    if not any(isinstance(f, _Siblings) for f in sys.meta_path):
        sys.meta_path.insert(0, _Siblings(root, names))
    for name in names:  # a namespace made of a folder of frames before: not ours
        module = sys.modules.get(name)
        if module is not None and getattr(module, "__file__", None) is None:
            del sys.modules[name]
