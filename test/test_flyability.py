"""Flyability limits (issue 7): motor temperature by eq. (13) with cooling, steering angle and
rate by eq. (4), longitudinal jerk; reversals of the efforts."""

import numpy as np
import pytest
from conftest import PAPER
from scipy.integrate import solve_ivp

from taxi_planner.errors import InfeasibleError
from taxi_planner.model import vehicle as model
from taxi_planner.model.flyability import reversals, step_rates
from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.route.load import RouteInput

# the paper's cornering model keeps these tests fast; the limits are the same for both models
LIMITED = Params().replace("planner", cornering_model="paper")


def test_reversals_count_only_big_sign_flips():
    bound = 10.0
    assert reversals(np.array([0.0, 2, 0, 2, 0]), bound) == 3  # a zig-zag of 20 % steps
    assert reversals(np.array([0.0, 0.5, 0, 0.5, 0]), bound) == 0  # 5 % steps do not count
    assert reversals(np.linspace(0, 10, 11) ** 2, bound) == 0  # monotone
    assert reversals(np.array([0.0, 5, 10, 5, 0]), bound) == 1  # one peak


def test_reversal_rows_rule_out_the_reversals_they_come_from():
    """Each row d (x_k+1 - x_k) >= -10 % of the bound is broken by the signal it comes from,
    and a signal that keeps every row has no reversal at those steps."""
    from taxi_planner.model.flyability import reversal_rows, reversal_steps

    bound = 10.0
    x = np.array([0.0, 5, 2, 6, 6, 1, 1, 3, 0])
    rows = reversal_rows(x, bound)
    assert set(reversal_steps(x, bound).tolist()) == {0, 1, 6}
    step = np.diff(x)
    for k, d in rows:
        assert d * step[k] < -0.1 * bound  # broken by x: the row is informative
    # the smaller step of each reversal is the one held
    assert rows == {(1, 1.0), (6, -1.0)}
    # holding the rows' steps within the share removes every reversal
    y = x.copy()
    for k in sorted({k for k, _ in rows}):
        y[k + 1:] -= step[k]
    assert reversals(y, bound) == 0


def test_temperature_recursion_matches_an_ode_solver():
    """model.temperature solves eq. (13) exactly per interval for the torque held over it;
    an independent adaptive integration of the same heating agrees."""
    mo = Params().motor
    rng = np.random.default_rng(3)
    torque = rng.uniform(-12000, 12000, 29)
    dt = rng.uniform(0.5, 40.0, 29)
    mo = Params().replace("motor", initial_temperature=40.0).motor
    theta = model.temperature(torque, dt, mo)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    q = torque**2

    def rhs(time, y):
        k = min(np.searchsorted(t, time, side="right") - 1, q.size - 1)
        return [mo.heat_coefficient * q[k] - mo.cooling_coefficient * (y[0]
                                                                          - mo.ambient_temperature)]

    ode = solve_ivp(rhs, (0, t[-1]), [40.0], t_eval=t, rtol=1e-10, atol=1e-10, max_step=0.25)
    np.testing.assert_allclose(theta, ode.y[0], atol=1e-5)
    assert theta[0] == 40.0


@pytest.fixture(scope="module")
def hot(reference_route):
    """The reference route with a limit below the unconstrained plan's peak (63 degC); and
    the same limit with the temperature limit off (thermal_limit none), which ignores it."""
    hot50 = LIMITED.replace("motor", temperature_max=50.0)
    free = plan_route(reference_route, hot50.replace("planner", thermal_limit="none"))
    limited = plan_route(reference_route, hot50)
    return free, limited


def test_temperature_limit_holds_and_binds(hot):
    free, limited = hot
    peak_free = max(free.temperature_left.max(), free.temperature_right.max())
    peak = max(limited.temperature_left.max(), limited.temperature_right.max())
    assert peak_free > 55.0
    assert peak <= 50.0 + 1e-3 * 35.0
    assert peak == pytest.approx(50.0, abs=0.2)  # it binds
    assert limited.summary["max_motor_temperature_c"]["right"] == pytest.approx(
        limited.temperature_right.max())
    # independent recomputation from the plan's own times and torques
    dt = np.diff(limited.t)
    again = model.temperature(limited.held("torque_right"), dt, limited.params.motor)
    np.testing.assert_allclose(again, limited.temperature_right, atol=1e-9)
    # a cooler plan costs time
    assert limited.summary["travel_time_s"] > free.summary["travel_time_s"]


