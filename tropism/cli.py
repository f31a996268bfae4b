"""The ``tropism`` command (see the contract): run, presets, show, plot, render,
sweep.

User errors print one line ``tropism: error: ...`` and exit with status 2; a run that
cannot be completed exits with status 1 after keeping what it wrote; an unexpected
exception (a bug) prints one line ``tropism: internal error: ...`` and exits with status
3. Never a traceback, unless ``tropism --debug ...`` asks for it.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
import warnings
from pathlib import Path

from coupling import ResolutionWarning, ScenarioError, SimulationError, TropismError, one_line

from ._cmd_section import register as register_section

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, as for every user error
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_run(args) -> int:
    from ._api import simulate
    from ._scenario_io import load_scenario

    sc = load_scenario(args.scenario, args.set)
    out = Path(args.output) if args.output else Path("runs") / sc.name
    progress = False if args.quiet else args.progress
    res = simulate(sc, out, progress=progress, overwrite=args.overwrite)
    if not args.quiet:
        tip = res.tip[-1]
        print(f"{sc.name}: t = {res.t[-1]:.6g}, tip = ({tip[0]:.6g}, {tip[1]:.6g}, "
              f"{tip[2]:.6g}), {len(res.t)} output times -> {out}")
    return 0


def _cmd_presets(args) -> int:
    from ._scenario_io import preset_description, preset_names

    names = preset_names()
    width = max(map(len, names))
    for name in names:
        print(f"{name:<{width}}  {preset_description(name)}")
    return 0


def _cmd_show(args) -> int:
    from ._scenario_io import load_scenario, preset_text, scenario_to_toml

    if args.resolved:
        sys.stdout.write(scenario_to_toml(load_scenario(args.preset)))
    else:
        sys.stdout.write(preset_text(args.preset))
    return 0


def _cmd_plot(args) -> int:
    from ._run_folder import load_run
    from .plot import plot_run

    res = load_run(args.run)
    out = Path(args.output) if args.output else Path(args.run) / "plots"
    files = plot_run(res, out, times=args.times, formats=tuple(args.format))
    print(f"{len(files)} files -> {out}")
    return 0


def _cmd_render(args) -> int:
    from ._run_folder import load_run
    from .render import render_movie, render_still

    res = load_run(args.run)
    out = Path(args.output) if args.output else Path(args.run) / "render"
    out.mkdir(parents=True, exist_ok=True)
    size = tuple(args.size)
    still = render_still(res, out / "still.png", scalars=args.color, size=size)
    print(f"still -> {still}")
    if not args.no_movie:
        movie = render_movie(res, out / f"movie.{args.movie_format}", scalars=args.color,
                             size=size, fps=args.fps)
        print(f"movie -> {movie}")
    return 0


def _cmd_sweep(args) -> int:
    from .sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep, args.output)
    table = run_sweep(sweep, scheduler=args.scheduler, workers=args.workers,
                      progress=not args.quiet)
    print(f"table -> {table}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tropism", description="Plant tropism: a growing Kirchhoff rod driven "
                                            "by auxin transport.")
    from . import __version__

    p.add_argument("--version", action="version", version=f"tropism {__version__}")
    p.add_argument("--debug", action="store_true",
                   help="print the traceback of an error (for bug reports)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run a scenario file or a preset")
    r.add_argument("scenario", help="a .toml scenario file or a preset name")
    r.add_argument("-o", "--output", help="output folder (default runs/NAME)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key, e.g. --set stimulus.0.C=2.5 (repeatable)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the previous run in the output folder")
    r.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="a progress bar (steps, rate, time left); default: on a terminal, "
                        "for runs longer than 2 s")
    r.set_defaults(func=_cmd_run)

    ps = sub.add_parser("presets", help="list the presets (one per SI figure panel / movie)")
    ps.set_defaults(func=_cmd_presets)

    sh = sub.add_parser("show", help="print a preset's TOML")
    sh.add_argument("preset")
    sh.add_argument("--resolved", action="store_true",
                    help="with every default filled in")
    sh.set_defaults(func=_cmd_show)
    pl = sub.add_parser("plot", help="figures of a finished run (PNG and PDF)")
    pl.add_argument("run", help="a run folder (written by tropism run)")
    pl.add_argument("-o", "--output", help="folder for the figures (default RUN/plots)")
    pl.add_argument("--times", type=float, nargs="+", help="output times of the shapes")
    pl.add_argument("--format", nargs="+", default=["png", "pdf"], choices=["png", "pdf", "svg"])
    pl.set_defaults(func=_cmd_plot)

    rd = sub.add_parser("render", help="3D still and movie of a run (pyvista, off screen)")
    rd.add_argument("run", help="a run folder (written by tropism run)")
    rd.add_argument("-o", "--output", help="folder (default RUN/render)")
    rd.add_argument("--color", default="kappa", help="point array on the tube (kappa, tau, "
                                                     "gamma, S) or, in fem mode, on the 3D "
                                                     "stem (auxin, g)")
    rd.add_argument("--size", type=int, nargs=2, default=[800, 600], metavar=("W", "H"))
    rd.add_argument("--fps", type=int, default=15)
    rd.add_argument("--movie-format", default="gif", choices=["gif", "mp4"])
    rd.add_argument("--no-movie", action="store_true", help="the still only")
    rd.set_defaults(func=_cmd_render)

    sw = sub.add_parser("sweep", help="run a scenario over a grid of overrides on Dask")
    sw.add_argument("sweep", help="a sweep file (TOML: scenario, [set], [grid] or [[points]])")
    sw.add_argument("-o", "--output", help="sweep folder (default: the file's 'output')")
    sw.add_argument("--scheduler", help="address of an existing Dask scheduler")
    sw.add_argument("--workers", type=int, default=2, help="local workers (default 2)")
    sw.add_argument("-q", "--quiet", action="store_true")
    sw.set_defaults(func=_cmd_sweep)
    register_section(sub)
    return p


# exit statuses (README, "Errors and exit status")
EXIT_STOPPED = 1  # a run that stopped (solver, non-finite state, strict resolution)
EXIT_BAD_INPUT = 2  # bad input: a key, a file, an option (one line naming it)
EXIT_INTERNAL = 3  # an unexpected exception: a bug
EXIT_PIPE = 141  # the output pipe was closed (128 + SIGPIPE, as a shell reports it)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)

# longest text of an internal error's message on its one line
_MESSAGE_MAX = 300


def _say(kind: str, message) -> None:
    text = one_line(str(message))
    if len(text) > _MESSAGE_MAX:
        text = text[: _MESSAGE_MAX - 3] + "..."
    print(f"tropism: {kind}{text}", file=sys.stderr)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Python warnings (the run's resolution warnings, a library's) as one line each."""
    kind = "" if issubclass(category, ResolutionWarning) else f"{category.__name__}: "
    _say("warning: ", f"{kind}{message}")


