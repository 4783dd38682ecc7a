"""The mock aircraft (full nonlinear model) drives plans: executed vs planned."""

import numpy as np
import pytest

from taxi_planner.apps.table2 import HEAT_LIMIT_HT
from taxi_planner.compiled import HAVE_NUMBA
from taxi_planner.params import Params
from taxi_planner.plan import plan_route, resample
from taxi_planner.route.geometry import SmoothPath
from taxi_planner.route.load import RouteInput
from taxi_planner.route.prepare import prepare_route
from taxi_planner.sim.tracking import MockAircraft, Reference, run_closed_loop
from taxi_planner.sim.vehicle import (
    STATE,
    V_CREEP,
    Coefficients,
    Command,
    State,
    derivatives,
    limit_torque,
    rk4_step,
    wheel_speeds,
)


def drive(plan, route):
    mock = MockAircraft(plan.params, SmoothPath(route.x, route.y),
                        Reference.from_resampled(resample(plan, 0.5)))
    return run_closed_loop(mock)


def check_tolerances(plan, out):
    """Time 2 %, total fuel 3 %, drive fuel (total minus idle) 2 %, end 5 m, cross-track 1.5 m.

    Idle fuel is c_0 times the time, about 70 % of the total; the drive part is what the
    motors and the plan decide, so it is judged on its own."""
    s = plan.summary
    assert out["travel_time_s"] == pytest.approx(s["travel_time_s"], rel=0.02)
    assert out["fuel_kg"] == pytest.approx(s["fuel_kg"], rel=0.03)
    drive = out["fuel_kg"] - plan.params.apu.idle_fuel_flow * out["travel_time_s"]
    assert drive == pytest.approx(s["fuel_drive_kg"], rel=0.02)
    assert out["final_position_error_m"] < 5.0
    assert out["max_cross_track_error_m"] < 1.5


@pytest.fixture(scope="module")
def executed_C(reference_route, plan_C):
    return drive(plan_C, reference_route)


def test_reference_route_closed_loop(plan_C, executed_C):
    check_tolerances(plan_C, executed_C)
    temps = executed_C["max_motor_temperature_c"]
    amb = plan_C.params.motor.ambient_temperature
    assert temps["left"] > amb + 10 and temps["right"] > amb + 10
    # the plan's own eq. (13) prediction and the simulated motor agree to a few kelvin
    assert temps["right"] == pytest.approx(plan_C.temperature_right.max(), abs=5.0)


def test_heat_limit_keeps_motors_cooler(reference_route, plan_HC, executed_C):
    out = drive(plan_HC, reference_route)
    check_tolerances(plan_HC, out)
    hot, cool = executed_C["max_motor_temperature_c"], out["max_motor_temperature_c"]
    assert max(cool.values()) < max(hot.values())
    assert plan_HC.heat_limit == HEAT_LIMIT_HT


def test_straight_coast_matches_rolling_resistance():
    """No torque, no steering: the nonlinear vehicle decelerates at exactly mu_R g."""
    p = Params()
    state = State(vx=10.0)
    for _ in range(100):
        state = rk4_step(state, Command(0.0, 0.0, 0.0), 0.01, p)
    decel = (10.0 - state.vx) / 1.0
    assert decel == pytest.approx(p.aircraft.rolling_coefficient * p.aircraft.gravity, rel=1e-3)
    assert abs(state.vy) < 1e-9 and abs(state.y) < 1e-9
    assert state.fuel == pytest.approx(p.apu.idle_fuel_flow * 1.0, rel=1e-9)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed: only the Python path exists")
def test_compiled_vehicle_equals_its_python():
    """numba's machine code of the RK4 step and the plain Python it compiles give the same
    state, over random states and commands: turning, power-limited, braking and parked."""
    from taxi_planner.sim.vehicle import _rk4

    rng = np.random.default_rng(5)
    c = Coefficients.of(Params())
    for k in range(200):
        s = (*rng.uniform(-500, 500, 2), rng.uniform(-3, 3), rng.uniform(0.0, 15.0),
             rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2), *rng.uniform(15, 150, 2),
             rng.uniform(0, 10), rng.uniform(0, 3000))
        args = (tuple(float(v) for v in s), *(float(v) for v in rng.uniform(-2e4, 2e4, 2)),
                float(rng.uniform(-1.2, 1.2)), float(rng.uniform(0, 5e4) * (k % 3 == 0)),
                bool(k % 7 == 0), c, float(rng.uniform(-2e3, 2e3)), 0.005, 2)
        np.testing.assert_allclose(_rk4(*args), _rk4.py_func(*args), rtol=1e-12, atol=1e-12)


