"""Issue 10 in the core: a start state mid-route, required arrival times and hold-short stops
(route.schedule, plan.plan_route, both builds of eq. 33), through the API and the CLI."""

from __future__ import annotations

import dataclasses
import json

import cvxpy_reference
import numpy as np
import pytest

from taxi_planner.apps.cli import main
from taxi_planner.errors import InfeasibleError
from taxi_planner.params import Params
from taxi_planner.plan import plan_route, resample, setpoint_arrays
from taxi_planner.plan import sequential as plan_sequential
from taxi_planner.route.load import RouteInput, load_route
from taxi_planner.route.schedule import StartState
from taxi_planner.solve.backends import backend

# two right-angle corners and a third straight: 123 grid points, a plan in about 0.3 s
X = np.array([0.0, 400.0, 400.0, 700.0, 700.0])
Y = np.array([0.0, 0.0, 300.0, 300.0, 600.0])
ROUTE = RouteInput(X, Y, "corners")
DWELL = np.array([0.0, 30.0, 0.0, 20.0, 0.0])  # s, hold short at two corners
LAT0, LON0 = 48.35, 11.78
TIGHT = dict(gap_tolerance_abs=1e-7, gap_tolerance_rel=1e-7,  # as test_backends
             feasibility_tolerance=1e-8)


def geojson(path, **props) -> str:
    """The route as a GeoJSON LineString file (lon/lat about LAT0, LON0) with properties."""
    r = 6378137.0
    lon = LON0 + np.rad2deg(X / (r * np.cos(np.deg2rad(LAT0))))
    lat = LAT0 + np.rad2deg(Y / r)
    doc = {"type": "Feature", "properties": props,
           "geometry": {"type": "LineString", "coordinates": np.column_stack([lon, lat]).tolist()}}
    path.write_text(json.dumps(doc))
    return str(path)


@pytest.fixture(scope="module")
def unconstrained():
    """The fuel-optimal (default epsilon 0) and the time-optimal plan, no deadline."""
    params = Params()
    return plan_route(ROUTE, params), plan_route(ROUTE, params.replace("planner", epsilon=1.0))


@pytest.fixture(scope="module")
def deadline_plan(unconstrained):
    fuel_opt, time_opt = unconstrained
    due = 0.5 * (fuel_opt.t[-1] + time_opt.t[-1])
    return due, plan_route(ROUTE, Params(), arrive_by=due)


def test_deadline_binds_on_a_fuel_optimal_plan(unconstrained, deadline_plan):
    fuel_opt, time_opt = unconstrained
    due, plan = deadline_plan
    assert time_opt.t[-1] < due < fuel_opt.t[-1] - 4.0  # the deadline binds
    assert plan.t[-1] == pytest.approx(due, abs=1e-3)
    drive = plan.summary["fuel_drive_kg"]
    assert fuel_opt.summary["fuel_drive_kg"] < drive < time_opt.summary["fuel_drive_kg"]
    slack = plan.summary["deadline_slack_s"]
    assert len(slack) == 1 and slack[0] == pytest.approx(due - plan.t[-1]) and abs(slack[0]) < 1e-3
    assert plan.summary["idle_fuel_waiting_kg"] == pytest.approx(
        Params().apu.idle_fuel_flow * slack[0])
    doc = plan.to_dict()
    assert doc["objective"]["deadlines"] == [{"s_m": plan.grid.s[-1], "arrive_by_s": due}]
    assert doc["summary"]["deadline_slack_s"] == slack


def test_spare_time_before_the_slot_saves_drive_fuel(unconstrained):
    """A slot 60 s after the fuel-optimal arrival: the APU runs until the slot either way, so
    the plan spends the spare time saving drive fuel and arrives on the slot."""
    fuel_opt, _ = unconstrained
    due = fuel_opt.t[-1] + 60.0
    plan = plan_route(ROUTE, Params(), arrive_by=due)
    assert plan.t[-1] == pytest.approx(due, abs=1e-2)
    assert plan.summary["deadline_slack_s"][0] == pytest.approx(0.0, abs=1e-2)
    assert plan.summary["fuel_drive_kg"] < 0.97 * fuel_opt.summary["fuel_drive_kg"]
    # cheaper than arriving at the fuel-optimal time and idling 60 s at the holding point
    idle = Params().apu.idle_fuel_flow
    assert plan.summary["fuel_kg"] < fuel_opt.summary["fuel_kg"] + idle * 60.0
    assert plan.summary["idle_fuel_waiting_kg"] == pytest.approx(
        idle * plan.summary["deadline_slack_s"][0])