def main(argv: list[str] | None = None) -> int:
    """The ``tropism`` command: returns the exit status (0 success, 1 a run that
    stopped, 2 bad input, 3 an internal error, 130 interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    with warnings.catch_warnings():
        if not debug:
            warnings.showwarning = _one_line_warning
        try:
            return args.func(args)
        except BaseException as err:  # every exit path prints at most one line
            if debug and not isinstance(err, SystemExit):
                traceback.print_exc()
            return _report(err)


def _report(err: BaseException) -> int:
    """One line on stderr for an exception that ended a command; its exit status."""
    if isinstance(err, ScenarioError):
        _say("error: ", err)
        return EXIT_BAD_INPUT
    if isinstance(err, SimulationError):
        _say("run stopped: ", err)
        return EXIT_STOPPED
    if isinstance(err, TropismError):
        _say("error: ", err)
        return EXIT_BAD_INPUT
    if isinstance(err, KeyboardInterrupt):
        _say("", "interrupted (finished output times are kept)")
        return EXIT_INTERRUPTED
    if isinstance(err, BrokenPipeError):
        # stdout's reader went away (tropism presets | head): nothing more to say to it
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # pragma: no cover - stdout already gone
            pass
        return EXIT_PIPE
    if isinstance(err, OSError):
        where = f": {err.filename}" if err.filename else ""
        _say("error: ", f"{err.strerror or err}{where}")
        return EXIT_BAD_INPUT
    if isinstance(err, MemoryError):
        _say("run stopped: ", "out of memory (reduce rod.nodes or the output times)")
        return EXIT_STOPPED
    if isinstance(err, SystemExit):
        raise err
    _say("internal error: ", f"{type(err).__name__}: {err} (rerun with --debug for the "
                             "traceback)")
    return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
