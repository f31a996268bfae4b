"""Hostile input, one case per class the fuzzing pass found: each is refused with one
line naming the key (or the file), or runs to finite outputs, or stops with one line
naming the time, the quantity and the likely cause. (The generated cases are in
tests/test_fuzz.py.)"""

import pytest

from coupling import ScenarioError
from tropism import load_scenario
from tropism._scenario_io import apply_overrides, tomllib


def base_table():
    return {
        "name": "t",
        "rod": {"nodes": 11},
        "time": {"end": 0.1, "dt": 0.01},
        "stimulus": [{"type": "phototropism", "C": 1.0, "U": 1.0,
                      "light": {"position": [1.0, 1.0, 0.0]}}],
    }


def refused(source, overrides=None) -> ScenarioError:
    """The refusal of a scenario, checked to be one line naming a non-empty key."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(source, overrides)
    err = info.value
    msg = str(err)
    assert err.key and msg.startswith(err.key), msg
    assert "\n" not in msg and "\r" not in msg and msg.isprintable(), msg
    return err


# -- the file itself ---------------------------------------------------------------------

def test_a_file_that_is_not_utf8_is_named(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes('name = "tige\xe9"\n'.encode("latin-1"))
    err = refused(f)
    assert err.key == str(f) and "not UTF-8" in err.detail and "0xe9" in err.detail


def test_random_bytes_and_a_binary_file(tmp_path, rng):
    f = tmp_path / "noise.toml"
    f.write_bytes(bytes(rng.integers(128, 256, 200, dtype=int).tolist()))
    assert "not UTF-8" in refused(f).detail
    g = tmp_path / "nul.toml"
    g.write_bytes(b'name = "a\x00b"\n')  # UTF-8, but a NUL is not TOML
    assert "not valid TOML" in refused(g).detail


def test_deep_nesting_in_a_file_and_in_a_table(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text("name = " + "[" * 5000 + "]" * 5000 + "\n")
    assert "nested too deeply" in refused(f).detail
    deep = 1.0
    for _ in range(2000):
        deep = [deep]
    t = base_table()
    t["rod"]["length"] = deep
    assert "nested deeper" in refused(t).detail


def test_a_directory_is_not_a_scenario(tmp_path):
    d = tmp_path / "folder.toml"
    d.mkdir()
    assert "is a directory" in refused(d).detail
    assert "is a directory" in refused(tmp_path).detail


def test_missing_file_and_preset_are_named(tmp_path):
    assert refused(tmp_path / "none.toml").key == str(tmp_path / "none.toml")
    err = refused("fig5-Q1-C25")
    assert err.key == "fig5-Q1-C25" and "did you mean 'fig5-Q1-C2.5'" in err.detail


# -- keys and text -----------------------------------------------------------------------

@pytest.mark.parametrize("key,shown", [
    ("", '""'),
    ("a\nb", '"a\\nb"'),
    ("tab\there", '"tab\\there"'),
    ("\x1b[31mred", '"\\u001b[31mred"'),
    ("a.b", '"a.b"'),
    ("🌱", '"🌱"'),
])
def test_unknown_keys_are_shown_as_toml_writes_them(key, shown):
    """An unknown key is named as a TOML key: quoted and escaped when not bare, so that
    the empty key names something and a newline cannot split the message."""
    t = base_table()
    t["rod"][key] = 1
    err = refused(t)
    assert err.key == f"rod.{shown}", err.key
    assert "unknown key" in err.detail


def test_control_characters_in_messages_are_escaped():
    t = base_table()
    t["time"]["scheme"] = "heun\nrk4\x07"
    err = refused(t)
    assert err.key == "time.scheme" and "\\n" in err.detail


def test_unicode_names_round_trip():
    from tropism import scenario_to_toml

    for name in ("stem 🌱", "tab\tand\nnewline", "nul\x00", "\u2028sep", "é" * 300):
        sc = load_scenario(base_table(), {"name": name})
        again = load_scenario(tomllib.loads(scenario_to_toml(sc)))
        assert again == sc and again.name == name


def test_a_lone_surrogate_is_refused():
    err = refused(base_table(), {"name": "a\ud800b"})
    assert err.key == "name" and "Unicode" in err.detail


def test_long_values_are_shortened_in_messages():
    err = refused(base_table(), {"time.scheme": "x" * 10_000})
    assert len(str(err)) < 200


# -- overrides of the wrong shape --------------------------------------------------------

@pytest.mark.parametrize("overrides,key", [
    (["stimulus=3"], "stimulus"),
    (["rod=[1]"], "rod"),
    (["stimulus=3", "stimulus.0.C=1"], "stimulus"),
    (["stimulus.0.C.y=1"], "stimulus.0.C"),
    (["stimulus.0.light.position.x=1"], "stimulus.0.light.position.x"),
    (["stimulus.0.light.position.7=1"], "stimulus.0.light.position.7"),
    (["name.x=1"], "name"),
    (["stimulus.0=1"], "stimulus.0"),
    (["stimulus.\u00b2.C=1"], 'stimulus."\u00b2"'),
    (["stimulus.-1.C=1"], "stimulus.-1"),
    (["stimulus.0.type=[1]"], "stimulus.0.type"),
    (["stimulus.0.type={a=1}"], "stimulus.0.type"),
    (["time.scheme=[1]"], "time.scheme"),
    (["transport.fem=[[1]]"], "transport.fem[0]"),
    (["rod..x=1"], 'rod.""'),
    (["=1"], '""'),
    (["rod.nodes"], "rod.nodes"),
])
def test_overrides_of_the_wrong_shape_are_refused(overrides, key):
    err = refused(base_table(), overrides)
    assert err.key == key, str(err)


def test_a_swapped_stimulus_type_names_the_stray_key():
    """``stimulus.0.type=nutation`` on a phototropism keeps its light: refused."""
    err = refused(base_table(), ["stimulus.0.type=nutation"])
    assert err.key == "stimulus.0.light" and "unknown key" in err.detail


def test_an_entry_of_a_vector_can_be_set():
    sc = load_scenario("fig5-Q1-C2.5", ["rod.base.position.2=0.5"])
    assert sc.rod.base.position == (0.0, 0.0, 0.5)


def test_override_values_are_copied():
    value = [1.0, 2.0, 3.0]
    t = apply_overrides(base_table(), {"rod.base.position": value})
    t["rod"]["base"]["position"].append(4.0)
    assert value == [1.0, 2.0, 3.0]


def test_overrides_must_be_key_value_strings():
    assert refused(base_table(), [3]).key == "3"
    assert refused(base_table(), "time.end=1").key == "overrides"


# -- numbers -----------------------------------------------------------------------------

@pytest.mark.parametrize("value", [10**400, -(10**400)])
def test_an_integer_beyond_the_float_range(value):
    err = refused(base_table(), {"rod.length": value})
    assert err.key == "rod.length" and "finite" in err.detail


@pytest.mark.parametrize("value", [float("nan"), float("inf"), 1e300 * 1e10])
def test_a_non_finite_integer_field(value):
    err = refused(base_table(), {"rod.nodes": value})
    assert err.key == "rod.nodes" and "integer" in err.detail