@pytest.mark.parametrize("where", ["vertex", "time-optimal"])
def test_loose_deadline_elsewhere_changes_nothing_but_reports_its_slack(unconstrained, where):
    """A loose deadline at an inner vertex (no slot at the end to idle for), or on a
    time-optimal plan, leaves the plan as it was."""
    fuel_opt, time_opt = unconstrained
    if where == "vertex":
        base, arrive = fuel_opt, np.array([np.nan, np.nan, 1e3, np.nan, np.nan])
        plan = plan_route(RouteInput(X, Y, "corners", arrive_by=arrive), Params())
        (k,) = plan.grid.deadline_nodes
        assert 600 < plan.grid.s[k] < 700  # the third vertex, inside the corner's fillet
        early = 1e3 - plan.t[k]
    else:
        base = time_opt
        plan = plan_route(ROUTE, Params().replace("planner", epsilon=1.0),
                          arrive_by=time_opt.t[-1] + 60.0)
        early = time_opt.t[-1] + 60.0 - plan.t[-1]
    assert plan.t[-1] == pytest.approx(base.t[-1], rel=1e-4)
    assert plan.summary["fuel_drive_kg"] == pytest.approx(base.summary["fuel_drive_kg"],
                                                          rel=1e-3)
    assert plan.summary["deadline_slack_s"][0] == pytest.approx(early, abs=1e-6)
    assert early > 50.0


def test_impossible_deadline_exits_3_with_the_earliest_arrival(unconstrained, tmp_path,
                                                                capsys):
    _, time_opt = unconstrained
    route = geojson(tmp_path / "r.geojson")
    assert main(["plan", route, "--arrive-by", "150"]) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    earliest = time_opt.t[-1]  # the same route from the file: within centimetres
    assert "arrive_by 150.0 s" in err and "earliest possible arrival there is" in err
    assert float(err.split("there is ")[1].split(" s")[0]) == pytest.approx(earliest, abs=0.2)


def test_impossible_vertex_deadline_names_its_place():
    arrive = np.array([np.nan, 10.0, np.nan, np.nan, np.nan])
    with pytest.raises(InfeasibleError, match=r"arrive_by 10.0 s at s = 39\d.\d m cannot be "
                                              r"met: the earliest possible arrival there is"):
        plan_route(RouteInput(X, Y, "corners", arrive_by=arrive), Params())


@pytest.fixture(scope="module")
def stop_plan(tmp_path_factory):
    path = geojson(tmp_path_factory.mktemp("stops") / "stops.geojson",
                   dwell_s=[None, 30.0, 0, 20.0, None])
    route = load_route(path)
    return route, plan_route(route, Params())


def test_two_hold_short_stops(stop_plan):
    route, plan = stop_plan
    g = plan.grid
    stops = g.stops
    assert stops.size == 2 and g.dwell[stops].tolist() == [30.0, 20.0]
    assert g.dwell.sum() == 50.0 and plan.to_dict()["grid"]["dwell_s"] == g.dwell.tolist()
    # each stop sits at the nearest point of the (filleted) corner to its vertex: the
    # grid node nearest to it
    for k, vertex in zip(stops, (1, 3)):
        assert k == np.argmin(np.hypot(g.x - route.x[vertex], g.y - route.y[vertex]))
    assert np.all(plan.v[stops] == 0.0) and np.all(plan.v[1:-1][np.setdiff1d(
        np.arange(1, g.n_points - 1), stops) - 1] > 0.1)
    # the times: the driving time of each interval, plus each dwell from its stop on
    drive = 2 * g.ds / (plan.v[:-1] + plan.v[1:])
    expected = np.concatenate([[0.0], np.cumsum(drive)]) + np.cumsum(
        np.concatenate([[0.0], g.dwell[:-1]]))
    np.testing.assert_allclose(plan.t, expected, rtol=1e-12)
    assert plan.summary["travel_time_s"] == pytest.approx(drive.sum() + 50.0)
    assert plan.summary["fuel_idle_kg"] == pytest.approx(
        Params().apu.idle_fuel_flow * plan.t[-1])
    # the setpoints stand still at each stop for its dwell, and move between
    sp = setpoint_arrays(plan, 0.1)
    t, s, v = sp["t"], sp["positions"][:, 0], sp["velocities"][:, 0]
    for k in stops:
        hold = (t >= plan.t[k]) & (t <= plan.t[k] + g.dwell[k])
        assert hold.sum() >= round(g.dwell[k] / 0.1)
        assert np.all(v[hold] == 0.0) and np.all(s[hold] == g.s[k])
        assert np.all(sp["accelerations"][hold][:-1, 0] == 0.0)
        after = (t > plan.t[k] + g.dwell[k]) & (t < plan.t[k] + g.dwell[k] + 5.0)
        assert np.all(v[after] > 0)
    assert np.all(np.diff(s) >= 0)
    assert s[-1] == pytest.approx(g.s[-1]) and t[-1] == pytest.approx(plan.t[-1])


