"""taxi-demo over real DDS: three nodes, one executor, a private domain."""

import json

import pytest

pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from taxi_planner.ros.demo import main  # noqa: E402


def test_demo_json_summary(tmp_path, capsys):
    out = tmp_path / "demo.json"
    assert main(["--route", "reference", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    planned, executed = doc["planned"], doc["executed"]
    assert executed["travel_time_s"] == pytest.approx(planned["travel_time_s"], rel=0.02)
    assert executed["fuel_kg"] == pytest.approx(planned["fuel_kg"], rel=0.03)
    assert executed["final_position_error_m"] < 5.0
    assert executed["max_cross_track_error_m"] < 1.5
    assert set(executed["max_motor_temperature_c"]) == {"left", "right"}
    assert "planned" in capsys.readouterr().out


def test_demo_bad_route_exits_2(capsys):
    assert main(["--route", "missing.csv"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: missing.csv") and "Traceback" not in err
