"""The ``tropism`` command: exit status, one-line errors, outputs as the run goes."""

import csv
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tropism.cli import main

TROPISM = [sys.executable, "-m", "tropism.cli"]


def run_cli(*args, cwd=None):
    return subprocess.run([*TROPISM, *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("args,key", [
    (["run", "fig5-Q1-C2.5", "--set", "time.dt=-1"], "time.dt"),
    (["run", "fig5-Q1-C2.5", "--set", "rod.nodes=2"], "rod.nodes"),
    (["run", "fig5-Q1-C2.5", "--set", "stimulus.0.light.position=[0, 0.5, 0]"],
     "stimulus.0.light"),
    (["run", "fig5-Q1-C2.5", "--set", "stimulus.0.U=0"], "stimulus.0.U"),
    (["run", "fig5-Q1-C2.5", "--set", "rod.colour=1"], "rod.colour"),
    (["validate", "fig5-Q1-C2.5", "--set", "rod.initial_curvature.2=1"],
     "rod.initial_curvature.2: index 2 out of range"),
    (["run", "fig5-Q1-C2.5", "--set", "transport.D=-1"], "transport.D"),
    (["run", "fig5-Q1-C2.5", "--set", "time.end=nan"], "time.end"),
    (["run", "no-such-preset"], "no-such-preset"),
    (["show", "no-such-preset"], "no-such-preset"),
    (["run"], "scenario"),
    (["frobnicate"], "frobnicate"),
])
def test_bad_input_is_one_line_and_status_2(args, key, tmp_path):
    p = run_cli(*args, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert key in lines[0]


def test_run_writes_the_contract_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "fig8a-nutation", "-o", str(out), "--set", "time.end=0.5"]) == 0
    for f in ("scenario.toml", "tip.csv", "metrics.csv", "rod.pvd"):
        assert (out / f).is_file()
    with open(out / "tip.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["t", "x", "y", "z", "d3x", "d3y", "d3z"]
    with open(out / "metrics.csv") as fh:
        mrows = list(csv.DictReader(fh))
    assert list(mrows[0]) == ["t", "length", "alignment", "curvature", "torsion"]
    assert len(rows) == len(mrows) == 17  # 0.5 / (2 pi / 200), plus t = 0 and the end
    entries = ET.parse(out / "rod.pvd").getroot().findall(".//DataSet")
    assert len(entries) == len(rows)
    assert np.allclose([float(e.get("timestep")) for e in entries],
                       [float(r["t"]) for r in rows])
    for e in entries:
        assert (out / e.get("file")).is_file()
    assert "fig8a-nutation" in capsys.readouterr().out


def test_presets_and_show(capsys):
    assert main(["presets"]) == 0
    listing = capsys.readouterr().out.splitlines()
    assert len(listing) >= 40
    assert all(len(line.split(None, 1)) == 2 for line in listing)  # name and description
    assert main(["show", "fig4-s2-C1"]) == 0
    assert 'type = "gravitropism"' in capsys.readouterr().out


def test_a_killed_run_keeps_its_finished_outputs(tmp_path):
    """SIGKILL mid-run: every output time written so far is whole and listed."""
    out = tmp_path / "killed"
    p = subprocess.Popen([*TROPISM, "run", "fig6-s5-day-night", "-o", str(out), "-q",
                          "--set", "time.dt=0.002"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline:
        # the .pvd is written (atomically) after its .vtp: wait for it to list five
        if (out / "rod.pvd").exists() and len(
                ET.parse(out / "rod.pvd").getroot().findall(".//DataSet")) >= 5:
            break
        time.sleep(0.05)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    entries = ET.parse(out / "rod.pvd").getroot().findall(".//DataSet")
    assert len(entries) >= 5
    for e in entries:
        ET.parse(out / e.get("file"))  # every listed file parses
    rows = (out / "tip.csv").read_text().splitlines()
    assert len(rows) - 1 >= len(entries) - 1
    assert all(len(r.split(",")) == 7 for r in rows[: len(entries)])
    from tropism import load_run

    res = load_run(out)  # its CSV files match rod.pvd as a killed run leaves them
    assert len(res.t) == len(entries) and res.metrics["length"].shape == (len(entries),)


@pytest.mark.parametrize("sig,status,said", [
    (signal.SIGINT, 130, "tropism: interrupted (finished output times are kept)"),
    (signal.SIGTERM, 143, "tropism: terminated by SIGTERM (finished output times are kept)"),
])
def test_an_interrupted_or_terminated_run_says_so_and_keeps_its_outputs(tmp_path, sig,
                                                                         status, said,
                                                                         at_a_terminal):
    """Ctrl-C, or SIGTERM (kill, a batch scheduler's time limit) mid-run: one line, the
    conventional status (128 + the signal), the finished output times whole and loadable,
    and the folder's lock released."""
    from tropism import load_run

    out = tmp_path / "stopped"
    p = subprocess.Popen([*TROPISM, "run", "fig5-Q1-C2.5", "-o", str(out), "-q",
                          "--set", "time.end=5000"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, preexec_fn=at_a_terminal)
    deadline = time.time() + 60
    while not ((out / "rod.pvd").exists() and len(
            ET.parse(out / "rod.pvd").getroot().findall(".//DataSet")) >= 3):
        assert time.time() < deadline and p.poll() is None
        time.sleep(0.05)
    p.send_signal(sig)
    assert p.wait(timeout=60) == status
    assert p.stderr.read().splitlines() == [said]
    assert not (out / ".tropism-run.lock").exists()
    r = load_run(out)
    assert r.t.size >= 3 and np.isfinite(r.tip).all()


def test_plot_and_render_commands(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "fig8a-nutation", "-o", str(out), "-q", "--set", "time.end=0.5"]) == 0
    assert main(["plot", str(out), "--format", "png"]) == 0
    assert (out / "plots" / "tip_pattern.png").is_file()
    pytest.importorskip("pyvista")
    assert main(["render", str(out), "--no-movie", "--size", "200", "150"]) == 0
    assert (out / "render" / "still.png").is_file()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
@pytest.mark.parametrize("command", ["run", "validate", "sweep"])
def test_a_fifo_named_as_a_file_is_refused_not_read(command, tmp_path):
    """A FIFO (or a device) is not a file to read: tropism sweep blocked for ever reading
    one, as run and validate did before they refused it."""
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    p = subprocess.run([*TROPISM, command, str(fifo)], capture_output=True, text=True,
                       timeout=60, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr.splitlines() == [f"tropism: error: {fifo}: is not a regular file, not "
                                     f"a {'sweep' if command == 'sweep' else 'scenario'} "
                                     "file"]


def test_plot_of_a_folder_that_is_not_a_run(tmp_path):
    p = run_cli("plot", str(tmp_path))
    assert p.returncode == 2 and "not a run folder" in p.stderr


def test_progress_bar_only_when_asked_or_on_a_terminal(capsys):
    """The bar (tqdm) is silent off a terminal; asked for, it counts the steps of the
    run (fig4 to t = 0.05 with dt = 0.01: 5 steps) and shows the rate."""
    from tropism import load_scenario, simulate

    sc = load_scenario("fig4-s2-C1", {"time.end": 0.05, "time.dt": 0.01})
    simulate(sc)  # under pytest stderr is not a terminal
    assert capsys.readouterr().err == ""
    from tropism._progress import ProgressBar

    simulate(sc, observers=[ProgressBar(True, delay=0.0, label="x")], progress=False)
    err = capsys.readouterr().err
    assert "x:" in err and "5/5" in err and "step/s" in err


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "run"
    assert main(["run", "fig8a-nutation", "-o", str(out), "-q", "--set", "time.end=0.2"]) == 0
    return out


@pytest.mark.parametrize("args,key", [
    (["render", "{run}", "--size", "-1", "10"], "--size"),  # hung in VTK (EGL) before
    (["render", "{run}", "--size", "100000", "100000"], "--size"),  # std::bad_alloc
    (["render", "{run}", "--size", "0", "0"], "--size"),
    (["render", "{run}", "--fps", "0"], "--fps"),  # ZeroDivisionError (exit 3)
    (["render", "{run}", "--fps", "-1"], "--fps"),
    (["render", "{run}", "--frames", "0"], "--frames"),  # IndexError
    (["render", "{run}", "--sections", "-1"], "--sections"),
    (["render", "{run}", "--time", "nan"], "--time"),
    (["render", "{run}", "--time", "-1"], "--time"),
    (["render", "{run}", "--clip"], "--clip"),  # named 'color' before
    (["plot", "{run}", "--times", "nan"], "--times"),
    (["plot", "{run}", "--times", "1e300"], "--times"),
    (["plot", "{run}", "--section", "nan"], "--section"),
    (["plot", "{run}", "--section", "2"], "--section"),
    (["export", "{run}", "--format", "csv", "-o", "{run}"], "--output"),  # IsADirectoryError
    # CSV into a .nc name was written without a word; -o "" said "'.' is a folder"
    (["export", "{run}", "--format", "csv", "-o", "{run}/../t.nc"], "error: --output: "),
    (["export", "{run}", "--format", "netcdf", "-o", ""], "--output: is empty"),
    # a file as the figures' or renders' folder: named outdir, plot_run's argument, before
    (["plot", "{run}", "-o", "{run}/tip.csv"], "error: -o: "),
    (["render", "{run}", "-o", "{run}/tip.csv"], "error: -o: "),
])
def test_bad_options_of_a_run_are_one_line_and_status_2(args, key, short_run, capsys):
    if args[0] == "render":
        pytest.importorskip("pyvista")
    assert main([a.format(run=short_run) for a in args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err


def test_sweep_workers_below_one_are_refused(tmp_path, capsys):
    """``--workers 0`` waited forever for a cluster without workers."""
    (tmp_path / "s.toml").write_text('scenario = "fig8a-nutation"\noutput = "out"\n'
                                     '[set]\n"time.end" = 0.1\n[grid]\n"stimulus.0.C" = [1]\n')
    assert main(["sweep", str(tmp_path / "s.toml"), "--workers", "0"]) == 2
    assert "workers" in capsys.readouterr().err


def test_show_refuses_what_is_not_a_scenario(tmp_path, capsys):
    """A binary file was an internal error (UnicodeDecodeError) for ``show`` only."""
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00\x01garbage")
    (tmp_path / "adir.toml").mkdir()
    for name, words in (("bin.toml", "not a text file"), ("adir.toml", "is a folder")):
        assert main(["show", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/abs-name", ".."])
def test_a_scenario_name_does_not_choose_where_the_default_folder_lands(name, tmp_path,
                                                                       monkeypatch):
    """The default run folder is runs/NAME with NAME one plain folder name: a shared
    file's ``name = "../../x"`` or an absolute path wrote outside runs/."""
    from tropism._scenario_io import preset_text

    monkeypatch.chdir(tmp_path)
    text = preset_text("fig4-s1-C0.1").replace('name = "fig4-s1-C0.1"', f'name = "{name}"')
    assert f'name = "{name}"' in text
    (tmp_path / "s.toml").write_text(text)
    assert main(["run", "s.toml", "--set", "time.end=0.01", "-q"]) == 0
    made = [p for p in (tmp_path / "runs").iterdir()]
    assert len(made) == 1 and (made[0] / "tip.csv").is_file()
    assert not (tmp_path.parent / "escaped").exists() and not os.path.exists("/tmp/abs-name")


def test_a_folder_a_live_run_holds_is_refused(tmp_path, capsys):
    """Two runs into one folder interleaved their files (both exited 0). A run holds
    its folder (``.tropism-run.lock``, its process id) to its end: a second one is
    refused while that process lives, takes over a killed run's lock, and leaves none."""
    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".tropism-run.lock").write_text(str(holder.pid))
        assert main(["run", "fig4-s1-C0.1", "-o", str(out), "--set", "time.end=0.01",
                     "-q"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"in use by another run (process {holder.pid})" in err
        assert not (out / "tip.csv").exists()
    finally:
        holder.kill()
        holder.wait()
    # the holder is gone (a killed run): its lock is taken over, and released at the end
    assert main(["run", "fig4-s1-C0.1", "-o", str(out), "--set", "time.end=0.01", "-q"]) == 0
    assert (out / "tip.csv").is_file() and not (out / ".tropism-run.lock").exists()


def test_options_that_would_be_ignored_are_refused(tmp_path, capsys):
    """plot's --time and --field only shape a cross-section, and an empty -o named no
    folder: each was silently ignored; now one line naming it, exit 2."""
    out = tmp_path / "r"
    assert main(["run", "fig4-s1-C0.1", "-o", str(out), "--set", "time.end=0.01", "-q"]) == 0
    for args, flag in ((["plot", str(out), "--time", "0.005"], "--time"),
                       (["plot", str(out), "--field", "g"], "--field"),
                       (["run", "fig4-s1-C0.1", "-o", "", "-q"], "-o")):
        assert main(args) == 2
        assert capsys.readouterr().err.startswith(f"tropism: error: {flag}:")


def test_simulate_takes_true_or_false_for_its_flags():
    """overwrite="no" was taken as true (a non-empty string)."""
    from tropism import load_scenario, simulate

    sc = load_scenario("fig4-s1-C0.1", {"time.end": 0.01})
    for kw in ({"overwrite": "no"}, {"compiled": "x"}):
        with pytest.raises(TypeError, match=next(iter(kw))):
            simulate(sc, **kw)


def test_an_interrupt_says_what_each_command_keeps():
    """Ctrl-C or SIGTERM in tropism section said "finished output times are kept": it has
    none. Each command that writes files says what it keeps (run: its output times)."""
    from tropism.cli import build_parser

    parser = build_parser()
    said = {cmd: getattr(parser.parse_args(args), "interrupted", None) for cmd, args in (
        ("section", ["section", "--shape", "disk", "--radius", "1", "--k", "1", "--f", "0",
                     "1", "--Q", "1", "--r0", "0.5", "--c-in", "1", "--c-out", "0"]),
        ("plot", ["plot", "r"]), ("render", ["render", "r"]),
        ("export", ["export", "r", "--format", "csv"]), ("run", ["run", "fig4-s2-C1"]))}
    assert "nothing was written" in said["section"]
    assert "figures finished" in said["plot"] and "whole or not at all" in said["render"]
    assert "whole or not at all" in said["export"]
    assert said["run"] is None  # (the default: finished output times are kept)
