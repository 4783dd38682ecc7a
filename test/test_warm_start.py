"""Issue 10: a replan warm-started from the previous plan (plan_route(warm=...), warm.py).

The seed is only the sequential loop's first linearisation point, so a warm plan passes the
same acceptance tests as a cold one (it is a returned Plan: verify ran). What it must show:
fewer convex solves, and the cold replan's answer. Cold replans are reproducible to about
1e-6 under changes of their first guess; a warm replan keeps the previous plan's reversal
rows (flyability.reversal_rows; a cold loop keeps those of its own iterates), which moves
its optimum by up to about 1.4e-3 (fuel, time) on this route with the previous plan's
params and 4.3e-3 with 80 % torque (README, Replanning latency): hence RTOL and RTOL_PARAMS.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import watch_solves
from test_online_core import ROUTE, X, Y

from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.plan import route as plan_pipeline
from taxi_planner.plan import sequential as plan_sequential
from taxi_planner.plan import verify as plan_verify
from taxi_planner.plan.warm import rows_at_s, seed_from_plan
from taxi_planner.route.load import RouteInput
from taxi_planner.route.schedule import StartState

RTOL = 2e-3  # warm vs cold replan, same params
RTOL_PARAMS = 6e-3  # warm from a plan with other params (torque_max * 0.8) vs cold
SHARES = (0.25, 0.5)  # start states at these shares of the route


def state_at(plan, share: float) -> StartState:
    """The start state at `share` of the plan's route: its speed and held acceleration."""
    s = share * plan.grid.s[-1]
    k = int(np.searchsorted(plan.grid.s, s, side="right")) - 1
    return StartState(s, float(np.interp(s, plan.grid.s, plan.v)), float(plan.a[k]))


@pytest.fixture(scope="module")
def base():
    """The fuel-optimal plan of the corners route from its beginning, cold."""
    return plan_route(ROUTE, Params())


@pytest.fixture(scope="module")
def replans(base):
    """Per share: (start state, cold replan, replan warm-started from base)."""
    out = {}
    for share in SHARES:
        start = state_at(base, share)
        out[share] = (start, plan_route(ROUTE, Params(), start=start),
                      plan_route(ROUTE, Params(), start=start, warm=base))
    return out


def max_torque(plan) -> float:
    return float(max(np.abs(plan.torque_left).max(), np.abs(plan.torque_right).max()))


@pytest.mark.parametrize("share", SHARES)
def test_warm_replan_takes_fewer_solves_and_matches_cold(replans, share):
    start, cold, warm = replans[share]
    assert cold.summary["warm_start"] is False and "warm_start_fallback" not in cold.summary
    assert warm.summary["warm_start"] is True and "warm_start_fallback" not in warm.summary
    assert warm.summary["iterations"] <= 3 < cold.summary["iterations"]
    for key in ("travel_time_s", "fuel_kg"):  # fuel: the objective (epsilon 0)
        assert warm.summary[key] == pytest.approx(cold.summary[key], rel=RTOL), key
    # from the start state on, as the cold replan
    assert warm.grid.s[0] == pytest.approx(start.s) and warm.v[0] == pytest.approx(start.speed)
    np.testing.assert_array_equal(warm.grid.s, cold.grid.s)
    assert json.loads(json.dumps(warm.to_dict()))["summary"]["warm_start"] is True


def test_a_plan_seeded_with_itself_is_a_fixed_point(replans):
    """Warm from the cold replan itself, on its own grid: the first solve is already the
    answer to SEQ_TOL (the cold loop's last linearisation point was the iterate before), so
    the loop stops at its second (the earliest its test allows). Ignoring the seed would
    take the cold loop's solves."""
    start, cold, _ = replans[0.25]
    again = plan_route(ROUTE, Params(), start=start, warm=cold)
    assert again.summary["warm_start"] is True
    assert again.summary["iterations"] == 2
    assert again.summary["objective_change"] < plan_sequential.SEQ_TOL
    for key in ("travel_time_s", "fuel_kg"):
        assert again.summary[key] == pytest.approx(cold.summary[key], rel=plan_sequential.SEQ_TOL)
    np.testing.assert_allclose(again.v, cold.v, atol=1e-2)


