"""The command line as a user meets it: usage, help with examples, presets filtered, show
and validate on files as on presets, the sweep template, rounded run summaries."""

import argparse
import subprocess
import sys

import pytest

from tropism.cli import build_parser, main

TROPISM = [sys.executable, "-m", "tropism.cli"]


def _subcommands(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


COMMANDS = sorted(_subcommands(build_parser()))


def test_bare_tropism_prints_usage_and_the_commands():
    p = subprocess.run(TROPISM, capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stdout.startswith("usage: tropism")
    for name in COMMANDS:
        assert f"    {name} " in p.stdout, name
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize("name", COMMANDS)
def test_every_subcommand_help_ends_with_examples(name):
    sub = _subcommands(build_parser())[name]
    text = sub.format_help()
    tail = text[text.index("examples:"):].splitlines()[1:]
    examples = [line for line in tail if line.strip().startswith("tropism ")]
    assert 2 <= len(examples) <= 3, text
    assert all(line.strip().split()[1] == name for line in examples)


@pytest.mark.parametrize("name", COMMANDS)
def test_every_option_has_help(name):
    sub = _subcommands(build_parser())[name]
    missing = [a.dest for a in sub._actions if not a.help]
    assert not missing, f"tropism {name}: no help for {missing}"


def test_presets_pattern_filters(capsys):
    assert main(["presets", "Nutation"]) == 0  # name or description, any case
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) >= 20 and all("nutation" in line.lower() for line in lines)
    assert any(line.startswith("pole-dance ") for line in lines)  # "circumnutation"
    assert main(["presets", "fig4-*"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert names == ["fig4-s1-C0.1", "fig4-s2-C1", "fig4-s3-C10", "fig4-s4-C50"]
    assert main(["presets", "no-such-thing"]) == 2


def test_show_works_on_files_as_on_presets(tmp_path, capsys):
    assert main(["show", "fig4-s2-C1"]) == 0
    text = capsys.readouterr().out
    f = tmp_path / "mine.toml"
    f.write_text(text)
    assert main(["show", str(f)]) == 0
    assert capsys.readouterr().out == text
    assert main(["show", str(f), "--resolved", "--set", "time.end=2"]) == 0
    assert "end = 2" in capsys.readouterr().out


def test_show_resolved_names_the_defaults_a_run_computes(tmp_path, capsys):
    """TOML has no null: transport.h (radius/12), D_section and D_axial (D) were left out
    of "every default filled in" without a word. They are listed as comments, and the
    text still loads to the same scenario."""
    from tropism import load_scenario

    assert main(["show", "fig4-s2-C1", "--resolved", "--set", "transport.model=fem"]) == 0
    text = capsys.readouterr().out
    tail = text.split("# Not set: computed from other keys when the scenario runs\n")[1]
    listed = [line.split()[1:] for line in tail.splitlines()]
    assert ["transport.h", "=", "radius/12"] in listed
    assert ["transport.D_section", "=", "D"] in listed and ["transport.D_axial", "=", "D"] \
        in listed
    f = tmp_path / "resolved.toml"
    f.write_text(text)
    assert load_scenario(str(f)) == load_scenario("fig4-s2-C1", {"transport.model": "fem"})
    assert main(["show", "fig4-s2-C1", "--resolved", "--set", "transport.h=0.01"]) == 0
    assert "transport.h " not in capsys.readouterr().out  # (set: written as a key)


def test_validate_good_and_bad(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text('name = "mine"\n[time]\nend = 1.0\n[[stimulus]]\ntype = "gravitropism"\n'
                    "C = 1.0\n")
    p = subprocess.run([*TROPISM, "validate", str(good)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert len(p.stdout.strip().splitlines()) == 1 and ": ok" in p.stdout
    assert "gravitropism" in p.stdout and "closed-form" in p.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace("C = 1.0", "C = 1.0\nU = 2.0"))
    p = subprocess.run([*TROPISM, "validate", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2 and not p.stdout
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "stimulus.0.U" in lines[0]
    p = subprocess.run([*TROPISM, "validate", str(good), "--set", "time.dt=5"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "time.dt" in p.stderr


def test_sweep_example_is_a_valid_sweep(tmp_path, capsys):
    from tropism.sweep import load_sweep

    with pytest.raises(SystemExit) as stop:
        main(["sweep", "--example"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("#")
    f = tmp_path / "s.toml"
    f.write_text(text)
    sw = load_sweep(f)
    assert len(sw.points) == 6


def test_run_summary_is_rounded(tmp_path, capsys):
    # planar: the tip's z is 0 up to round-off, printed as 0
    assert main(["run", "fig5-Q1-C2.5", "-o", str(tmp_path / "r"), "--set", "time.end=1",
                 "--no-progress"]) == 0
    line = capsys.readouterr().out.strip()
    tip = line[line.index("tip = (") + 7: line.index(")")].split(", ")
    assert tip[2] == "0"
    assert all(len(v.replace("-", "").replace(".", "")) <= 5 for v in tip), line
    assert "e-" not in line


def test_version_is_the_installed_one(capsys):
    """``--version`` prints the package's version (looked up only when asked)."""
    from importlib.metadata import version

    with pytest.raises(SystemExit) as ex:
        main(["--version"])
    assert ex.value.code == 0
    assert capsys.readouterr().out.strip() == f"tropism {version('tropism')}"