def test_stops_and_a_deadline_together(stop_plan):
    """A deadline beyond both stops counts their dwells (arrival = drive + dwell <= T)."""
    route, first = stop_plan
    due = first.t[-1] - 3.0
    arrive = np.array([np.nan, np.nan, np.nan, np.nan, due])
    plan = plan_route(RouteInput(route.x, route.y, "corners", arrive_by=arrive, dwell=DWELL),
                      Params())
    assert plan.t[-1] == pytest.approx(due, abs=1e-3)
    assert np.all(plan.v[plan.grid.stops] == 0.0)


def test_resample_stands_still_at_each_stop(stop_plan):
    """plan.resample with hold-short stops: during each dwell no speed, acceleration or
    effort; while driving, each sample lies on its interval's constant-acceleration motion
    from the node's departure (t = depart + 2 (s - s_k) / (v_k + v)) with its held efforts."""
    _, plan = stop_plan
    g = plan.grid
    out = resample(plan, 0.25)
    t, depart = out["t"], plan.departures()
    np.testing.assert_array_equal(depart, plan.t + g.dwell)
    k = np.clip(np.searchsorted(plan.t, t, side="right") - 1, 0, g.n_points - 2)
    standing = t < depart[k]
    assert standing.sum() >= round(g.dwell.sum() / 0.25) - 2
    for key in ("v", "a", "torque_left", "torque_right", "nose_gear_force"):
        assert np.all(out[key][standing] == 0.0), key
    np.testing.assert_array_equal(out["s"][standing], g.s[k[standing]])
    drive = ~standing
    for key in ("torque_left", "torque_right", "nose_gear_force", "a"):
        np.testing.assert_array_equal(out[key][drive], getattr(plan, key)[k[drive]])
    assert np.abs(out["torque_left"][drive]).max() > 1000.0
    v_k = plan.v[k[drive]]
    np.testing.assert_allclose(t[drive], depart[k[drive]] + 2 * (out["s"][drive] - g.s[k[drive]])
                               / np.maximum(v_k + out["v"][drive], 1e-12), atol=1e-6)
    b = v_k**2 + 2 * plan.a[k[drive]] * (out["s"][drive] - g.s[k[drive]])
    np.testing.assert_allclose(out["v"][drive] ** 2, b, atol=1e-9)


def test_plan_json_carries_the_plans_values(unconstrained, deadline_plan):
    """Plan.to_dict (the CLI's plan JSON): the status, the objective with its deadlines, the
    summary, the parameters, the grid and the solution arrays, value for value; the
    sideslip is in the solution because the default cornering model has one."""
    due, plan = deadline_plan
    out = json.loads(json.dumps(plan.to_dict()))
    assert out["status"] == "optimal" and out["cornering_model"] == "sideslip"
    k = int(plan.grid.deadline_nodes[-1])
    assert out["objective"] == {"epsilon": 0.0, "heat_limit": None, "deadlines": [
        {"s_m": plan.grid.s[k], "arrive_by_s": due}]}
    assert out["summary"]["fuel_kg"] == plan.summary["fuel_kg"]
    assert out["parameters"] == json.loads(json.dumps(plan.params.to_dict()))
    assert out["grid"]["s"] == plan.grid.s.tolist()
    assert set(out["solution"]) == {"t", "v", "a", "torque_left", "torque_right",
                                    "nose_gear_force", "steering_angle", "main_gear_force_left",
                                    "main_gear_force_right", "sideslip"}
    for key, values in out["solution"].items():
        assert values == getattr(plan, key).tolist(), key
    assert np.abs(plan.sideslip).max() > 1e-4
    # without deadlines the objective has none
    assert "deadlines" not in unconstrained[0].to_dict()["objective"]


