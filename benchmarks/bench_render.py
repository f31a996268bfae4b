"""Wall time and peak memory of ``tropism render`` (a still and a GIF) on finished runs.

    python benchmarks/bench_render.py [--presets fig5-Q1-C2.5 pole-dance] [--runs DIR]
                                      [--repeat 1] [--source TREE] [-- RENDER OPTIONS]

Each preset is run once into ``DIR/<preset>`` (closed-form mode, not timed; an existing
run folder is reused), then ``tropism render RUN`` is timed as a child process: wall time
from start to exit, and the peak resident set size of that child
(``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``, read after each child, so with one
child at a time it is the child's own peak), and its CPU time (user + system: on a
shared machine the wall time depends on the load, the CPU time much less). What is
measured is what a user waits for: interpreter start, imports (pyvista, VTK), reading
the run folder, the still and the movie. Options after ``--`` are passed to ``tropism
render`` (e.g. ``-- --no-movie``). ``--source TREE`` renders with the ``tropism`` of
another source tree: a before/after comparison on the same runs, e.g. of an older commit
unpacked with ``git archive COMMIT | tar -x -C TREE``.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

_FROM_TREE = ("import sys; sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in "
              "type(f).__module__ and 'editable' not in getattr(f, '__name__', '')]; "
              "sys.path.insert(0, {tree!r}); from tropism.cli import main; sys.exit(main())")


def _tropism(tree: str | None = None) -> list[str]:
    """The ``tropism`` command, or that of the source ``tree`` (an editable install's
    import hook set aside, so that the tree's packages are the ones imported)."""
    if tree:
        return [sys.executable, "-c", _FROM_TREE.format(tree=str(Path(tree).resolve()))]
    return [sys.executable, "-m", "tropism.cli"]


def _timed(cmd: list[str]) -> tuple[float, float, float, int]:
    """Run ``cmd`` as this process's only child: ``(wall seconds, CPU seconds, its peak
    RSS in MB, exit status)`` (``ru_maxrss`` of ``RUSAGE_CHILDREN`` is the largest
    child's, in KiB on Linux)."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode:
        sys.stderr.write(proc.stderr)
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0, proc.returncode


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        k = argv.index("--")
        argv, extra = argv[:k], argv[k + 1:]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--presets", nargs="+", default=["fig5-Q1-C2.5", "pole-dance"])
    p.add_argument("--runs", default="runs/bench-render", help="where the runs are kept")
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--source", help="a source tree whose tropism renders (PYTHONPATH)")
    args = p.parse_args(argv)
    load = os.getloadavg()[0]
    print(f"# load average {load:.1f} on {os.cpu_count()} cores"
          + (f"; tropism from {args.source}" if args.source else ""))
    print(f"{'preset':<20} {'frames':>6} {'wall [s]':>9} {'CPU [s]':>8} {'peak RSS [MB]':>14}")
    worst = 0
    for name in args.presets:
        run = Path(args.runs) / name
        if not (run / "rod.pvd").is_file():
            subprocess.run([*_tropism(), "run", name, "-o", str(run), "-q"], check=True)
        frames = sum(1 for _ in (run / "rod").glob("rod_*.vtp"))
        for _ in range(args.repeat):
            # each measurement in a fresh process tree, so the children's peak is its own
            cmd = [sys.executable, __file__, "--child", args.source or "", str(run), *extra]
            out = subprocess.run(cmd, capture_output=True, text=True)
            if out.returncode:
                sys.stderr.write(out.stderr)
                worst = 1
                continue
            wall, cpu, peak = map(float, out.stdout.split())
            print(f"{name:<20} {frames:>6} {wall:9.2f} {cpu:8.2f} {peak:14.0f}", flush=True)
    return worst


def _child(argv: list[str]) -> int:
    tree, run, extra = argv[0] or None, argv[1], argv[2:]
    wall, cpu, peak, rc = _timed([*_tropism(tree), "render", run, "-o",
                                  str(Path(run) / "bench-render"), *extra])
    print(f"{wall:.3f} {cpu:.3f} {peak:.1f}")
    return rc


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        sys.exit(_child(sys.argv[2:]))
    sys.exit(main())
