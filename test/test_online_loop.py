"""Issue 10's closed loops over DDS in one process (taxi-demo's run_demo: route publisher,
planner, mock aircraft on its simulated clock) on a 3 km shared route, YSSY_r1 (3,189 m):
a take-off slot, a 45 s hold with and without replanning, and a 20 % motor derating."""

from __future__ import annotations

import pytest
from conftest import SHARED

from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.ros.demo import run_demo
from taxi_planner.ros.planner_node import ODOM_FRESH
from taxi_planner.route.load import load_route
from taxi_planner.sim.disturbances import Disturbances

ROUTE = SHARED / "routes" / "YSSY_r1.geojson"
pytestmark = pytest.mark.skipif(not ROUTE.exists(), reason=f"shared route {ROUTE} is absent")
TIME_SCALE = 40.0  # simulated s per wall s; the mock's clock stands while the planner plans
NODE = Params().replace("planner", end_speed=0.0)  # the planner node's defaults
JUMP = 0.1  # m/s: the most a replan's first setpoint may differ from the served plan's


@pytest.fixture(scope="module")
def fuel_optimal():
    """The unconstrained fuel-optimal plan with the node's parameters: (time s, drive kg)."""
    plan = plan_route(load_route(str(ROUTE)), NODE)
    return float(plan.t[-1]), plan.summary["fuel_drive_kg"]


def _run(**kwargs) -> dict:
    return run_demo(str(ROUTE), time_scale=TIME_SCALE, timeout=600.0, **kwargs)


def _continuous(result: dict) -> None:
    """Every replan while the aircraft tracked the served plan continued it: its first
    setpoint within JUMP of the served plan's speed at the switch. (A replan of a held
    aircraft starts from its measured speed instead.)"""
    for replan in result["replans"]:
        if replan["start_speed_from"] == "plan":
            assert replan["speed_jump_mps"] <= JUMP, replan
        else:
            assert replan["speed_jump_mps"] > 0.5, replan  # TRACKING: not tracking the plan


def test_slot_60_s_after_the_fuel_optimal_arrival(fuel_optimal):
    t_fuel, drive_fuel = fuel_optimal
    due = t_fuel + 60.0
    result = _run(arrive_by=due)
    executed = result["executed"]
    assert abs(executed["arrival_vs_deadline_s"]) <= 2.0, result
    assert executed["fuel_drive_kg"] < 0.9 * drive_fuel  # spare time spent saving drive fuel
    assert executed["final_position_error_m"] < 1.0
    _continuous(result)


@pytest.mark.parametrize("replan", [True, False])
def test_hold_mid_route_with_a_slot_it_can_still_make(fuel_optimal, replan):
    """45 s hold at mid-route, slot 120 s after the fuel-optimal arrival: replanning brings
    it in within 2 s of the slot; the same run without replanning is the hold (and the
    braking and re-acceleration) late."""
    t_fuel, _ = fuel_optimal
    due = t_fuel + 120.0
    result = _run(arrive_by=due, replan=replan,
                  disturbances=Disturbances(hold_s=1595.0, hold_duration=45.0))
    executed = result["executed"]
    assert executed["hold_released_s"] - executed["hold_started_s"] == pytest.approx(45.0,
                                                                                     abs=0.05)
    assert abs(executed["hold_stopped_at_m"] - 1595.0) < 1.0
    if replan:
        assert abs(executed["arrival_vs_deadline_s"]) <= 2.0, result
        assert len(result["replans"]) >= 1
        _continuous(result)
    else:
        assert 45.0 <= executed["arrival_vs_deadline_s"] <= 80.0
        assert result["replans"] == [] and executed["plans"] == 1


def test_hold_mid_route_that_loses_the_slot(fuel_optimal):
    """Slot 60 s after the fuel-optimal arrival and a 45 s hold at mid-route: the fuel-optimal
    plan is within 3 % of the time-optimal one here, so the slot cannot be made any more. The
    planner says so and replans for the earliest arrival, which beats the late arrival
    without replanning (test above: the hold and more) by far."""
    t_fuel, _ = fuel_optimal
    due = t_fuel + 60.0
    result = _run(arrive_by=due,
                  disturbances=Disturbances(hold_s=1595.0, hold_duration=45.0))
    lost = [r for r in result["replans"] if r["deadline"]]
    assert lost and "cannot be met" in lost[0]["deadline"]
    assert "earliest possible arrival" in lost[0]["deadline"]
    late = result["executed"]["arrival_vs_deadline_s"]
    assert 0.0 < late < 30.0


def test_derating_mid_route_replans_within_the_derated_torque(fuel_optimal):
    t_fuel, _ = fuel_optimal
    derate_at, k = 0.5 * t_fuel, 0.8
    result = _run(disturbances=Disturbances(derate_time=derate_at, derate_factor=k))
    executed = result["executed"]
    assert executed["final_position_error_m"] < 1.0
    told = [r for r in result["replans"] if r["reason"] == "parameters changed"]
    assert told and told[0]["start_speed_from"] == "plan", result
    bound = NODE.motor.torque_max
    first, *later = result["plans"]
    assert first["peak_torque_nm"] <= bound * (1 + 1e-6)
    assert later, f"no plan after the derating: {result}"
    start = result["plans"][0]["start_s"]
    for plan in later:
        # A replan starts from the planner's latest odometry, stamped when it was measured.
        # The mock publishes a tick's odometry in one burst (TIME_SCALE * 0.02 s = 0.8 s
        # simulated), and the derating is told by the tracking status of that burst, so the
        # planner may not have taken the burst's last odometry yet: the start may precede the
        # derating by up to ODOM_FRESH (older odometry is not replanned from).
        assert plan["start_s"] - start >= derate_at - ODOM_FRESH, result
        assert plan["peak_torque_nm"] <= k * bound * (1 + 1e-6), result
    _continuous(result)
