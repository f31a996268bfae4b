"""Compare every preset's runs between two source trees (a redesign must not change them).

    python tools/compare_trees.py OLD_TREE NEW_TREE [--match fig4] [--set KEY=VALUE ...]
           [--cache DIR]

Each tree is imported in its own subprocess (``PYTHONPATH=TREE``), through ``tropism``
when the tree has it, else through the older ``coupling`` package; every preset (or those
whose name contains ``--match``) is run in memory and its centreline ``r`` at every output
time, its frames and its curvatures are saved. The script prints, per preset, the largest
difference of the tip positions and of the whole centreline between the two trees, and
exits non-zero when any exceeds ``--tol`` (default 1e-12: a move of code reorders no
floating-point operation, so the runs should agree to the last bits).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

_RUNNER = r"""
import json, sys
import numpy as np
try:
    import tropism as api
    api.simulate
except (ImportError, AttributeError):
    import coupling as api
names, sets, out = json.loads(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
for name in names:
    try:
        res = api.simulate(api.load_scenario(name, sets or None), progress=False)
        np.savez(f"{out}/{name}.npz", t=res.t, r=res.r, R=res.R, u=res.u, uhat=res.uhat,
                 gamma=res.gamma)
    except Exception as err:
        open(f"{out}/{name}.err", "w").write(f"{type(err).__name__}: {err}")
"""


def _presets(tree: Path) -> list[str]:
    for pkg in ("tropism", "coupling"):
        d = tree / pkg / "presets"
        if d.is_dir():
            return sorted(p.stem for p in d.glob("*.toml"))
    raise SystemExit(f"no presets in {tree}")


def _run(tree: Path, names: list[str], sets: list[str], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    todo = [n for n in names if not (out / f"{n}.npz").exists() and not (out / f"{n}.err").exists()]
    if not todo:
        return
    env = {**os.environ, "PYTHONPATH": str(tree.resolve())}
    subprocess.run([sys.executable, "-c", _RUNNER, json.dumps(todo), json.dumps(sets),
                    str(out)], env=env, check=True, cwd=out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("old", type=Path)
    p.add_argument("new", type=Path)
    p.add_argument("--match", default="")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--tol", type=float, default=1e-12)
    p.add_argument("--cache", type=Path, default=Path("/tmp/compare-trees"),
                   help="where the runs are kept (the old tree's are reused)")
    args = p.parse_args(argv)
    names = [n for n in _presets(args.old) if args.match in n]
    tag = "-".join(s.replace("=", "_") for s in args.set) or "default"
    dirs = []
    for side, tree in (("old", args.old), ("new", args.new)):
        d = args.cache / tag / side
        if side == "new":  # always rerun the tree under test
            for f in d.glob("*"):
                f.unlink()
        _run(tree, names, args.set, d)
        dirs.append(d)
    worst = 0.0
    print(f"{'preset':<34} {'tip diff':>10} {'r diff':>10} {'R diff':>10}")
    bad = 0
    for n in names:
        fo, fn = (d / f"{n}.npz" for d in dirs)
        eo, en = (d / f"{n}.err" for d in dirs)
        if eo.exists() or en.exists():
            msgs = [e.read_text() if e.exists() else "ran" for e in (eo, en)]
            same = msgs[0] == msgs[1]
            bad += not same
            print(f"{n:<34} {'both fail' if same else 'DIFFERENT'}: old {msgs[0]} | new {msgs[1]}")
            continue
        a, b = np.load(fo), np.load(fn)
        if a["r"].shape != b["r"].shape:
            print(f"{n:<34} shapes differ {a['r'].shape} vs {b['r'].shape}")
            bad += 1
            continue
        tip = float(np.abs(a["r"][:, -1] - b["r"][:, -1]).max())
        r = float(np.abs(a["r"] - b["r"]).max())
        R = float(np.abs(a["R"] - b["R"]).max())
        worst = max(worst, tip, r, R)
        bad += max(tip, r, R) > args.tol
        print(f"{n:<34} {tip:10.2e} {r:10.2e} {R:10.2e}")
    print(f"{len(names)} presets, largest difference {worst:.2e} (tolerance {args.tol:g}); "
          f"{bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
