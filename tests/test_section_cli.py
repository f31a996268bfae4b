"""``tropism section`` (the contract): JSON moments, shapes, and one-line errors (status 2)."""

import json
import subprocess
import sys

import meshio
import numpy as np
import pytest

from tissue import ellipse
from tropism.cli import main

BASE = ["--k", "0.05", "--f", "0.0", "1.0", "--Q", "1.0", "--r0", "0.5", "--c-in", "1.0",
        "--c-out", "0.4"]


def run_json(capsys, argv):
    assert main(["section", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_disk_json_has_the_contract_keys_and_the_identities(capsys):
    """Q M0 = C_in - C_out to round-off; with k/Q = 0.05 far below a - r0 = 0.5 the closed
    form M2 = k f2 (C_in - C_out)/Q^2 holds (wall term ~exp(-10)); tolerance 1e-3."""
    out = run_json(capsys, ["--shape", "disk", "--radius", "1.0", "--D", "0.001", *BASE])
    assert {"M0", "M1", "M2", "boundary", "dofs"} <= set(out)
    assert len(out["boundary"]) == 2 and out["dofs"] > 100
    assert abs(out["M0"] - 0.6) < 1e-12
    assert abs(out["M2"] / (0.05 * 0.6) - 1) < 1e-3
    assert abs(out["M1"]) < 1e-3 * out["M2"]


def test_ellipse_and_mesh_file(capsys, tmp_path):
    """An ellipse from options and the same ellipse from a file give the same M0, and M2
    within the discretisation difference of the two meshes (the file has no ring layer
    and no wall grading; D = 0.01 is resolved on both). The graded mesh itself moves by
    7e-4 (relative) from h = 0.05 to 0.025; tolerance 3e-3."""
    e = run_json(capsys, ["--shape", "ellipse", "--a", "1.0", "--b", "0.7", "--h", "0.05",
                          "--D", "0.01", *BASE])
    s = ellipse(1.0, 0.7, 0.05)
    path = tmp_path / "e.vtu"
    meshio.write_points_cells(path, np.column_stack([s.x1, s.x2, np.zeros(s.n_dofs)]),
                              [("triangle", s.mesh.t.T)])
    m = run_json(capsys, ["--mesh", str(path), "--D", "0.01", *BASE])
    assert abs(e["M0"] - 0.6) < 1e-12 and abs(m["M0"] - 0.6) < 1e-12
    assert abs(m["M2"] - e["M2"]) < 3e-3 * abs(e["M2"])


def test_D0_gives_a_finite_wall_flux(capsys):
    """At D = 0 (the D -> 0+ limit) oint A n ds is infinite in the continuum; the wall term
    D oint A n ds of the identities is finite and closes Q M2 = k f2 M0 - wall_flux2."""
    argv = ["--radius", "1.0", "--k", "1.0", "--f", "0", "1", "--Q", "1", "--r0", "0.8",
            "--c-in", "1", "--c-out", "0.5", "--h", "0.1"]
    out = run_json(capsys, argv)
    assert len(out["D_solved"]) == 2
    assert abs(1.0 * out["M2"] - (1.0 * out["M0"] - out["wall_flux"][1])) < 1e-10


DEFAULTS = {"--radius": ["1"], "--k": ["0.05"], "--f": ["0", "1"], "--Q": ["1"],
            "--r0": ["0.5"], "--c-in": ["1"], "--c-out": ["0.4"]}


@pytest.mark.parametrize("change, option", [
    ({"--D": ["-0.1"]}, "--D"),
    ({"--r0": ["1.5"]}, "--r0"),
    ({"--Q": ["0"]}, "--Q"),
    ({"--Q": ["-2"]}, "--Q"),
    ({"--radius": ["-1"]}, "--radius"),
    ({"--h": ["0"]}, "--h"),
    ({"--k": ["-1"]}, "--k"),
    ({"--f": ["1", "1"]}, "--f"),
    ({"--c-in": ["nan"]}, "--c-in"),
    ({"--radius": None}, "--radius"),
    ({"--radius": None, "--shape": ["ellipse"], "--a": ["1"]}, "--b"),
    ({"--radius": None, "--shape": ["ellipse"], "--a": ["1"], "--b": ["0.3"]}, "--r0"),
    ({"--radius": None, "--mesh": ["/nonexistent/section.msh"]}, "--mesh"),
    # options the shape does not use (they were silently ignored)
    ({"--a": ["2"]}, "--a"),
    ({"--radius": ["1"], "--shape": ["ellipse"], "--a": ["1"], "--b": ["0.5"]}, "--radius"),
    ({"--mesh": ["any.msh"], "--radius": None, "--h": ["0.1"]}, "--h"),
    ({"--mesh": ["any.msh"], "--radius": None, "--shape": ["ellipse"]}, "--shape"),
    ({"--mesh": ["any.msh"], "--radius": None, "--shape": ["disk"]}, "--shape"),
    # a drift this far beyond the turnover gave a negative M0 (exit 0): the solve's mass
    # balance Q M0 = C_in - C_out, kept to round-off when the solve is sound, is checked
    ({"--k": ["1e12"]}, "--Q"),
    # the wall layer overflowed to 0 (k h / 2k) and the error blamed --h
    ({"--k": ["1e308"]}, "--Q"),
])
def test_bad_input_is_one_line_naming_the_option(capsys, change, option):
    opts = {**DEFAULTS, **change}
    argv = [x for k, v in opts.items() if v is not None for x in (k, *v)]
    assert main(["section", *argv, "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tropism: error: ") and option in err[0], err


def test_text_output_with_a_huge_turnover(capsys):
    """The text output's closed form squared Q (OverflowError past 1e154: exit 3)."""
    argv = [x for k, v in {**DEFAULTS, "--Q": ["1e200"]}.items() for x in (k, *v)]
    assert main(["section", *argv]) == 0
    assert "M0 = 6e-201" in capsys.readouterr().out


def test_command_line_exit_status_and_no_traceback():
    p = subprocess.run([sys.executable, "-m", "tropism.cli", "section", "--radius", "1",
                        *BASE[:-2], "--c-out", "0.4", "--D", "-1", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "--D" in p.stderr
