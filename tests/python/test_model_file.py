"""Model files: TOML ⇄ dict ⇄ Arm, presets, and the promised error messages."""

from __future__ import annotations

import math
import pickle
import tomllib

import numpy as np
import pytest

import flexarm
from flexarm import model_file as mf
from flexarm.presets import list_presets, preset_path

BASE = """
name = "test-arm"
gravity = [0.0, -9.81]

[[links]]
length = 0.5
mass_per_length = 0.2
flexural_rigidity = 1.0
modes = 2
damping_ratio = [0.01, 0.02]

[[links]]
length = 0.4
modes = 1
tip_mass = 0.3
section = { width = 0.04, depth = 0.02, youngs_modulus = 200e9, density = 7800.0 }

[[hubs]]
inertia = 0.1

[[hubs]]
mass = 1.0
inertia = 0.1
friction = 0.05

[payload]
mass = 0.1
inertia = 0.0005

[[torques]]
type = "bang-bang"
amplitude = 0.5
switch_time = 0.5
end_time = 1.0

[[torques]]
type = "joint-pd"
kp = 2.0
kd = 0.1
feedforward = { type = "sine", amplitude = 0.1, frequency_hz = 2.0 }

[simulation]
t_end = 1.5
dt = 0.001
method = "rk4"
"""