def test_reference_reads_as_np_interp_of_each_setpoint():
    """Reference.at (a bisection and scalar interpolation) against np.interp of each array:
    before the start, at and between samples (uneven steps), and held after the end."""
    rng = np.random.default_rng(11)
    t = np.cumsum(np.concatenate([[0.0], rng.uniform(0.1, 1.0, 40)]))
    cols = rng.normal(size=(5, t.size))
    ref = Reference(t, *cols)
    for q in np.concatenate([[-1.0, 0.0], t[1:-1], rng.uniform(0, t[-1], 200)]):
        want = [np.interp(q, t, c) for c in cols]
        np.testing.assert_allclose(ref.at(q), want, rtol=1e-12, atol=1e-12)
    assert ref.at(t[-1] + 5.0) == (cols[0][-1], 0.0, 0.0, 0.0, cols[4][-1])


def test_tyre_saturation_and_creep_in_closed_form():
    """Eq. (6)'s bounds and the creep fade, from single derivative evaluations: with no yaw
    and no sideslip only the nose tyre slips, and at 0.5 rad of steering it saturates at mu
    times its static load m g b_r / (b_f + b_r); 2 m/s of sideslip at 5 m/s saturates both
    main tyres at main_force_max; coasting at V_CREEP the rolling resistance is tanh(1) of its
    value."""
    p = Params()
    ac = p.aircraft
    delta = 0.5
    d = dict(zip(STATE, derivatives(State(vx=5.0).as_tuple(), Command(0.0, 0.0, delta), p)))
    nose_cap = ac.friction_coefficient * ac.mass * ac.gravity * ac.main_gear_x / (
        ac.nose_gear_x + ac.main_gear_x)
    assert d["vy"] * ac.mass == pytest.approx(nose_cap * np.cos(delta), rel=1e-12)
    d = dict(zip(STATE, derivatives(State(vx=5.0, vy=-2.0).as_tuple(), Command(0.0, 0.0, 0.0),
                                    p)))
    nose = ac.nose_cornering_stiffness * np.arctan2(2.0, 5.0)  # 0.38 rad: below its cap
    assert d["vy"] * ac.mass == pytest.approx(2 * ac.main_force_max + nose, rel=1e-12)
    d = dict(zip(STATE, derivatives(State(vx=V_CREEP).as_tuple(), Command(0.0, 0.0, 0.0), p)))
    assert -d["vx"] * ac.mass == pytest.approx(ac.rolling_resistance * np.tanh(1.0), rel=1e-12)


def test_motor_limits_are_exact():
    p = Params()
    mo = p.motor
    assert limit_torque(1e9, 0.0, p) == mo.torque_max
    omega = 20.0
    assert limit_torque(1e9, omega, p) == pytest.approx(mo.power_max / omega)
    assert limit_torque(-1e9, omega, p) == pytest.approx(-mo.power_max / omega)


def test_steady_turn_settles_with_sideslip():
    """Constant steering at constant speed: the free-sideslip model settles to the steady
    turn of the linear-tyre closed form. With v_y, r steady, eqs. (2)-(3) give the main gear
    m r u b_f / L and the nose m r u b_h / L (L = b_f + b_h), so with small angles
    delta = L / R + m u^2 / (L R) (b_h / c_f - b_f / (2 c_r)): R = 276.4 m at u = 4.97 m/s
    (the kinematic L / delta = 254 m, plus understeer)."""
    p = Params()
    ac = p.aircraft
    fr = ac.rolling_resistance * ac.wheel_radius / 2
    state = State(vx=5.0)
    delta = 0.05
    for _ in range(6000):
        state = rk4_step(state, Command(fr, fr, delta), 0.01, p)
    assert state.r > 0
    radius = np.hypot(state.vx, state.vy) / state.r
    u, wheelbase = state.vx, ac.nose_gear_x + ac.main_gear_x
    understeer = ac.mass / wheelbase * (ac.main_gear_x / ac.nose_cornering_stiffness
                                        - ac.nose_gear_x / (2 * ac.main_cornering_stiffness))
    assert radius == pytest.approx((wheelbase + understeer * u * u) / delta, rel=2e-3)
    # the CG slips outward-forward by b_h / R minus the main-gear slip angle
    beta = np.arctan2(state.vy, state.vx)
    alpha_main = ac.mass * u * u / radius * ac.nose_gear_x / wheelbase / (
        2 * ac.main_cornering_stiffness)
    assert beta == pytest.approx(ac.main_gear_x / radius - alpha_main, rel=0.02)