def test_start_state_mid_route(unconstrained):
    full, _ = unconstrained
    s0, v0 = 250.0, 5.0
    plan = plan_route(ROUTE, Params(), start=StartState(s0, v0))
    g = plan.grid
    assert g.s[0] == s0 and plan.v[0] == pytest.approx(v0, abs=1e-9) and plan.t[0] == 0.0
    # the route's arc length is kept: the nodes after s0 are the full plan's
    after = full.grid.s[full.grid.s >= s0 + 0.5]
    np.testing.assert_array_equal(g.s[1:], after)
    np.testing.assert_allclose(g.x[1:], full.grid.x[full.grid.s >= s0 + 0.5], atol=1e-9)
    assert plan.summary["start"] == {"s_m": s0, "speed_mps": v0, "acceleration_mps2": None}
    # the parameters report the boundary speed used
    assert plan.to_dict()["parameters"]["planner"]["start_speed"] == v0


def test_replan_from_a_state_taken_off_a_first_plan(unconstrained):
    """The state at t = 60 s of the first plan's setpoints; the replan starts there with its
    speed (no jump) and an acceleration within the jerk limit of its own; the remaining
    time is about what the first plan had left."""
    first, _ = unconstrained
    out = resample(first, 0.1)
    i = int(np.searchsorted(out["t"], 60.0))
    state = StartState(float(out["s"][i]), float(out["v"][i]), float(out["a"][i]))
    replan = plan_route(ROUTE, Params(), start=state)
    assert replan.grid.s[0] == state.s
    assert abs(replan.v[0] - state.speed) == 0.0  # the speed jump at the switch
    jerk = Params().planner.jerk_max
    dt0 = replan.t[1] - replan.t[0]
    assert abs(replan.a[0] - state.acceleration) <= jerk * dt0 / 2 * (1 + 1e-3)
    assert replan.t[-1] == pytest.approx(first.t[-1] - out["t"][i], rel=0.02)
    np.testing.assert_allclose([replan.grid.x[0], replan.grid.y[0]],
                               [np.interp(state.s, first.grid.s, first.grid.x),
                                np.interp(state.s, first.grid.s, first.grid.y)], atol=0.05)