def write(tmp_path, text, name="arm.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_presets_listed_and_load():
    names = list_presets()
    assert {"deluca-siciliano-1991", "steel-two-link"} <= set(names)
    assert any(flexarm.load_model(n).arm.n_links == 3 for n in names)
    for n in names:
        model = flexarm.load_model(n)
        assert model.name == n
        assert preset_path(n).suffix == ".toml"
        assert model.arm.dof == model.arm.n_links + sum(model.arm.mode_count(i) for i in range(model.arm.n_links)) \
            + model.arm.n_elastic


def test_deluca_siciliano_parameters():
    arm = flexarm.load_model("deluca-siciliano-1991").arm
    assert arm.n_links == 2
    for link in arm.links:
        assert (link.length, link.mass_per_length, link.flexural_rigidity, link.modes) == (0.5, 0.2, 1.0, 2)
    assert [h.inertia for h in arm.hubs] == [0.1, 0.1]
    assert arm.hubs[1].mass == 1.0
    assert (arm.payload.mass, arm.payload.inertia) == (0.1, 0.0005)
    assert np.all(arm.gravity == 0.0)


def test_steel_two_link_section_goes_through_link_rectangular():
    arm = flexarm.load_model("steel-two-link").arm
    ref = flexarm.Link.rectangular(0.3, 0.04, 0.02, 200e9, 7800.0, 2)
    assert arm.links[0].mass_per_length == pytest.approx(ref.mass_per_length)
    assert arm.links[0].flexural_rigidity == pytest.approx(ref.flexural_rigidity)
    assert arm.links[0].mass_per_length == pytest.approx(7800 * 0.04 * 0.02)
    assert arm.links[1].length == 0.4
    assert arm.payload.mass == 1.0


def test_file_fields_reach_the_arm(tmp_path):
    model = flexarm.load_model(write(tmp_path, BASE))
    arm = model.arm
    assert model.name == "test-arm"
    assert list(arm.links[0].damping_ratio) == [0.01, 0.02]
    assert arm.links[1].tip_mass == 0.3 and arm.links[1].tip_inertia is None
    assert arm.modes(1).tip_mass == 0.3  # the override is what the mode shapes see
    assert arm.hubs[1].friction == 0.05
    assert list(arm.gravity) == [0.0, -9.81]
    assert model.simulation == {"t_end": 1.5, "dt": 0.001, "method": "rk4"}
    assert [t["type"] for t in model.torques] == ["bang-bang", "joint-pd"]
    assert model.torques[1]["feedforward"]["type"] == "sine"
    assert model.torques[0]["start_time"] == 0.0  # default filled in


def test_dict_and_toml_round_trip(tmp_path):
    arm = flexarm.load_model(write(tmp_path, BASE)).arm
    d = arm.to_dict()
    again = flexarm.Arm.from_dict(d)
    assert again.to_dict() == d
    text = arm.to_toml(tmp_path / "out.toml")
    assert tomllib.loads(text) == d
    back = flexarm.Arm.from_toml(tmp_path / "out.toml")
    assert back.to_dict() == d
    np.testing.assert_array_equal(back.natural_frequencies(), arm.natural_frequencies())
    assert pickle.loads(pickle.dumps(back)).to_dict() == d


def test_model_round_trip_keeps_torques_and_simulation(tmp_path):
    model = flexarm.load_model(write(tmp_path, BASE))
    text = model.to_toml(tmp_path / "copy.toml")
    again = flexarm.load_model(tmp_path / "copy.toml")
    assert again.data == model.data
    assert "[[torques]]" in text and "[simulation]" in text


def test_dumps_toml_values():
    d = {"s": 'a "q" \\ \n', "b": True, "i": 3, "f": 1e-5, "big": 2e11, "neg": -0.0,
         "arr": [1.0, 2.5], "t": {"x": 1.0, "sub": {"y": [1, 2]}}, "tables": [{"a": 1}, {"a": 2.0}],
         "odd key": 1.0, "inf": math.inf}
    assert tomllib.loads(mf.dumps_toml(d)) == d


def test_parse_torque_option():
    assert mf.parse_torque_option("bang-bang:amplitude=0.1,switch_time=0.5,end_time=1") == {
        "type": "bang-bang", "amplitude": 0.1, "switch_time": 0.5, "end_time": 1.0, "start_time": 0.0}
    assert mf.parse_torque_option("table:times=[0,1],values=[0,0.2]")["values"] == [0.0, 0.2]
    assert mf.parse_torque_option('{type="constant", value=0.3}') == {"type": "constant", "value": 0.3}
    with pytest.raises(mf.ModelFileError, match=r"torques\[0\]\.amplitude: missing"):
        mf.parse_torque_option("step")
    with pytest.raises(mf.ModelFileError, match="cannot parse"):
        mf.parse_torque_option("step:amplitude=")


BAD = [
    # (edit of BASE, key in the message, expectation in the message)
    (("flexural_rigidity = 1.0", "flexural_rigidity = -1.0"), r"links\[0\]\.flexural_rigidity", "positive number"),
    (("flexural_rigidity = 1.0", 'flexural_rigidity = "stiff"'), r"links\[0\]\.flexural_rigidity", "got a string"),
    (("flexural_rigidity = 1.0", ""), r"links\[0\]\.flexural_rigidity: missing", "section"),
    (("length = 0.4", "length = 0.0"), r"links\[1\]\.length", "positive number \\[m\\]"),
    (("length = 0.4", "lenght = 0.4"), r"links\[1\]\.lenght: unknown key", "one of length"),
    (("modes = 1", "modes = 1.5"), r"links\[1\]\.modes", "whole number"),
    (("modes = 1", "modes = -1"), r"links\[1\]\.modes", "whole number"),
    (("damping_ratio = [0.01, 0.02]", "damping_ratio = [0.1, 0.2, 0.3]"), r"links\[0\]\.damping_ratio",
     "modes = 2 values"),
    (("damping_ratio = [0.01, 0.02]", "damping_ratio = [0.01, -0.02]"), r"links\[0\]\.damping_ratio\[1\]", ">= 0"),
    (("mass = 1.0", "mass = -1.0"), r"hubs\[1\]\.mass", ">= 0"),
    (("friction = 0.05", "friction = true"), r"hubs\[1\]\.friction", "a boolean"),
    (("[payload]", "[payload]\ncolour = 1"), r"payload\.colour: unknown key", "one of mass"),
    (("gravity = [0.0, -9.81]", "gravity = [0.0]"), "gravity", "2 numbers"),
    (('name = "test-arm"', 'name = "test-arm"\nlinkz = 1'), "linkz: unknown key", "one of name"),
    (("t_end = 1.5", "t_end = -1.5"), r"simulation\.t_end", "positive"),
    (('type = "bang-bang"', 'type = "bang"'), r"torques\[0\]\.type", "one of constant"),
    (("switch_time = 0.5", "switch_time = 2.0"), r"torques\[0\]\.switch_time", "start_time <= switch_time"),
    (("kp = 2.0", "kq = 2.0"), r"torques\[1\]\.kq: unknown parameter", "one of kp"),
    (('feedforward = { type = "sine"', 'feedforward = { type = "joint-pd"'), r"torques\[1\]\.feedforward\.type",
     "one of constant"),
]


@pytest.mark.parametrize("edit,key,expected", BAD, ids=[b[1] for b in BAD])
def test_malformed_files_name_file_key_and_expectation(tmp_path, edit, key, expected):
    old, new = edit
    assert old in BASE
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(mf.ModelFileError, match=key) as info:
        flexarm.load_model(path)
    msg = str(info.value)
    assert msg.startswith(str(path) + ": ")
    assert "\n" not in msg
    assert expected.replace("\\", "") in msg.replace("\\", "") or pytest.fail(msg)
    assert isinstance(info.value, ValueError)


def test_structural_errors(tmp_path):
    cases = {
        "gravity = [0.0, 0.0]\n": "links: missing",
        "links = []\n": "links: got an empty array",
        BASE.replace("[[hubs]]\nmass = 1.0", "[[hubsx]]\nmass = 1.0"): "hubsx: unknown key",
        BASE.split("[[torques]]")[0] + '[[torques]]\ntype = "constant"\nvalue = 1.0\n': "torques: got 1 tables for 2 joints",
        "this is = = not toml": "not valid TOML",
    }
    for i, (text, needle) in enumerate(cases.items()):
        path = write(tmp_path, text, f"bad{i}.toml")
        with pytest.raises(mf.ModelFileError) as info:
            flexarm.load_model(path)
        assert str(info.value).startswith(str(path)), info.value
        assert needle in str(info.value), info.value


def test_unknown_model_names_the_presets():
    with pytest.raises(mf.ModelFileError, match="deluca-siciliano-1991"):
        flexarm.load_model("no-such-arm")
    with pytest.raises(ValueError, match="preset"):
        preset_path("no-such-arm")


def test_dict_errors_use_source_name():
    with pytest.raises(mf.ModelFileError, match=r"^<dict>: links\[0\]\.length"):
        flexarm.Arm.from_dict({"links": [{"length": "1", "mass_per_length": 1.0, "flexural_rigidity": 1.0}]})


def test_make_torques_builds_simulation_inputs():
    if not hasattr(flexarm, "BangBang"):
        pytest.skip("flexarm.BangBang (simulation module) not built yet")
    model = flexarm.load_model("deluca-siciliano-1991")
    torques = model.make_torques()
    assert len(torques) == model.arm.n_links


# [simulation] goes through the one settings object's checks: every value the settings object refuses
# is refused by the model file, naming simulation.<field>, with the settings object's own expectation.
SIMULATION_BAD = [
    ("rho_inf", 1.5, "rho_inf = 1.5"),
    ("method", '"leapfrog"', 'method = "leapfrog"'),
    ("record_every", 0, "record_every = 0"),
    ("tolerance", 1e-12, "tolerance = 1e-12"),
    ("tangent", '"newton"', 'tangent = "newton"'),
]


@pytest.mark.parametrize("field,value,line", SIMULATION_BAD, ids=[b[0] for b in SIMULATION_BAD])
def test_simulation_table_goes_through_the_settings_check(tmp_path, field, value, line):
    options = flexarm.SimulationOptions()
    with pytest.raises(ValueError) as core:  # the settings object's own verdict on the value
        setattr(options, field, tomllib.loads(line)[field])
        options.check()
    expected = str(core.value).split("is invalid: expected ", 1)[1]
    if field == "tolerance":  # the settings object's "or 0 for a fixed dt" is, in a model file, dt
        expected = expected.replace("), or 0 for a fixed dt", "; for a fixed step give dt instead)")
    text = BASE.replace("dt = 0.001\n", "") if field == "tolerance" else BASE
    path = write(tmp_path, text.replace('method = "rk4"', line if field == "method" else f'method = "rk4"\n{line}'))
    with pytest.raises(mf.ModelFileError) as info:
        flexarm.load_model(path)
    assert info.value.key == f"simulation.{field}", info.value
    assert info.value.expected == expected
    assert str(info.value).startswith(str(path) + ": simulation." + field)


def test_a_zero_or_too_large_tolerance_names_the_same_range_and_dt(tmp_path):
    # tolerance = 0 said "a positive number" and tolerance = 2 "... or 0 for a fixed dt"
    for value in ("0", "2"):
        path = write(tmp_path, BASE.replace("dt = 0.001\n", f"tolerance = {value}\n"))
        with pytest.raises(mf.ModelFileError) as info:
            flexarm.load_model(path)
        assert info.value.key == "simulation.tolerance"
        assert "[1e-8, 1)" in info.value.expected and "give dt instead" in info.value.expected
        assert "or 0 for a fixed dt" not in info.value.expected


def test_simulation_table_accepts_what_the_settings_accept(tmp_path):
    text = BASE.replace('method = "rk4"', 'method = "generalized_alpha"\nrho_inf = 1.0\nrecord_every = 3\n'
                        'tangent = "modified"')
    model = flexarm.load_model(write(tmp_path, text))
    assert model.simulation == {"t_end": 1.5, "dt": 0.001, "method": "generalized_alpha", "rho_inf": 1.0,
                                "record_every": 3, "tangent": "modified"}
    tol = flexarm.load_model(write(tmp_path, BASE.replace("dt = 0.001\n", "tolerance = 1e-3\n").replace(
        'method = "rk4"', 'method = "auto"'), "tol.toml"))
    assert tol.simulation["tolerance"] == 1e-3 and tol.simulation["method"] == "auto"