def test_straight_acceleration_at_full_torque_closed_form():
    """Both motors at T_max below the power knee: dv/dt = (2 T_max / R_R - F_r) / m exactly
    (no steering, no slip), and the APU burns c_0 + c_1 2 T_max v / R_R, eq. (14)."""
    p = Params()
    ac, mo, apu = p.aircraft, p.motor, p.apu
    state = State(vx=2.0)
    for _ in range(100):
        state = rk4_step(state, Command(mo.torque_max, mo.torque_max, 0.0), 0.01, p)
    acc = (2 * mo.torque_max / ac.wheel_radius - ac.rolling_resistance) / ac.mass
    assert state.vx == pytest.approx(2.0 + acc, rel=1e-9)
    assert state.dist == pytest.approx(2.0 + acc / 2, rel=1e-9)
    power = 2 * mo.torque_max / ac.wheel_radius * (2.0 + acc / 2)  # mean of T omega over 1 s
    assert state.fuel == pytest.approx(apu.idle_fuel_flow + apu.fuel_per_watt * power, rel=1e-9)
    theta = mo.ambient_temperature + mo.heat_coefficient * mo.torque_max**2 * (
        1 - np.exp(-mo.cooling_coefficient)) / mo.cooling_coefficient  # eq. (13), exact
    assert state.theta_l == pytest.approx(theta, rel=1e-9)
    assert abs(state.r) < 1e-12 and abs(state.vy) < 1e-12


def test_differential_torque_yaws_toward_the_stronger_side():
    """From straight rolling (no slip, no steering) a torque difference gives exactly
    J_z dr/dt = a (T_r - T_l) / R_R, eq. (3): more torque on the right turns left (r > 0)."""
    p = Params()
    ac = p.aircraft
    diff = 2000.0
    state = State(vx=5.0)
    derivs = dict(zip(STATE, derivatives(state.as_tuple(), Command(-diff / 2, diff / 2, 0.0), p)))
    assert derivs["r"] == pytest.approx(ac.half_track * diff / ac.wheel_radius / ac.yaw_inertia,
                                        rel=1e-12)
    assert derivs["vx"] == pytest.approx(-ac.rolling_resistance / ac.mass, rel=1e-9)
    # a steering step from straight rolling: the nose tyre's slip is delta, eq. (4), and its
    # force c_f delta enters eqs. (1)-(3) through cos and sin of delta
    delta, torque = 0.04, 1500.0
    derivs = dict(zip(STATE, derivatives(state.as_tuple(), Command(torque, torque, delta), p)))
    f_cf = ac.nose_cornering_stiffness * delta
    assert derivs["vx"] == pytest.approx((-f_cf * np.sin(delta) + 2 * torque / ac.wheel_radius
                                          - ac.rolling_resistance) / ac.mass, rel=1e-9)
    assert derivs["vy"] == pytest.approx(f_cf * np.cos(delta) / ac.mass, rel=1e-9)
    assert derivs["r"] == pytest.approx(ac.nose_gear_x * f_cf * np.cos(delta) / ac.yaw_inertia,
                                        rel=1e-9)
    # and the wheel speeds carry the yaw motion: the inner (left) wheel is slower
    om_l, om_r = wheel_speeds(5.0, 0.1, p)
    assert (om_l, om_r) == pytest.approx(((5.0 - 0.1 * ac.half_track) / ac.wheel_radius,
                                          (5.0 + 0.1 * ac.half_track) / ac.wheel_radius))


def test_corner_with_differential_torque_closed_loop():
    """The default models on a 90 degree polyline corner (R about 16 m): sideslip and
    differential torque in the plan, driven by the nonlinear vehicle within the tolerances."""
    route = RouteInput(np.array([0.0, 250.0, 250.0]), np.array([0.0, 0.0, 250.0]), "corner")
    p = Params()
    plan = plan_route(route, p)
    path = prepare_route(route, p.planner).path
    mock = MockAircraft(p, path, Reference.from_resampled(resample(plan, 0.5)))
    feedback = []
    command = mock.command

    def recording():
        cmd = command()
        feedback.append(cmd.steering - mock.reference.at(mock.time)[4])
        return cmd

    mock.command = recording
    out = run_closed_loop(mock)
    check_tolerances(plan, out)
    # the plan's feed-forward (torques, steering) flies the corner: the steering feedback
    # stays small (observed rms 0.019 rad; 0.048 rad if the vehicle's yaw moment from
    # differential torque had the wrong sign)
    assert np.sqrt(np.mean(np.square(feedback))) < 0.03
    # the turn needs differential torque: the executed motors heat unequally, as planned
    temps = out["max_motor_temperature_c"]
    assert (temps["left"] - temps["right"]) * (plan.temperature_left.max()
                                               - plan.temperature_right.max()) > 0
