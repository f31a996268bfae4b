"""The ``tropism`` command: run, validate, presets, show, plot, render, export, sweep,
section, fit. Bare ``tropism`` prints the usage and the commands (exit status 2); every
command's help (``tropism COMMAND -h``) ends with examples.

User errors print one line ``tropism: error: ...`` and exit with status 2; a run that
cannot be completed exits with status 1 after keeping what it wrote; an unexpected
exception (a bug) prints one line ``tropism: internal error: ...`` and exits with status
3. Never a traceback, unless ``tropism --debug ...`` asks for it.

One module of ~460 lines: the parser, each command's few lines and the one report of
every exit path (``section`` and ``fit``, larger, have their own modules).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import traceback
import warnings
from pathlib import Path

from coupling import ResolutionWarning, ScenarioError, SimulationError, TropismError, one_line

from ._cli_parts import (
    PrintAndExit,
    _examples,
    add_command,
    add_example_option,
    dask_options,
)
from ._cmd_fit import register as register_fit
from ._cmd_section import register as register_section
from ._options import check_not_empty, renamed_keys
from ._startup import defer_unused_numpy_modules

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, as for every user error
        self.exit(2, f"{self.prog}: error: {message}\n")


def _num(v: float) -> str:
    """4 significant digits; round-off (``|v| < 1e-9``, nondimensional O(1) values) as 0."""
    v = float(v)
    return "0" if abs(v) < 1e-9 else f"{v:.4g}"


# -- the commands -------------------------------------------------------------------------


def _cmd_run(args) -> int:
    from ._api import simulate
    from ._scenario_io import default_folder, load_scenario

    sc = load_scenario(args.scenario, args.set)
    check_not_empty(args.output, "-o", "name the run folder (or leave -o out for "
                    f"{default_folder(sc.name)})")
    out = Path(args.output) if args.output else default_folder(sc.name)
    progress = False if args.quiet else args.progress
    res = simulate(sc, out, progress=progress, overwrite=args.overwrite)
    if not args.quiet:
        tip = ", ".join(_num(v) for v in res.tip[-1])
        print(f"{sc.name}: t = {_num(res.t[-1])}, tip = ({tip}), {len(res.t)} output times "
              f"-> {out}")
    return 0


def _summary(sc) -> str:
    """One line: what a scenario will run."""
    from coupling import output_times

    n_out = len(output_times(sc.time.end, sc.time.output_interval))
    mode = sc.transport.model
    if mode == "fem":
        mode += f" (D = {_num(sc.transport.D)})"
    stimuli = ", ".join(st.type for st in sc.stimulus) or "no stimulus"
    extra = ""
    if sc.obstacle:
        extra = ", " + ", ".join(ob.type for ob in sc.obstacle)
    if sc.mechanics.self_weight:
        extra += f", self-weight G = {_num(sc.mechanics.self_weight)}"
    return (f"{mode}; {stimuli}{extra}; t in [0, {_num(sc.time.end)}], dt "
            f"{_num(sc.time.dt)}, {n_out} output times; {sc.rod.nodes} nodes")


def _cmd_validate(args) -> int:
    from ._scenario_io import load_scenario

    sc = load_scenario(args.scenario, args.set)
    if sc.transport.model == "fem" and sc.rod.section.shape == "mesh":
        from coupling import build_section

        build_section(sc)  # reads the mesh file: a missing or bad mesh is named now
    name = "" if sc.name == args.scenario else f" (scenario {sc.name!r})"
    print(f"{args.scenario}: ok{name}: {_summary(sc)}")
    return 0


def _cmd_presets(args) -> int:
    import fnmatch

    from ._scenario_io import preset_description, preset_names

    names = preset_names()
    if args.pattern:
        pat = args.pattern.lower()
        glob = any(c in pat for c in "*?[")
        names = [n for n in names
                 if (fnmatch.fnmatchcase(n.lower(), pat) if glob else
                     pat in n.lower() or pat in preset_description(n).lower())]
        if not names:
            raise ScenarioError("pattern", f"no preset matches {args.pattern!r}; "
                                           "'tropism presets' lists them all")
    width = max(map(len, names))
    for name in names:
        print(f"{name:<{width}}  {preset_description(name)}")
    return 0


def _cmd_show(args) -> int:
    from ._scenario_io import computed_unset, load_scenario, read_source, scenario_to_toml

    if args.set and not args.resolved:
        raise ScenarioError("--set", "shows its effect with --resolved only")
    sc = load_scenario(args.scenario, args.set)  # a scenario, or one line saying why not
    if not args.resolved:
        sys.stdout.write(read_source(args.scenario)[0])
        return 0
    sys.stdout.write(scenario_to_toml(sc))
    unset = computed_unset(sc)
    if unset:  # (TOML has no null: the defaults a run computes, as comments)
        width = max(len(k) for k, _ in unset)
        sys.stdout.write("\n# Not set: computed from other keys when the scenario runs\n"
                         + "".join(f"#   {k:<{width}} = {rule}\n" for k, rule in unset))
    return 0


def _cmd_plot(args) -> int:
    from ._run_folder import load_run
    from .plot import plot_run

    if args.section is None:  # (the options that only a cross-section uses)
        for flag, given in (("--time", args.time is not None),
                            ("--field", args.field != "auxin")):
            if given:
                raise ScenarioError(flag, "applies to a cross-section: give --section S")
    check_not_empty(args.output, "-o", "name the figures' folder (or leave -o out for "
                                       "RUN/plots)")
    res = load_run(args.run)
    out = Path(args.output) if args.output is not None else Path(args.run) / "plots"
    plot = renamed_keys(plot_run, outdir="-o", times="--times", formats="--format",
                        sections="--section", section_time="--time", field="--field")
    files = plot(res, out, times=args.times, formats=tuple(args.format),
                 sections=args.section, section_time=args.time, field=args.field)
    print(f"{len(files)} files -> {out}")
    return 0


def _cmd_render(args) -> int:
    from ._run_folder import load_run
    from .render import render_run

    check_not_empty(args.output, "-o", "name the renders' folder (or leave -o out for "
                                       "RUN/render)")
    res = load_run(args.run)
    out = Path(args.output) if args.output is not None else Path(args.run) / "render"
    color = args.color or ("auxin" if args.clip or args.sections else "kappa")
    render = renamed_keys(render_run, outdir="-o", scalars="--color", size="--size",
                          time="--time", movie="--movie-format", fps="--fps",
                          max_frames="--frames", clip="--clip", sections="--sections")
    files = render(res, out, scalars=color, size=tuple(args.size), time=args.time,
                   movie=None if args.no_movie else args.movie_format, fps=args.fps,
                   max_frames=args.frames, clip=args.clip, sections=args.sections)
    for f in files:
        print(f"{f.stem} -> {f}")
    return 0


def _cmd_export(args) -> int:
    from ._export import export_result
    from ._run_folder import load_run

    export = renamed_keys(export_result, fmt="--format", path="--output")
    path = export(load_run(args.run), args.format, args.output)
    print(f"{args.format} -> {path}")
    return 0


def _cmd_sweep(args) -> int:
    from ._dask import check_scheduler, check_workers
    from .sweep import load_sweep, run_sweep

    check_not_empty(args.output, "-o", "name the sweep folder (or leave -o out for the "
                    "file's 'output', else runs/<file stem>)")
    with dask_options():  # (checked before the sweep file is read)
        check_scheduler(args.scheduler)
        check_workers(args.workers, args.scheduler)
    sweep = load_sweep(args.sweep, args.output)
    with dask_options():
        table = run_sweep(sweep, scheduler=args.scheduler, workers=args.workers,
                          progress=not args.quiet)
    print(f"table -> {table}")
    return 0


def _usage(parser: argparse.ArgumentParser) -> int:
    """Bare ``tropism``: the usage and the list of commands on stdout, exit status 2 (a
    command is required; 2 as for every usage error)."""
    parser.print_help()
    return 2


# -- the parser ---------------------------------------------------------------------------


def _add_set(parser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a key, e.g. --set stimulus.0.C=2.5 (repeatable; "
                             "dotted keys, list entries by index)")


def _version() -> str:
    from . import __version__  # looked up only when asked (importlib.metadata is slow)

    return f"tropism {__version__}\n"


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tropism",
                description="Plant tropism: a growing Kirchhoff rod driven by auxin transport "
                            "(Moulton, Oliveri & Goriely, PNAS 2020). All quantities are "
                            "nondimensional.",
                epilog="Run 'tropism COMMAND -h' for a command's options and examples.\n\n"
                       + _examples("tropism presets light",
                                   "tropism run fig5-Q1-C2.5 -o runs/fig5",
                                   "tropism plot runs/fig5 && tropism render runs/fig5"),
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action=PrintAndExit, template=_version,
                   help="print the version and exit")
    p.add_argument("--debug", action="store_true",
                   help="print the traceback of an error (for bug reports)")
    p.set_defaults(func=lambda args: _usage(p))
    sub = p.add_subparsers(dest="command", title="commands", metavar="COMMAND",
                           parser_class=_Parser)

    r = add_command(sub, "run", "run a scenario file or a preset into a run folder", (
        "tropism run fig5-Q1-C2.5                 # a preset, into runs/fig5-Q1-C2.5",
        "tropism run my.toml -o runs/my --set time.end=5",
        "tropism run fig5-Q1-C2.5 --set transport.model=fem --set transport.D=1e-5"))
    r.add_argument("scenario", help="a .toml scenario file or a preset name "
                                    "('tropism presets' lists them)")
    r.add_argument("-o", "--output", help="output folder (default runs/NAME)")
    _add_set(r)
    r.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the previous run in the output folder")
    r.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="a progress bar (steps, rate, time left); default: on a terminal, "
                        "for runs longer than 2 s")
    r.set_defaults(func=_cmd_run)

    v = add_command(sub, "validate", "check a scenario without running it", (
        "tropism validate my.toml",
        "tropism validate fig5-Q1-C2.5 --set transport.model=fem --set transport.D=1e-4"),
        description="Check a scenario without running it: parse, validate every key and "
                    "resolve the defaults (in fem mode with a mesh section, read the mesh). "
                    "Prints one line and exits 0 when it is good; one line naming the key "
                    "and exit status 2 when it is not.")
    v.add_argument("scenario", help="a .toml scenario file or a preset name")
    _add_set(v)
    v.set_defaults(func=_cmd_validate)

    ps = add_command(sub, "presets", "list the presets (one per SI figure panel and movie)", (
        "tropism presets",
        "tropism presets nutation          # name or description contains 'nutation'",
        "tropism presets 'fig8?-*'         # a glob on the name"))
    ps.add_argument("pattern", nargs="?",
                    help="only presets whose name or description contains PATTERN "
                         "(case-insensitive), or whose name matches it as a glob (*, ?, [])")
    ps.set_defaults(func=_cmd_presets)

    sh = add_command(sub, "show", "print a scenario's TOML (a preset or a file)", (
        "tropism show fig4-s2-C1",
        "tropism show fig4-s2-C1 --resolved > my.toml   # every default filled in",
        "tropism show my.toml --resolved --set time.end=2"))
    sh.add_argument("scenario", help="a preset name or a .toml scenario file")
    sh.add_argument("--resolved", action="store_true",
                    help="print the validated scenario with every default filled in (what "
                         "a run writes to scenario.toml); the defaults a run computes from "
                         "other keys (transport.h = radius/12) are listed as comments")
    _add_set(sh)
    sh.set_defaults(func=_cmd_show)

    pl = add_command(sub, "plot", "figures of a finished run (PNG and PDF)", (
        "tropism plot runs/fig4",
        "tropism plot runs/fig8a --times 0 2.5 5 --format svg",
        "tropism plot runs/fem --section 0.5 1 --time 3   # auxin on two cross-sections"))
    pl.add_argument("run", help="a run folder (written by tropism run)")
    pl.add_argument("-o", "--output", help="folder for the figures (default RUN/plots)")
    pl.add_argument("--times", type=float, nargs="+", metavar="T",
                    help="output times of the shapes drawn (default: six, evenly spread)")
    pl.add_argument("--format", nargs="+", default=["png", "pdf"],
                    choices=["png", "pdf", "svg"], help="file formats (default png pdf)")
    pl.add_argument("--section", type=float, nargs="+", metavar="S",
                    help="fem mode: instead of the usual figures, the field on the "
                         "cross-section at material point S (the nearest written one), with "
                         "gravity in the section f = (g.d1, g.d2) or the light's direction")
    pl.add_argument("--time", type=float, metavar="T",
                    help="with --section: the time (nearest tissue frame; default the last)")
    pl.add_argument("--field", default="auxin",
                    help="with --section: auxin (default; the sum over stimuli), g, or one "
                         "auxin_<type> array of tissue.pvd")
    pl.set_defaults(func=_cmd_plot, interrupted="the figures finished are kept")

    rd = add_command(sub, "render", "3D still and movie of a run (pyvista, off screen)", (
        "tropism render runs/fig5-Q1-C2.5                # still.png and movie.gif",
        "tropism render runs/fig5 --time 2.5 --no-movie  # the still at t = 2.5 only",
        "tropism render runs/fem --color g --clip --sections 5"))
    rd.add_argument("run", help="a run folder (written by tropism run)")
    rd.add_argument("-o", "--output", help="folder (default RUN/render)")
    rd.add_argument("--color", choices=["kappa", "tau", "gamma", "S", "auxin", "g"],
                    help="kappa, tau, gamma, S: colour the tube by that rod array; auxin, g "
                         "(fem mode): show the 3D stem of tissue.pvd coloured by the auxin "
                         "or the growth field (default kappa; auxin with --clip/--sections)")
    rd.add_argument("--time", type=float, metavar="T",
                    help="time of the still (the nearest output time, in fem mode the "
                         "nearest tissue frame; default the last)")
    rd.add_argument("--clip", action="store_true",
                    help="fem mode: cut the stem lengthwise (the half facing the camera "
                         "removed) to show the field inside")
    rd.add_argument("--sections", type=int, default=0, metavar="N",
                    help="fem mode: N cross-sections, magnified beside the stem and turned "
                         "to face the camera (seen from the tip side)")
    rd.add_argument("--size", type=int, nargs=2, default=[800, 600], metavar=("W", "H"),
                    help="image size in pixels (default 800 600)")
    rd.add_argument("--fps", type=int, default=15, help="movie frames per second (default 15)")
    rd.add_argument("--frames", type=int, default=200, metavar="N",
                    help="at most N movie frames, evenly spread over the output times "
                         "(default 200)")
    rd.add_argument("--movie-format", default="gif", choices=["gif", "mp4"],
                    help="gif (default) or mp4 (needs imageio-ffmpeg)")
    rd.add_argument("--no-movie", action="store_true", help="the still only")
    rd.set_defaults(func=_cmd_render, interrupted="the still, if finished, is kept; a "
                                                 "movie is written whole or not at all")

    ex = add_command(sub, "export", "a run as one file: netCDF, CSV or Parquet", (
        "tropism export runs/fig5 --format netcdf      # runs/fig5/fig5-Q1-C2.5.nc",
        "tropism export runs/fig5 --format csv -o fig5.csv"),
        description="Write a run as one file for other tools. netcdf: the whole "
                    "Result.to_xarray() dataset (r, d1, d2, d3, u, uhat on (t, S, xyz); s, "
                    "gamma, kappa, tau on (t, S); the metrics; the scenario's TOML as an "
                    "attribute). csv, parquet: the table of Result.to_dataframe(), one row "
                    "per output time (t, tip x y z, tangent d3x d3y d3z, metrics).")
    ex.add_argument("run", help="a run folder (written by tropism run)")
    ex.add_argument("--format", required=True, choices=["netcdf", "csv", "parquet"],
                    help="netcdf (every node, every output time), csv or parquet (one row "
                         "per output time)")
    ex.add_argument("-o", "--output", help="output file (default RUN/NAME.nc|.csv|.parquet)")
    ex.set_defaults(func=_cmd_export, interrupted="the export is written whole or not "
                                                 "at all")

    sw = add_command(sub, "sweep", "run a scenario over a grid of overrides on Dask", (
        "tropism sweep --example > my-sweep.toml     # a commented sweep file",
        "tropism sweep my-sweep.toml --workers 2",
        "tropism sweep my-sweep.toml --scheduler tcp://scheduler:8786"))
    sw.add_argument("sweep", help="a sweep file (TOML: scenario, [set], [grid] or [[points]])")
    sw.add_argument("-o", "--output", help="sweep folder (default: the file's 'output')")
    sw.add_argument("--scheduler", help="address of a running Dask scheduler "
                                        "(tcp://HOST:PORT); waits Dask's connect timeout "
                                        "(30 s) for it to answer")
    sw.add_argument("--workers", type=int, default=2,
                    help="local worker processes (default 2; at most 4 per CPU core)")
    sw.add_argument("-q", "--quiet", action="store_true",
                    help="no progress lines (the table's path is still printed)")
    add_example_option(sw, _sweep_example, "sweep")
    sw.set_defaults(func=_cmd_sweep, interrupted="the finished points are kept, and table.csv "
                                              "lists them: run the sweep again for the rest")
    register_section(sub)
    register_fit(sub)
    return p


# exit statuses (README, "Errors and exit status")
EXIT_STOPPED = 1  # a run that stopped (solver, non-finite state, strict resolution)
EXIT_BAD_INPUT = 2  # bad input: a key, a file, an option (one line naming it)
EXIT_INTERNAL = 3  # an unexpected exception: a bug
EXIT_PIPE = 141  # the output pipe was closed (128 + SIGPIPE, as a shell reports it)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)
EXIT_TERMINATED = 143  # SIGTERM: kill, a batch scheduler's time limit (128 + SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM, taken as an interrupt: a command keeps what it keeps on Ctrl-C (a run its
    finished output times, a sweep its finished points) and says so in one line."""