def test_warm_from_a_plan_with_derated_motors(base):
    """A replan with torque_max scaled by 0.8 from a plan with the full torque (a motor
    derating): it plans, warm, within the new bound, near its cold counterpart."""
    params = Params()
    derated = params.replace("motor", torque_max=0.8 * params.motor.torque_max)
    assert max_torque(base) > 0.99 * params.motor.torque_max  # the old plan used the torque
    start = state_at(base, 0.25)
    cold = plan_route(ROUTE, derated, start=start)
    warm = plan_route(ROUTE, derated, start=start, warm=base)
    assert warm.summary["warm_start"] is True
    assert warm.summary["iterations"] < cold.summary["iterations"]
    assert max_torque(warm) <= 0.8 * params.motor.torque_max * (1 + 1e-6)
    for key in ("travel_time_s", "fuel_kg"):
        assert warm.summary[key] == pytest.approx(cold.summary[key], rel=RTOL_PARAMS), key


@pytest.mark.parametrize("other", ["mirrored", "shorter"])
def test_a_plan_of_another_route_falls_back_to_a_cold_start(base, replans, other):
    """A previous plan of a different route (the corners turned the other way, or the route
    without its last leg) is no seed: the plan is the cold replan, and says why."""
    route = (RouteInput(X, -Y, "mirrored") if other == "mirrored"
             else RouteInput(X[:-1], Y[:-1], "shorter"))
    wrong = plan_route(route, Params())
    start, cold, _ = replans[0.25]
    plan = plan_route(ROUTE, Params(), start=start, warm=wrong)
    assert plan.summary["warm_start"] is False
    assert "not a plan of this route" in plan.summary["warm_start_fallback"]
    assert plan.summary["iterations"] == cold.summary["iterations"]
    assert plan.summary["fuel_kg"] == pytest.approx(cold.summary["fuel_kg"], rel=1e-9)


def test_a_seed_that_fails_falls_back_to_a_cold_start(base, replans, monkeypatch):
    """A warm attempt whose solve fails (a non-finite seed: the conic build refuses it) is
    followed by a cold start; its solve and build times count in the plan's (the sums of
    every solve's), and the status is the last solve's."""
    def broken(previous, grid):
        seed = seed_from_plan(previous, grid)
        return dataclasses.replace(seed, beta=np.full(grid.n_points, np.nan))

    monkeypatch.setattr(plan_pipeline, "seed_from_plan", broken)
    watched = watch_solves(monkeypatch, lambda k, new: dataclasses.replace(  # the warm attempt's
        new, solve_time=new.solve_time + 100.0, setup_time=new.setup_time + 1000.0)
        if k == 1 else new)
    start, cold, _ = replans[0.5]
    plan = plan_route(ROUTE, Params(), start=start, warm=base)
    solves = [answer for _, answer in watched]
    assert plan.summary["warm_start"] is False
    assert plan.summary["warm_start_fallback"].startswith("solver status invalid_data")
    assert solves[0].status == "invalid_data" and len(solves) == 1 + plan.summary["iterations"]
    assert plan.summary["solve_time_s"] == pytest.approx(sum(x.solve_time for x in solves),
                                                         rel=1e-12)
    assert plan.summary["build_time_s"] == pytest.approx(sum(x.setup_time for x in solves),
                                                         rel=1e-12)
    assert plan.summary["solver_status"] == solves[-1].status
    assert plan.summary["iterations"] == cold.summary["iterations"]
    assert plan.summary["fuel_kg"] == pytest.approx(cold.summary["fuel_kg"], rel=1e-9)


def test_seed_maps_the_previous_plan_by_s(base):
    """warm.seed_from_plan on the plan's own grid is the plan; on a grid from s0 on it is
    the plan interpolated at the new nodes, and the reversal rows keep their nodes."""
    same = seed_from_plan(base, base.grid)
    np.testing.assert_allclose(same.b, base.v**2)
    np.testing.assert_allclose(same.beta, base.sideslip)
    np.testing.assert_allclose(same.nose_force, base.held("nose_gear_force"))
    hottest = np.maximum(base.temperature_left, base.temperature_right)
    assert same.hottest == hottest.max()
    steps = [{(k - 1, d) for s, d in rows for k in [int(np.argmin(np.abs(base.grid.s - s)))]}
             for rows in base.reversal_rows]
    assert any(steps) and list(same.reversal) == steps
    assert rows_at_s(same.reversal, base.grid.s) == base.reversal_rows

    later = plan_route(ROUTE, Params(), start=state_at(base, 0.5)).grid
    seed = seed_from_plan(base, later)
    np.testing.assert_allclose(seed.b, np.interp(later.s, base.grid.s, base.v**2))
    assert seed.hottest == np.interp(later.s, base.grid.s, hottest).max()
    inner = {float(s): k for k, s in enumerate(later.s) if 0 < k < later.n_points - 1}
    for kept, rows in zip(seed.reversal, base.reversal_rows):
        # the rows at the new grid's interior nodes (beyond s0: the others are behind)
        assert kept == {(inner[s] - 1, d) for s, d in rows if s in inner}
        assert any(s <= later.s[0] for s, _ in rows) and 0 < len(kept) < len(rows)


