"""Real airport routes (../shared/data): planning with the sideslip model, the closed loop,
and the comparison with a recorded ADS-B track."""

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED, shared_file

from taxi_planner.apps.cli import main
from taxi_planner.model import vehicle as model
from taxi_planner.model.flyability import reversals, step_rates
from taxi_planner.params import Params
from taxi_planner.plan import plan_route, resample
from taxi_planner.route.load import load_route
from taxi_planner.route.prepare import prepare_route
from taxi_planner.sim.tracking import MockAircraft, Reference, run_closed_loop

ROOT = Path(__file__).resolve().parents[1]
ROUTES = ["EGPH_longest", "EGPH_r1", "EGPH_r2", "YSSY_longest", "YSSY_r1", "YSSY_r2"]


@pytest.fixture(scope="module")
def plans():
    out = {}
    for name in ROUTES:
        route = load_route(str(shared_file("routes", f"{name}.geojson")))
        out[name] = (route, plan_route(route, Params()))
    return out


@pytest.mark.parametrize("name", ROUTES)
def test_every_shared_route_plans_optimal(plans, name):
    route, plan = plans[name]
    s = plan.summary
    assert plan.cornering_model == "sideslip"
    assert s["smoothing_max_deviation_m"] <= 5.0 + 1e-2
    assert s["min_fillet_radius_m"] >= Params().planner.min_turn_radius
    assert s["objective_change"] <= 1e-4 and s["iterations"] < 40  # converged, verified
    assert s["max_motor_power_w"] <= Params().motor.power_max * (1 + 1e-4)
    assert np.abs(plan.nose_gear_force).max() <= Params().aircraft.nose_force_max * (1 + 1e-5)
    assert np.all(plan.v <= plan.grid.speed_limit * (1 + 1e-5))
    # corners of 90 deg and more are driven at 10 kt or less
    assert plan.v[np.abs(plan.grid.curvature) > 1 / 30].max() <= 5.14 + 1e-3
    assert np.abs(plan.sideslip).max() > 0.01  # the sideslip model does use sideslip


@pytest.mark.parametrize("name", ROUTES)
def test_every_shared_route_is_within_the_flyability_limits(plans, name):
    """Recomputed from the plan's own arrays: motor temperature by the exact recursion of
    eq. (13) for the held torques, steering angle by eq. (4) per interval, steering rate and
    jerk between intervals."""
    _, plan = plans[name]
    p = plan.params
    ac, mo = p.aircraft, p.motor
    dt = np.diff(plan.t)
    hottest = max(model.temperature(plan.held(k), dt, mo).max()
                  for k in ("torque_left", "torque_right"))
    assert hottest <= mo.temperature_max + 1e-3 * (mo.temperature_max - mo.ambient_temperature)
    kappa = model.interval_curvature(plan.grid.s, plan.grid.curvature)[0]
    delta = model.steering_angle(plan.held("nose_gear_force"), kappa, plan.slip, ac)
    assert np.abs(delta).max() <= ac.steering_angle_max * (1 + 1e-3)
    assert np.abs(step_rates(delta, dt)).max() <= ac.steering_rate_max * (1 + 1e-3)
    assert np.abs(step_rates(plan.held("a"), dt)).max() <= p.planner.jerk_max * (1 + 1e-3)


@pytest.mark.parametrize("name", ROUTES)
def test_efforts_do_not_zig_zag(plans, name):
    """Zero reversals of F_yf and T_r - T_l, counted on the held efforts themselves (not on
    the summary); the sideslip does work in these corners, so the efforts do change."""
    _, plan = plans[name]
    p = plan.params
    force, t_diff = plan.held("nose_gear_force"), plan.held("torque_right") - plan.held(
        "torque_left")
    assert reversals(force, p.aircraft.nose_force_max) == 0
    assert reversals(t_diff, p.motor.torque_max) == 0
    assert np.abs(np.diff(force)).max() > 0.1 * p.aircraft.nose_force_max
    assert np.abs(np.diff(t_diff)).max() > 0.1 * p.motor.torque_max


@pytest.mark.parametrize("name", ROUTES)
def test_closed_loop_on_every_shared_route(plans, name):
    route, plan = plans[name]
    path = prepare_route(route, plan.params.planner).path
    out = run_closed_loop(MockAircraft(plan.params, path,
                                       Reference.from_resampled(resample(plan, 0.5))))
    s = plan.summary
    assert out["travel_time_s"] == pytest.approx(s["travel_time_s"], rel=0.02)
    assert out["fuel_kg"] == pytest.approx(s["fuel_kg"], rel=0.03)
    assert out["final_position_error_m"] < 5.0
    assert out["max_cross_track_error_m"] < 1.5


def test_compare_track_aca879(tmp_path, capsys):
    track = shared_file("tracks", "LSZH_ACA879.geojson")
    out = tmp_path / "cmp.json"
    assert main(["compare-track", str(track), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    rec, t_opt, f_opt = doc["recorded"], doc["time_optimal"], doc["fuel_optimal"]
    # the smoothed track: about the 2,949 m in 467 s of the model notes (to the take-off roll)
    assert doc["grid"]["s"][-1] == pytest.approx(2949, rel=0.02)
    assert rec["travel_time_s"] == pytest.approx(467, rel=0.02)
    assert t_opt["travel_time_s"] < f_opt["travel_time_s"] < rec["travel_time_s"]
    assert f_opt["fuel_kg"] < t_opt["fuel_kg"] < rec["fuel_kg"]
    assert "recorded" in capsys.readouterr().out


def test_missing_shared_data_skips_with_the_path():
    """shared_file() skips (never fails, never passes silently) and names what is absent."""
    with pytest.raises(pytest.skip.Exception, match=r"shared data not available: .*nowhere"):
        shared_file("routes", "nowhere.geojson")
    assert SHARED.parent.name == "shared" and SHARED.parent.parent == ROOT.parent


def test_compare_track_ent57bw_standstill_and_pushback(tmp_path):
    """ENT57BW stood still for minutes and was pushed back: both are taken out of the speed
    profile and reported; the recorded total matches the model notes' 669 s."""
    track = shared_file("tracks", "LSZH_ENT57BW.geojson")
    out = tmp_path / "cmp.json"
    assert main(["compare-track", str(track), "--json", str(out)]) == 0
    rec = json.loads(out.read_text())["recorded"]
    assert rec["stopped_time_s"] > 150
    assert rec["stopped_fuel_kg"] == pytest.approx(0.02 * rec["stopped_time_s"])
    assert rec["pushback_left_out_m"] > 0
    assert rec["total_time_s"] == pytest.approx(669, rel=0.05)