def _on_sigterm(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process
    raise Terminated


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises :class:`Terminated` in the main thread while a command runs (the
    previous handler is restored after; elsewhere, e.g. a command run from a thread,
    nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:  # (None: a handler set from C, not Python's to restore; the default then)
        signal.signal(signal.SIGTERM, old if old is not None else signal.SIG_DFL)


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


def _sweep_example() -> str:
    from .sweep import EXAMPLE

    return EXAMPLE


def main(argv: list[str] | None = None) -> int:
    """The ``tropism`` command: returns the exit status (0 success, 1 a run that
    stopped, 2 bad input, 3 an internal error, 130 interrupted, 143 terminated by
    SIGTERM)."""
    defer_unused_numpy_modules()
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    with warnings.catch_warnings():
        if not debug:
            warnings.showwarning = _one_line_warning
        try:
            with _sigterm_as_interrupt():
                return args.func(args)
        except BaseException as err:  # every exit path prints at most one line
            if debug and not isinstance(err, SystemExit):
                traceback.print_exc()
            return _report(err, getattr(args, "interrupted", None))


def _report(err: BaseException, interrupted: str | None = None) -> int:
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
    if isinstance(err, Terminated):
        _say("", f"terminated by SIGTERM ({interrupted or 'finished output times are kept'})")
        return EXIT_TERMINATED
    if isinstance(err, KeyboardInterrupt):  # (the command says what it kept, if not this)
        _say("", f"interrupted ({interrupted or 'finished output times are kept'})")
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
