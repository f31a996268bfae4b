"""The house: imports flow one way (tissue, rod -> coupling -> tropism) with no cycle,
deferred imports included; and a closed-form run does not load the FEM or plotting stack."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("tissue", "rod", "coupling", "tropism")
# what each package may import from the project
ALLOWED = {
    "tissue": set(),
    "rod": set(),
    "coupling": {"tissue", "rod"},
    "tropism": {"tissue", "rod", "coupling"},
}


def _imports() -> dict[str, set[str]]:
    """Module -> project modules it imports (every ``import`` statement, at any depth)."""
    mods = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            name = ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
            mods[name] = f
    graph = {m: set() for m in mods}
    for m, f in mods.items():
        pkg = m if f.name == "__init__.py" else m.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(parts + ([base] if base else []))
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            else:
                continue
            for t in targets:
                if t in mods and t != m:
                    graph[m].add(t)
    return graph


def test_imports_flow_one_way():
    bad = []
    for m, targets in _imports().items():
        top = m.split(".")[0]
        for t in targets:
            other = t.split(".")[0]
            if other != top and other not in ALLOWED[top]:
                bad.append(f"{m} imports {t}")
    assert not bad, bad


def test_no_import_cycle():
    """Tarjan's strongly connected components of the module graph; a package's
    ``__init__`` importing its own modules is its re-export, not a cycle."""
    graph = {m: {t for t in ts if not (m in PACKAGES and t.startswith(m + "."))}
             for m, ts in _imports().items()}
    index, low, stack, on, comps = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not comps, comps


def test_a_closed_form_run_loads_no_fem_plot_or_dask_stack():
    """``tropism run`` of a closed-form scenario must start fast: scikit-fem, meshio,
    matplotlib, pyvista and dask are imported only when a run or command needs them."""
    code = ("import sys, tropism; tropism.run('fig4-s2-C1', {'time.end': 0.02}); "
            "print(sorted(m for m in ('skfem', 'meshio', 'matplotlib', 'pyvista', 'dask') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


def test_a_section_solve_loads_neither_the_rod_nor_the_time_loop():
    """``tropism section`` solves one cross-section (tissue only): the packages' names load
    on first use (each ``__init__.pyi``), so the command does not import the rod, the
    time loop, numba or the scenario machinery (``coupling``'s limits use one helper of
    ``rod._lie``, plain numpy)."""
    code = ("import sys; from tropism.cli import main\n"
            "try:\n"
            "    main(['section', '--radius', '1', '--h', '0.25', '--order', '2', '--k', '1',"
            " '--f', '0', '-1', '--D', '0.1', '--Q', '1', '--r0', '0.5', '--c-in', '1',"
            " '--c-out', '0.5', '--json'])\n"
            "except SystemExit:\n"
            "    pass\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'numba' or m in"
            " ('rod._equilibrium', 'rod._frames', 'coupling._loop', 'coupling._specs',"
            " 'tropism._api', 'tropism._scenario_io')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()
    assert '"M0"' in out[0] and out[-1] == "[]", out


def test_the_command_defers_the_numpy_modules_scipys_namespace_copy_would_import():
    """``import scipy.sparse`` copies numpy's namespace (its vendored array-api-compat),
    which would run ``numpy.f2py`` and ``numpy.testing``: the command registers them to
    load on first use (``tropism._startup``), so a section solve does not run them, and
    whoever uses one afterwards gets the real module. A Python program that imports
    ``tropism`` keeps numpy as it is: there, scipy's copy runs them as usual."""
    ran = "print(sorted(m for m in ('numpy.f2py.crackfortran', 'numpy.testing._private.utils')" \
          " if m in sys.modules))\n"
    code = ("import sys; from tropism.cli import main\n"
            "main(['section', '--radius', '1', '--h', '0.25', '--k', '1', '--f', '0', '-1',"
            " '--D', '0.1', '--Q', '1', '--r0', '0.5', '--c-in', '1', '--c-out', '0.5',"
            " '--json'])\n" + ran +
            "import numpy, numpy.testing as nt\n"
            "from numpy.f2py import crackfortran\n"
            "nt.assert_equal(numpy.testing.assert_allclose(1.0, 1.0), None)\n"
            "assert numpy.testing is sys.modules['numpy.testing'] is nt\n"
            "assert numpy.f2py.crackfortran is crackfortran\n" + ran)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()
    ran_all = "['numpy.f2py.crackfortran', 'numpy.testing._private.utils']"
    assert '"M0"' in out[0] and out[1:] == ["[]", ran_all], out
    code = "import sys, tropism, scipy.sparse\n" + ran
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ran_all, out


def test_every_exported_name_resolves():
    """The stubs (``__init__.pyi``) name every export; each must load from its module."""
    import importlib

    for pkg in ("tissue", "rod", "coupling", "tropism"):
        mod = importlib.import_module(pkg)
        for name in mod.__all__:
            assert getattr(mod, name) is not None, (pkg, name)
