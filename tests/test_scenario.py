"""Scenario files: every bad-input class is refused with the key named; overrides;
the resolved scenario reproduces the run."""

import math
import sys

import numpy as np
import pytest

from coupling import ScenarioError
from tropism import apply_overrides, load_scenario, preset_names, scenario_to_toml, simulate
from tropism._scenario_io import tomllib


def base_table():
    return {
        "name": "t",
        "time": {"end": 1.0, "dt": 0.01},
        "stimulus": [{"type": "phototropism", "C": 1.0, "U": 1.0,
                      "light": {"position": [1.0, 1.0, 0.0]}}],
    }


BAD = [
    # (override, key named in the message, words in the message)
    ({"rod.lenght": 1.0}, "rod.lenght", "did you mean 'rod.length'"),
    ({"colour": "green"}, "colour", "unknown key"),
    ({"time.dt": -1e-3}, "time.dt", "> 0"),
    ({"time.dt": 0.0}, "time.dt", "> 0"),
    ({"time.dt": 2.0}, "time.dt", "must not exceed"),
    ({"time.end": "long"}, "time.end", "a number"),
    ({"time.end": math.nan}, "time.end", "finite"),
    ({"time.end": math.inf}, "time.end", "finite"),
    ({"rod.nodes": 2}, "rod.nodes", ">= 3"),
    ({"rod.nodes": 10.5}, "rod.nodes", "integer"),
    ({"rod.nodes": True}, "rod.nodes", "integer"),
    ({"rod.radius": -0.1}, "rod.radius", "> 0"),
    ({"rod.initial_curvature": [1.0]}, "rod.initial_curvature", "2 entries"),
    ({"rod.base.d1": [0.0, 0.0, 1.0]}, "rod.base.d1", "orthogonal"),
    ({"rod.base.d3": [0.0, 0.0, 0.0]}, "rod.base.d3", "nonzero"),
    ({"stimulus.0.U": 0.0}, "stimulus.0.U", "> 0"),
    ({"stimulus.0.Q": -1.0}, "stimulus.0.Q", ">= 0"),
    ({"stimulus.0.light.position": [0.0, 0.0, 0.0]}, "stimulus.0.light", "inside the stem"),
    ({"stimulus.0.light.position": [0.01, 0.0, 0.5]}, "stimulus.0.light", "inside the stem"),
    ({"stimulus.0.type": "magnetotropism"}, "stimulus.0.type", "must be one of"),
    ({"stimulus.0.intensity": "day-night"}, "stimulus.0.light.omega", "day-night"),
    ({"transport.D": -0.01}, "transport.D", ">= 0"),
    ({"transport.D": 0.01}, "transport.D", "fem"),
    ({"transport.model": "magic"}, "transport.model", "must be one of"),
    ({"growth.rate": -2.0}, "growth.rate", "gamma"),
    ({"growth.autotropism": -1.0}, "growth.autotropism", ">= 0"),
    ({"time.scheme": "rk45"}, "time.scheme", "must be one of"),
    ({"mechanics.gravity": [0, 0]}, "mechanics.gravity", "3 entries"),
]


