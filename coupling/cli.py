"""The ``tropism`` command (see the contract): run, presets, show.

User errors print one line ``tropism: error: ...`` and exit with status 2; a run that
cannot be completed exits with status 1 after keeping what it wrote. Never a traceback
for either.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._errors import ScenarioError, SimulationError, TropismError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, as for every user error
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_run(args) -> int:
    from ._scenario import load_scenario
    from ._simulate import simulate

    sc = load_scenario(args.scenario, args.set)
    out = Path(args.output) if args.output else Path("runs") / sc.name
    progress = False if args.quiet else None
    res = simulate(sc, out, progress=progress)
    if not args.quiet:
        tip = res.tip[-1]
        print(f"{sc.name}: t = {res.t[-1]:.6g}, tip = ({tip[0]:.6g}, {tip[1]:.6g}, "
              f"{tip[2]:.6g}), {len(res.t)} output times -> {out}")
    return 0


def _cmd_presets(args) -> int:
    from ._scenario import preset_description, preset_names

    names = preset_names()
    width = max(map(len, names))
    for name in names:
        print(f"{name:<{width}}  {preset_description(name)}")
    return 0


def _cmd_show(args) -> int:
    from ._scenario import load_scenario, preset_text, scenario_to_toml

    if args.resolved:
        sys.stdout.write(scenario_to_toml(load_scenario(args.preset)))
    else:
        sys.stdout.write(preset_text(args.preset))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tropism", description="Plant tropism: a growing Kirchhoff rod driven "
                                            "by auxin transport.")
    from . import __version__

    p.add_argument("--version", action="version", version=f"tropism {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run a scenario file or a preset")
    r.add_argument("scenario", help="a .toml scenario file or a preset name")
    r.add_argument("-o", "--output", help="output folder (default runs/NAME)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key, e.g. --set stimulus.0.C=2.5 (repeatable)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    r.set_defaults(func=_cmd_run)

    ps = sub.add_parser("presets", help="list the presets (one per SI figure panel / movie)")
    ps.set_defaults(func=_cmd_presets)

    sh = sub.add_parser("show", help="print a preset's TOML")
    sh.add_argument("preset")
    sh.add_argument("--resolved", action="store_true",
                    help="with every default filled in")
    sh.set_defaults(func=_cmd_show)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as err:
        print(f"tropism: error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"tropism: run stopped: {err}", file=sys.stderr)
        return 1
    except TropismError as err:
        print(f"tropism: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tropism: interrupted (finished output times are kept)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
