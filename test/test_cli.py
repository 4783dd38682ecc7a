import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import shared_file

from taxi_planner.apps.cli import main


def run_cli(*args):
    proc = subprocess.run([sys.executable, "-m", "taxi_planner.apps.cli", *args],
                          capture_output=True, text=True, timeout=300)
    return proc.returncode, proc.stdout, proc.stderr


def test_plan_reference_json_contract(tmp_path, capsys):
    out = tmp_path / "plan.json"
    png = tmp_path / "plan.png"
    csv_out = tmp_path / "plan.csv"
    assert main(["plan", "reference", "--json", str(out), "--plot", str(png),
                 "--csv", str(csv_out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["status"] == "optimal" and doc["cornering_model"] == "sideslip"
    assert set(doc["objective"]) == {"epsilon", "heat_limit"}
    assert {"travel_time_s", "fuel_kg", "fuel_idle_kg", "fuel_drive_kg", "heat_left",
            "heat_right", "max_motor_power_w", "max_speed_mps", "solve_time_s", "wall_time_s",
            "prepare_time_s", "build_time_s", "solver_status", "n_points"} <= set(doc["summary"])
    s = doc["summary"]  # the timings add up: their sum is the wall time, less verification
    assert 0 < s["prepare_time_s"] + s["build_time_s"] + s["solve_time_s"] <= s["wall_time_s"]
    assert s["objective_change"] <= 1e-4  # the sequential loop settled (SEQ_TOL)
    assert set(doc["parameters"]) == {"aircraft", "motor", "apu", "planner", "solver"}
    assert set(doc["grid"]) == {"s", "x", "y", "heading", "curvature", "curvature_rate",
                                "speed_limit"}
    assert {"t", "v", "a", "torque_left", "torque_right", "nose_gear_force", "steering_angle",
            "main_gear_force_left", "main_gear_force_right", "sideslip"} == set(doc["solution"])
    assert max(abs(b) for b in doc["solution"]["sideslip"]) > 0
    n = doc["summary"]["n_points"]
    assert all(len(v) == n for v in doc["solution"].values())
    assert png.stat().st_size > 10000
    assert csv_out.read_text().splitlines()[0].startswith("s,x,y")
    assert "travel time" in capsys.readouterr().out


@pytest.mark.parametrize("args,needle", [
    (["plan", "nowhere.csv"], "nowhere.csv"),
    (["plan", "route.txt"], "unknown route format"),
    (["plan", "reference", "--epsilon", "2"], "epsilon"),
    (["plan", "reference", "--heat-limit", "-3"], "heat_limit"),
    (["plan", "reference", "--config", "missing.yaml"], "missing.yaml"),
    (["plan", "reference", "--cornering-model", "magic"], "cornering-model"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_exits_2_with_one_line(args, needle, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and needle in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_csv_names_line(tmp_path):
    f = tmp_path / "r.csv"
    f.write_text("x,y\n0,0\n10,abc\n")
    code, _, err = run_cli("plan", str(f))
    assert code == 2 and "line 3" in err and "Traceback" not in err
    f.write_text("x,y\n0,0\n10,0\n20,nan\n")
    code, _, err = run_cli("plan", str(f))
    assert code == 2 and "pose 2" in err


def test_bad_geojson(tmp_path):
    f = tmp_path / "r.geojson"
    f.write_text('{"type": "Point", "coordinates": [0, 0]}')
    code, _, err = run_cli("plan", str(f))
    assert code == 2 and "LineString" in err
    f.write_text("{nope")
    code, _, err = run_cli("plan", str(f))
    assert code == 2 and "invalid JSON" in err


def test_infeasible_exits_3_with_diagnosis(tmp_path):
    th = np.linspace(0, np.pi / 2, 60)
    x = np.concatenate([np.linspace(-100, -2, 30), 60 * np.sin(th)])
    y = np.concatenate([np.zeros(30), 60 * (1 - np.cos(th))])
    f = tmp_path / "tight.csv"
    f.write_text("x,y\n" + "\n".join(f"{a},{b}" for a, b in zip(x, y)))
    code, _, err = run_cli("plan", str(f), "--cornering-model", "paper")
    assert code == 3
    assert err.startswith("error: infeasible: turn at s = ") and "R = " in err


def test_real_route_geojson_projects_to_its_length():
    path = shared_file("routes", "EGPH_r1.geojson")
    from taxi_planner.route.load import load_route

    route = load_route(str(path))
    length = np.sum(np.hypot(np.diff(route.x), np.diff(route.y)))
    # independent: WGS-84 meridian / prime-vertical radii at each segment's mid latitude
    lon, lat = np.radians(np.array(json.loads(path.read_text())["features"][0]["geometry"]
                                   ["coordinates"])).T
    e2, a0 = 6.69437999014e-3, 6378137.0
    mid = 0.5 * (lat[1:] + lat[:-1])
    w = 1 - e2 * np.sin(mid) ** 2
    seg = np.hypot(np.diff(lat) * a0 * (1 - e2) / w**1.5, np.diff(lon) * a0 / np.sqrt(w)
                   * np.cos(mid))
    assert length == pytest.approx(seg.sum(), rel=1e-6)
    # the file's length_m (1322.8) is a spherical haversine, 0.3 % shorter at 56 N
    assert length == pytest.approx(1322.8, rel=5e-3)


@pytest.fixture(scope="module")
def table2_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("table2") / "t2.json"
    code, stdout, _ = run_cli("table2", "--json", str(out))
    assert code == 0
    return {r["name"]: r for r in json.loads(out.read_text())["rows"]}, stdout


def test_table2_calibration_regression(table2_run):
    """A regression test, not a prediction: T (time and fuel) and HT (time) are the numbers
    the reference route, mu_R and the heat budget were fitted to (README "Calibration").
    It fails when a change moves the calibrated setups. T's time has 1.5e-3: the fit was
    made with trapezoidal collocation (+0.07 %); the staggered scheme holds each torque within
    the power line at both ends of its interval, which costs T +0.05 % more on the 20 m
    straight intervals (+0.12 %, a first-order grid effect, see the TOPP-RA checks)."""
    rows, stdout = table2_run
    assert list(rows) == ["T", "C", "HT", "HC"]
    assert rows["T"]["travel_time_s"] == pytest.approx(621.3, rel=1.5e-3)
    assert rows["T"]["fuel_kg"] == pytest.approx(17.9, rel=5e-3)
    assert rows["HT"]["travel_time_s"] == pytest.approx(654.3, rel=1e-3)
    assert all(r["status"] == "optimal" for r in rows.values())
    assert "626.1" in stdout


def test_table2_predictions(table2_run):
    """C and HC are predictions (nothing was fitted to them): within 5 % of the paper's
    time and fuel, the paper's ordering, and idle fuel the larger part (Fig. 6)."""
    rows, _ = table2_run
    for name in ("C", "HC"):
        r = rows[name]
        assert r["travel_time_s"] == pytest.approx(r["paper_travel_time_s"], rel=0.05)
        assert r["fuel_kg"] == pytest.approx(r["paper_fuel_kg"], rel=0.05)
    assert rows["C"]["fuel_kg"] < rows["T"]["fuel_kg"]
    assert rows["HC"]["fuel_kg"] < rows["HT"]["fuel_kg"]
    assert rows["T"]["travel_time_s"] < rows["C"]["travel_time_s"]
    assert rows["HT"]["travel_time_s"] < rows["HC"]["travel_time_s"]
    for r in rows.values():
        idle = 0.02 * r["travel_time_s"]
        assert idle > 2 * (r["fuel_kg"] - idle)