@pytest.mark.parametrize("override,key,words", BAD)
def test_bad_input_names_the_key(override, key, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario(base_table(), override)
    msg = str(info.value)
    assert msg.startswith(key), msg
    assert words in msg, msg
    assert "\n" not in msg


def test_missing_required_values():
    t = base_table()
    del t["time"]["end"]
    with pytest.raises(ScenarioError, match=r"^time\.end: missing required key"):
        load_scenario(t)
    t = base_table()
    del t["stimulus"][0]["U"]
    with pytest.raises(ScenarioError, match=r"^stimulus\.0\.U: missing required key"):
        load_scenario(t)
    t = base_table()
    del t["time"]
    with pytest.raises(ScenarioError, match=r"^time: missing required key"):
        load_scenario(t)


def test_light_needs_exactly_one_kind():
    with pytest.raises(ScenarioError, match="exactly one"):
        load_scenario(base_table(), {"stimulus.0.light.direction": [1.0, 0.0, 0.0]})


def test_nutation_source_outside_the_stem():
    t = base_table()
    t["stimulus"] = [{"type": "nutation", "C": 1.0, "U": 1.0, "source": 1.5}]
    with pytest.raises(ScenarioError, match=r"^stimulus\.0\.source"):
        load_scenario(t)


def test_helix_cannot_fit_the_pole():
    t = base_table()
    t["stimulus"] = [{"type": "thigmotropism", "C": 1.0, "U": 0.1, "omega": 6.0,
                      "pole_radius": 0.05}]
    with pytest.raises(ScenarioError, match=r"^stimulus\.0\.omega: no helix"):
        load_scenario(t)


def test_overrides_parse_toml_values():
    t = apply_overrides(base_table(), ["stimulus.0.C=2.5", "rod.base.d3=[0, 1, 0]",
                                       'transport.model="closed-form"', "output.vtk=false"])
    assert t["stimulus"][0]["C"] == 2.5
    assert t["rod"]["base"]["d3"] == [0, 1, 0]
    assert t["output"]["vtk"] is False
    with pytest.raises(ScenarioError, match="stimulus.5"):
        apply_overrides(base_table(), ["stimulus.5.C=1"])
    with pytest.raises(ScenarioError, match="KEY=VALUE"):
        apply_overrides(base_table(), ["stimulus.0.C"])


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_loads_and_round_trips(name):
    sc = load_scenario(name)
    again = load_scenario(tomllib.loads(scenario_to_toml(sc)))
    assert scenario_to_toml(again) == scenario_to_toml(sc)


def test_resolved_scenario_reproduces_the_run(tmp_path):
    sc = load_scenario("fig8a-nutation", {"time.end": 0.5})
    first = simulate(sc, tmp_path / "a")
    second = simulate(load_scenario(tmp_path / "a" / "scenario.toml"), tmp_path / "b")
    assert np.array_equal(first.r, second.r)
    assert (tmp_path / "a" / "tip.csv").read_text() == (tmp_path / "b" / "tip.csv").read_text()


def test_unknown_preset_or_missing_file():
    with pytest.raises(ScenarioError, match="no scenario file or preset"):
        load_scenario("fig99")
    with pytest.raises(ScenarioError, match="no scenario file"):
        load_scenario("nothing/here.toml")


def test_invalid_toml(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("name = \n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(f)


def test_python_version_has_toml():
    assert sys.version_info >= (3, 10)


def _mesh_scenario(folder, mesh: str, scale: float = 1.0):
    """``folder/s.toml``: a small fem run on the section read from ``mesh``, and the disk
    section it names written as ``folder/sec.vtu`` (its coordinates times ``scale``)."""
    import meshio

    import tissue

    folder.mkdir(parents=True, exist_ok=True)
    s = tissue.disk(0.02, 0.005)
    meshio.write_points_cells(folder / "sec.vtu",
                              scale * np.column_stack([s.x1, s.x2, np.zeros(s.n_dofs)]),
                              [("triangle", s.mesh.t.T)])
    (folder / "s.toml").write_text(f"""name = "meshed"
[rod]
nodes = 11
[rod.section]
shape = "mesh"
mesh = "{mesh}"
[time]
end = 0.1
dt = 0.05
output_every = 0.05
[transport]
model = "fem"
[[stimulus]]
type = "gravitropism"
C = 1.0
""")
    return folder / "s.toml"


@pytest.mark.parametrize("scale", [1e-12, 1e15])
def test_a_mesh_beyond_the_range_of_lengths_is_refused(tmp_path, scale):
    """A section of inradius 2e-14 or largest coordinate 2e13 (a mesh in other units)
    leaves [1e-12, 1e12], the range of every length of a scenario: one line naming
    rod.section.mesh and what it spans, not a run."""
    from tropism import simulate

    path = _mesh_scenario(tmp_path, "sec.vtu", scale)
    with pytest.raises(ScenarioError) as info:
        simulate(load_scenario(path), tmp_path / "out")
    assert info.value.key == "rod.section.mesh" and "other units" in info.value.detail


def test_a_relative_mesh_is_read_next_to_its_scenario_file(tmp_path, monkeypatch):
    """rod.section.mesh = "sec.vtu" in sub/s.toml is sub/sec.vtu wherever the run starts;
    the run folder's scenario.toml names it by its absolute path, so running that file
    from another folder repeats the run (the same tip, to the last bit)."""
    from tropism.cli import main

    path = _mesh_scenario(tmp_path / "sub", "sec.vtu")
    monkeypatch.chdir(tmp_path)
    sc = load_scenario("sub/s.toml")
    assert sc.rod.section.mesh == str(tmp_path / "sub" / "sec.vtu")
    assert main(["run", "sub/s.toml", "-q", "-o", "a"]) == 0
    monkeypatch.chdir(path.parent)
    assert main(["run", "s.toml", "-q", "-o", str(tmp_path / "b")]) == 0
    written = tomllib.loads((tmp_path / "b" / "scenario.toml").read_text())
    assert written["rod"]["section"]["mesh"] == str(tmp_path / "sub" / "sec.vtu")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(tmp_path / "b" / "scenario.toml"), "-q", "-o", "c"]) == 0
    tips = [np.loadtxt(d / "tip.csv", delimiter=",", skiprows=1)
            for d in (tmp_path / "a", tmp_path / "b", elsewhere / "c")]
    assert np.array_equal(tips[0], tips[1]) and np.array_equal(tips[1], tips[2])


def test_a_relative_mesh_from_a_table_or_set_is_read_from_the_current_folder(tmp_path,
                                                                            monkeypatch):
    """A table (or a preset) has no folder of its own, and a --set is typed where the
    command runs: their relative mesh is the current folder's, made absolute."""
    path = _mesh_scenario(tmp_path / "sub", "sec.vtu")
    monkeypatch.chdir(tmp_path)
    table = tomllib.loads(path.read_text())
    table["rod"]["section"]["mesh"] = "sub/sec.vtu"
    want = str(tmp_path / "sub" / "sec.vtu")
    assert load_scenario(table).rod.section.mesh == want
    other = _mesh_scenario(tmp_path / "other", "nowhere.vtu")
    assert load_scenario(other, {"rod.section.mesh": "sub/sec.vtu"}).rod.section.mesh == want
    with pytest.raises(ScenarioError) as err:
        simulate(load_scenario(other))
    assert err.value.key == "rod.section.mesh"
    assert str(tmp_path / "other" / "nowhere.vtu") in err.value.detail


def test_set_indexes_a_vector_left_to_its_default():
    """An index into a vector the file does not spell out sets that entry of the default
    (rod.initial_curvature, rod.base.position: the spec's) or of the value resolved from
    the other keys (a pole's axis: against gravity), the other entries kept; the same as
    setting the whole vector."""
    sc = load_scenario("fig5-Q1-C2.5", ["rod.initial_curvature.1=0.5"])
    assert sc.rod.initial_curvature == (0.0, 0.5)
    assert sc == load_scenario("fig5-Q1-C2.5", {"rod.initial_curvature": [0.0, 0.5]})
    t = apply_overrides(base_table(), {"rod.base.position.2": 0.3, "rod.length": 2.0})
    assert t["rod"] == {"base": {"position": [0.0, 0.0, 0.3]}, "length": 2.0}
    assert load_scenario(t).rod.base.position == (0.0, 0.0, 0.3)
    # two entries of one default vector: the second sets into the list the first made
    sc = load_scenario("fig5-Q1-C2.5", {"rod.initial_curvature.0": 0.2,
                                        "rod.initial_curvature.1": 0.5})
    assert sc.rod.initial_curvature == (0.2, 0.5)
    assert load_scenario("pole-dance").obstacle[0].axis == (0.0, 0.0, 1.0)
    sc = load_scenario("pole-dance", {"obstacle.0.axis.0": 0.1})
    assert sc.obstacle[0].axis == (0.1, 0.0, 1.0)


@pytest.mark.parametrize("override, key, words", [
    ("rod.initial_curvature.2=1", "rod.initial_curvature.2",
     "out of range: the list has 2 entries (0 to 1)"),
    ("stimulus.0.light.position.3=1", "stimulus.0.light.position.3",
     "out of range: the list has 3 entries (0 to 2)"),
    ("stimulus.0.light.direction.0=1", "stimulus.0.light.direction",
     "set the whole list"),
    ("stimulus.1.C=1", "stimulus.1", "out of range: the list has 1 entry (0)"),
    ("mechanics.poisson.0=1", "mechanics.poisson", "is a value, not a list"),
    ("time.end.0=1", "time.end", "is a value, not a table"),
    ("rod.colour.0=1", "rod.colour", "unknown key"),
    # a vector left to its default, with a part that is not an index (said "must be a
    # list, got {'x': 1}" of the whole key before)
    ("rod.initial_curvature.x=1", "rod.initial_curvature.x",
     "x is not a list index (the list has 2 entries)"),
])
def test_set_index_out_of_range_or_into_nothing_names_the_key(override, key, words):
    with pytest.raises(ScenarioError) as err:
        load_scenario("fig5-Q1-C2.5", [override])
    assert err.value.key == key and words in err.value.detail, err.value


def test_a_resolved_fem_scenario_on_an_ellipse_loads_again():
    """On an ellipse wider than rod.radius, the default ring r0 (half of min(a, b)) was
    written to scenario.toml and refused when read back ("must lie inside the section
    (< rod.radius)"): plot, export and rerun of a finished run exited 2. r0 is now checked
    against the section's own inradius, on both reads."""
    for a, b in ((0.05, 0.045), (1e-6, 1e-6)):
        sc = load_scenario("fig4-s2-C1", {"transport.model": "fem", "rod.section": {
            "shape": "ellipse", "a": a, "b": b}})
        assert sc.stimulus[0].r0 == 0.5 * min(a, b)
        again = load_scenario(tomllib.loads(scenario_to_toml(sc)))
        assert again == sc
    with pytest.raises(ScenarioError, match=r"inradius min\(a, b\) = 0\.045"):
        load_scenario("fig4-s2-C1", {"transport.model": "fem", "stimulus.0.r0": 0.046,
                                     "rod.section": {"shape": "ellipse", "a": 0.05,
                                                     "b": 0.045}})


def test_an_ellipses_semi_axes_on_another_section_are_refused():
    """rod.section = {shape = "disk", a = 0.05} ran a disk of rod.radius, the a ignored
    without a word (tropism section --shape disk --a refused it already)."""
    for shape, extra in (("disk", {}), ("mesh", {"mesh": "x.vtu"})):
        for k in ("a", "b"):
            with pytest.raises(ScenarioError) as info:
                load_scenario("fig4-s2-C1", {"rod.section": {"shape": shape, k: 0.05, **extra}})
            assert info.value.key == f"rod.section.{k}" and "ellipse" in info.value.detail