def test_a_replan_that_coasts_to_the_end_plans(base):
    """Near the end the rest of the route is coasting: the drive fuel is about 1e-8 kg, and
    the recomputed and solver's values agree within plan.DRIVE_FUEL_ATOL, not relatively."""
    start = state_at(base, 0.95)
    cold = plan_route(ROUTE, Params(), start=start)
    warm = plan_route(ROUTE, Params(), start=start, warm=base)
    assert cold.summary["fuel_drive_kg"] < 1e-6
    assert warm.summary["warm_start"] is True and warm.summary["iterations"] == 2
    assert warm.summary["fuel_kg"] == pytest.approx(cold.summary["fuel_kg"], rel=RTOL)


def test_warm_replan_from_a_hold_off_the_plan(base):
    """Held by ground control mid-route: the aircraft stands at s = half the route, where the
    previous plan drives. The seed then jumps from rest to the plan's speeds; the loop still
    settles warm, in fewer solves than cold, on the cold replan's answer."""
    start = StartState(0.5 * base.grid.s[-1], 0.0, 0.0)
    cold = plan_route(ROUTE, Params(), start=start)
    warm = plan_route(ROUTE, Params(), start=start, warm=base)
    assert np.interp(start.s, base.grid.s, base.v) > 3.0
    assert warm.summary["warm_start"] is True
    assert warm.summary["iterations"] < cold.summary["iterations"]
    assert warm.v[0] == 0.0
    for key in ("travel_time_s", "fuel_kg"):
        assert warm.summary[key] == pytest.approx(cold.summary[key], rel=RTOL), key


def test_warm_replan_keeps_the_start_states_acceleration(base):
    """A replan from a state that speeds up where the previous plan brakes: the first
    interval's acceleration stays within the jerk limit of the state's (the limit binds:
    the plan's own acceleration there is far off), warm as cold."""
    share = 0.3
    start = dataclasses.replace(state_at(base, share), acceleration=0.6)
    k = int(np.searchsorted(base.grid.s, start.s, side="right")) - 1
    jerk = Params().planner.jerk_max
    for warm in (None, base):
        plan = plan_route(ROUTE, Params(), start=start, warm=warm)
        assert plan.summary["warm_start"] is (warm is not None)
        allowed = jerk * (plan.t[1] - plan.t[0]) / 2
        assert abs(base.a[k] - start.acceleration) > 2 * allowed
        assert abs(plan.a[0] - start.acceleration) <= allowed * (1 + plan_verify.LIMIT_TOL)


def test_seed_speeds_within_the_limits_and_the_boundary_speeds(base):
    """plan._seed_speeds: a seed's b clipped to [0, limit^2], the start and end speeds at the
    ends, 0 at the stops and no faster than START_ACCELERATION from them."""
    g = base.grid
    m = g.n_points // 2
    dwell = np.zeros(g.n_points)
    dwell[m] = 10.0
    grid = dataclasses.replace(g, dwell=dwell)
    params = Params().replace("planner", start_speed=2.0, end_speed=3.0)
    cap = g.speed_limit**2
    b = np.linspace(-1.0, 1.5, g.n_points) * cap.max()
    out = plan_sequential._seed_speeds(grid, params, b.copy())
    assert out[0] == 4.0 and out[-1] == 9.0 and out[m] == 0.0
    assert np.all(out >= 0.0) and np.all(out <= cap)
    ramp = 2 * plan_sequential.START_ACCELERATION * np.abs(g.s - g.s[m])
    inner = np.arange(1, g.n_points - 1)
    np.testing.assert_array_equal(out[inner], np.minimum(np.clip(b, 0.0, cap), ramp)[inner])
    assert np.any((b[inner] > 0) & (b[inner] < 1.0) & (ramp[inner] > 1.0))
