from pathlib import Path

import pytest

from taxi_planner.errors import InputError
from taxi_planner.params import Params, load_params, params_from_dict

CONFIG = Path(__file__).resolve().parents[1] / "config" / "taxi_planner.yaml"


def test_config_file_equals_builtin_defaults():
    assert load_params(CONFIG) == Params()


def test_yaml_keys_are_the_json_contract():
    d = Params().to_dict()
    assert set(d) == {"aircraft", "motor", "apu", "planner", "solver"}
    assert {"half_track", "main_gear_x", "nose_gear_x", "nose_force_max"} <= set(d["aircraft"])
    assert {"power_slope", "power_knee", "heat_coefficient"} <= set(d["motor"])
    assert {"gap_tolerance_abs", "gap_tolerance_rel", "feasibility_tolerance", "max_iterations",
            "time_limit_s"} <= set(d["solver"])


@pytest.mark.parametrize("section,key,value,needle", [
    ("aircraft", "mass", 0.0, "aircraft.mass"),
    ("aircraft", "mass", -5.0, "aircraft.mass"),
    ("motor", "torque_max", float("nan"), "motor.torque_max"),
    ("planner", "epsilon", 1.5, "planner.epsilon"),
    ("planner", "heat_limit", -1.0, "planner.heat_limit"),
    ("planner", "cornering_model", "magic", "planner.cornering_model"),
    ("apu", "idle_fuel_flow", "lots", "apu.idle_fuel_flow"),
])
def test_impossible_values_name_the_key(section, key, value, needle):
    with pytest.raises(InputError, match=needle.replace(".", r"\.")):
        params_from_dict({section: {key: value}})


def test_unknown_key_and_section_are_errors():
    with pytest.raises(InputError, match="aircraft.wingspan"):
        params_from_dict({"aircraft": {"wingspan": 34.0}})
    with pytest.raises(InputError, match="engines"):
        params_from_dict({"engines": {}})


def test_cross_checks():
    with pytest.raises(InputError, match="ds_curve"):
        params_from_dict({"planner": {"ds_curve": 30.0}})
    with pytest.raises(InputError, match="start_speed"):
        params_from_dict({"planner": {"start_speed": 20.0}})


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="missing.yaml"):
        load_params(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("taxi_planner: [unclosed")
    with pytest.raises(InputError, match="bad.yaml.*line"):
        load_params(bad)
    flat = tmp_path / "flat.yaml"
    flat.write_text("aircraft:\n  mass: 1.0\n")
    with pytest.raises(InputError, match="ros__parameters"):
        load_params(flat)
    given = tmp_path / "given.yaml"
    given.write_text("taxi_planner:\n  ros__parameters:\n    aircraft:\n      mass: 70000\n")
    assert load_params(given).aircraft.mass == 70000.0
