"""The command's start-up: numpy modules no command uses load on first use, not at start.

``import scipy.sparse`` (every command that meshes a section, assembles or solves)
imports scipy's vendored array-api-compat, which copies numpy's whole namespace into its
own (``clone_module("numpy")``: ``from numpy import *`` and a ``getattr`` of every name
in ``dir(numpy)``). numpy loads its submodules on attribute access, so that copy imports
``numpy.f2py`` (with ``charset_normalizer`` when it is installed) and ``numpy.testing``:
about 0.09 s of a command's 0.5 s start on this project's 2-core machine, for the Fortran
wrapper generator and the test helpers, which nothing a command runs calls (numpy, scipy
and scikit-fem call ``numpy.testing`` only from their test helpers). ``numpy.ma``, which
the copy imports too, is not deferred: numpy itself uses it (``np.unique`` asks
``np.ma.is_masked``), also from the threads that write a run's files, and a module
loaded on first use is not safe to load from two threads at once before Python 3.12.

:func:`defer_unused_numpy_modules` registers each of them as a module that executes on
first attribute access (the standard library's :class:`importlib.util.LazyLoader`) and
sets it as numpy's attribute, so the copy takes the module object without running it.
Whoever uses one later gets the real module: the first attribute access runs it, in the
same module object. Only the command line does this (``tropism.cli.main``): a Python
program that imports ``tropism`` keeps numpy as it is.
"""

from __future__ import annotations

import importlib.util
import sys

__all__ = ["DEFERRED", "defer_unused_numpy_modules"]

#: the numpy modules scipy's namespace copy would import and no command runs
DEFERRED = ("numpy.f2py", "numpy.testing")


def defer_unused_numpy_modules() -> None:
    """Make each module of :data:`DEFERRED` load on first use (see the module notes).

    Does nothing once scipy's array-api-compat is imported (the copy is made) and leaves
    alone a module already imported or not found."""
    if "scipy._lib.array_api_compat.numpy" in sys.modules:
        return
    import numpy

    for name in DEFERRED:
        if name in sys.modules:
            continue
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            continue
        spec.loader = importlib.util.LazyLoader(spec.loader)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)  # (registers it; runs on first attribute access)
        setattr(numpy, name.rpartition(".")[2], module)