def test_motor_too_hot_is_diagnosed_where_and_how_hot():
    """Rolling resistance alone holds a motor about 26 K above ambient; 25 degC cannot be
    kept."""
    p = LIMITED.replace("motor", temperature_max=25.0)
    with pytest.raises(InfeasibleError) as info:
        plan_route(RouteInput(np.array([0.0, 3000.0]), np.zeros(2), "line"), p)
    msg = str(info.value)
    assert "motor.temperature_max = 25 degC" in msg
    assert "s = " in msg and "degC" in msg.split("reaches")[1]


def test_initial_temperature_above_the_limit_is_an_input_error():
    from taxi_planner.errors import InputError
    from taxi_planner.params import params_from_dict

    with pytest.raises(InputError, match="initial_temperature"):
        params_from_dict({"motor": {"initial_temperature": 160.0}})


def _corner() -> RouteInput:
    """A 90 deg junction: its fillet gets R of about 17 m within the 5 m deviation bound."""
    return RouteInput(np.array([-300.0, 0.0, 0.0]), np.array([0.0, 0.0, 300.0]), "corner")


@pytest.fixture(scope="module")
def corner_plans():
    """A 90 deg junction without the limits, and with a steering rate bound of 5 deg/s alone
    (no steering angle bound)."""
    off = Params().replace("planner", thermal_limit="none", jerk_max=None).replace(
        "aircraft", steering_angle_max=None, steering_rate_max=None)
    limited = Params().replace("aircraft", steering_angle_max=None,
                               steering_rate_max=np.radians(5.0))
    return plan_route(_corner(), off), plan_route(_corner(), limited)


def test_steering_rate_holds_and_binds(corner_plans):
    free, lim = corner_plans
    rate_free = np.abs(step_rates(free.held("steering_angle"), np.diff(free.t))).max()
    rate = np.abs(step_rates(lim.held("steering_angle"), np.diff(lim.t))).max()
    assert rate_free > np.radians(10.0)
    assert rate <= np.radians(5.0) * (1 + 1e-3)
    assert rate == pytest.approx(np.radians(5.0), rel=1e-2)  # binds
    assert lim.summary["max_steering_rate_deg_s"] == pytest.approx(np.rad2deg(rate))
    # eq. (4) recomputed from the plan's arrays: the angle it reports is the one it limits
    kappa = model.interval_curvature(lim.grid.s, lim.grid.curvature)[0]
    delta = model.steering_angle(lim.held("nose_gear_force"), kappa, lim.slip,
                                 lim.params.aircraft)
    np.testing.assert_allclose(delta, lim.held("steering_angle"), atol=1e-12)
    assert lim.summary["travel_time_s"] > free.summary["travel_time_s"]


def test_jerk_limit_holds_and_binds():
    """Time-optimal on a straight is bang-bang: unlimited, the torque jumps from +T_max to
    -T_max in one interval; with planner.jerk_max the acceleration ramps."""
    route = RouteInput(np.array([0.0, 400.0]), np.zeros(2), "line")
    grid = dict(epsilon=1.0, ds_straight=2.0, ds_curve=2.0)
    free = plan_route(route, PAPER.replace("planner", **grid))
    lim = plan_route(route, PAPER.replace("planner", jerk_max=0.5, **grid))
    jerk_free = np.abs(step_rates(free.held("a"), np.diff(free.t))).max()
    jerk = np.abs(step_rates(lim.held("a"), np.diff(lim.t))).max()
    assert jerk_free > 0.6
    assert jerk <= 0.5 * (1 + 1e-3)
    assert jerk == pytest.approx(0.5, rel=1e-2)
    assert lim.summary["max_jerk_mps3"] == pytest.approx(jerk)
    assert lim.summary["travel_time_s"] > free.summary["travel_time_s"]


@pytest.mark.parametrize("rate_max", ["default", None])
def test_steering_angle_bound_is_diagnosed(rate_max):
    """The 17 m fillet needs about 40 deg of nose-wheel angle: 30 deg is too little (with the
    default steering rate bound, and with the angle bound alone)."""
    p = Params().replace("aircraft", steering_angle_max=np.radians(30.0))
    if rate_max is None:
        p = p.replace("aircraft", steering_rate_max=None)
    with pytest.raises(InfeasibleError, match=r"turn at s = .* needs nose-wheel steering \d+ "
                                              r"deg > aircraft.steering_angle_max = 30 deg"):
        plan_route(_corner(), p)
