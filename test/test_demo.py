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


def test_demo_hold_without_replanning(tmp_path, capsys):
    """A 45 s hold at s = 600 m, no replanning: about 45 s late (plus braking and
    re-accelerating); the deadline is reported against the arrival on the simulated clock."""
    out = tmp_path / "demo.json"
    assert main(["--route", "reference", "--hold", "600:45", "--no-replan", "--arrive-by",
                 "560", "--time-scale", "200", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    planned, executed = doc["planned"], doc["executed"]
    late = executed["travel_time_s"] - planned["travel_time_s"]
    assert 45.0 <= late <= 70.0
    assert abs(executed["hold_stopped_at_m"] - 600.0) < 1.0
    assert executed["hold_released_s"] - executed["hold_started_s"] == pytest.approx(45.0,
                                                                                     abs=0.011)
    assert executed["plans"] == 1 and doc["replanning"] is False
    assert doc["deadline_s"] == 560.0
    # the run starts when the plan arrives: at most a few simulated seconds after the route
    assert 0.0 <= executed["arrival_s"] - executed["travel_time_s"] < 5.0
    assert executed["arrival_vs_deadline_s"] == pytest.approx(executed["arrival_s"] - 560.0)
    assert executed["final_position_error_m"] < 5.0
    text = capsys.readouterr().out
    assert "held at s = 600" in text and "deadline 560.0 s" in text


@pytest.mark.parametrize("args, message", [
    (["--hold", "600"], "error: --hold '600': expected S:SECONDS"),
    (["--hold", "600:-5"], "error: --hold: hold_duration = -5.0 must be a finite number >= 0 s"),
    (["--hold", "x:5"], "error: --hold 'x:5': expected S:SECONDS"),
    (["--derate", "10:1.5"], "error: --derate: derate_factor = 1.5 must be in (0, 1]"),
    (["--derate=-1:0.5"], "error: --derate: derate_time = -1.0 must be a finite number"),
    (["--resistive-force", "inf"], "error: --resistive-force: resistive_force = inf must be"),
    (["--arrive-by", "-3"], "error: --arrive-by = -3.0 must be a positive number"),
    (["--time-scale", "0"], "error: --time-scale = 0.0 must be positive"),
])
def test_demo_bad_options_exit_2(args, message, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1