def _one_line_exit_2(argv, capsys, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for needle in needles:
        assert needle in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize("props, args, needles", [
    (dict(arrive_by=[None, None, -5.0, None, None]), [], ["pose 2", "arrive_by", "past"]),
    (dict(arrive_by=[None, 0.0, None, None, None]), [], ["pose 1", "arrive_by"]),
    ({}, ["--arrive-by", "-1"], ["arrive_by = -1.0 s", "past"]),
    (dict(dwell_s=[None, -3.0, None, None, None]), [], ["pose 1", "dwell_s = -3.0 s"]),
    (dict(dwell_s=[None, None, "NaN", None, None]), [], ["pose 2", "dwell_s"]),
    (dict(dwell_s=[10.0, None, None, None, None]), [], ["pose 0", "first vertex"]),
    (dict(dwell_s=[None, None, None, None, 10.0]), [], ["pose 4", "last vertex"]),
    (dict(arrive_by=[None, None, 100.0]), [], ["arrive_by has 3 entries for 5 vertices"]),
    (dict(dwell_s=[1.0, 2.0]), [], ["dwell_s has 2 entries for 5 vertices"]),
    (dict(dwell_s=[None, "soon", None, None, None]), [], ["dwell_s entries must be numbers"]),
    ({}, ["--start-s", "5000"], ["start s = 5000.0 m is outside the route"]),
    ({}, ["--start-s", "-1"], ["start s = -1.0 m is outside the route"]),
    ({}, ["--start-s", "100", "--start-speed", "-2"], ["start speed -2.0 m/s"]),
    ({}, ["--start-s", "100", "--start-speed", "40"],
     ["the start state's speed = 40.0 m/s exceeds the speed limit", "at s = 100.0 m"]),
    ({}, ["--start-s", "396", "--start-speed", "9"],
     ["the start state's speed = 9.0 m/s exceeds the speed limit"]),
])
def test_bad_inputs_exit_2_with_one_line(tmp_path, capsys, props, args, needles):
    route = geojson(tmp_path / "r.geojson", **{
        k: [float(v) if v == "NaN" else v for v in vals] for k, vals in props.items()})
    _one_line_exit_2(["plan", route, *args], capsys, *needles)


def test_cli_start_state_and_deadline_in_the_plan_json(tmp_path, capsys, unconstrained):
    fuel_opt, _ = unconstrained
    route = geojson(tmp_path / "r.geojson", dwell_s=[None, None, None, 15.0, None])
    out = tmp_path / "plan.json"
    due = fuel_opt.t[-1]
    assert main(["plan", route, "--start-s", "200", "--start-speed", "4",
                 "--start-acceleration", "0.1", "--arrive-by", f"{due}",
                 "--json", str(out)]) == 0
    assert "deadline at s = " in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["grid"]["s"][0] == 200.0 and doc["solution"]["v"][0] == pytest.approx(4.0)
    assert doc["objective"]["deadlines"][0]["arrive_by_s"] == due
    assert doc["solution"]["t"][-1] <= due + 1e-3
    assert sum(doc["grid"]["dwell_s"]) == 15.0
    assert doc["summary"]["start"]["acceleration_mps2"] == 0.1


def _recorded(route: RouteInput, params: Params, monkeypatch) -> list:
    """The request of every convex solve of planning the route (cvxpy reference)."""
    calls = []

    def recording(request):
        calls.append(request)
        return cvxpy_reference.solve(request)

    monkeypatch.setattr(plan_sequential, "solve", recording)
    monkeypatch.setattr("taxi_planner.solve.diagnose.solve", cvxpy_reference.solve)
    plan_route(route, params)
    monkeypatch.undo()
    return calls


def test_back_ends_agree_on_deadline_and_stop_problems(monkeypatch, stop_plan):
    """cvxpy and the direct Clarabel build: the same optimum (1e-6) on the first and last
    solve of a plan with a binding deadline and two stops, at tight tolerances."""
    first_route, first = stop_plan
    due = first.t[-1] - 3.0  # binds
    route = RouteInput(first_route.x, first_route.y, "corners", dwell=DWELL,
                       arrive_by=np.array([np.nan, np.nan, np.nan, np.nan, due]))
    calls = _recorded(route, Params(), monkeypatch)
    for call in (calls[0], calls[-1]):
        request = dataclasses.replace(call, params=call.params.replace("solver", **TIGHT))
        assert request.grid.stops.size == 2 and request.grid.deadline_nodes.size == 1
        ref = cvxpy_reference.solve(request)
        mine = backend("clarabel")(request)
        assert ref.status == mine.status == "optimal"
        assert mine.objective == pytest.approx(ref.objective, rel=1e-6)
        assert mine.travel_time == pytest.approx(ref.travel_time, rel=1e-6)
        assert mine.limit_slack["deadline"].max() < 1e-7
        assert ref.limit_slack["deadline"].max() < 1e-7
    # the last solve is the plan's: the deadline binds in both
    assert ref.travel_time == pytest.approx(due, abs=1e-3)


def test_the_aircraft_stops_at_each_stop_for_its_dwell(stop_plan):
    """The mock aircraft (the full nonlinear vehicle) driving the stop plan's setpoints
    stands within 1 m of each stop, for its dwell."""
    from taxi_planner.sim.tracking import MockAircraft, Reference, path_from_poses

    _, plan = stop_plan
    g = plan.grid
    mock = MockAircraft(plan.params, path_from_poses(g.x, g.y, g.heading),
                        Reference.from_resampled(resample(plan, 0.1)))
    t, s, v = [], [], []
    while not mock.arrived and mock.time < plan.t[-1] + 30.0:
        mock.step()
        t.append(mock.time), s.append(mock.s), v.append(np.hypot(mock.state.vx, mock.state.vy))
    t, s, v = map(np.asarray, (t, s, v))
    assert mock.arrived
    standing = v < 0.01
    for k in g.stops:
        here = standing & (np.abs(s - g.s[k]) < 5.0)
        assert here.any(), f"no stop near s = {g.s[k]:.1f} m"
        assert np.max(np.abs(s[here] - g.s[k])) < 1.0
        assert t[here][-1] - t[here][0] == pytest.approx(g.dwell[k], abs=1.5)
