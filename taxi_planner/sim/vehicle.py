"""The full nonlinear vehicle, for the mock aircraft: eqs. (1)-(6), (11)-(14).

Unlike the planner's model, sideslip is free: v_y and the yaw rate r are states, every tyre
slip comes from eqs. (4)-(5) with atan2, tyre forces saturate (eq. 6, the nose tyre at
mu times its static load), the nose force acts longitudinally too (-F_cf sin(delta) in
eq. 1), wheel speeds include the yaw motion, and the motor limits are the exact (11)-(12).
Integrated by fixed-step RK4; at very low speed the step is split so that the stiff
lateral tyre mode (rate about c_r / (m v_x)) stays stable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..params import Params

STATE = ("x", "y", "psi", "vx", "vy", "r", "theta_l", "theta_r", "fuel", "dist")
V_CREEP = 0.05  # m/s: rolling resistance fades in below this speed (smooth sign)


@dataclass(frozen=True)
class State:
    x: float = 0.0  # m
    y: float = 0.0  # m
    psi: float = 0.0  # rad, yaw
    vx: float = 0.1  # m/s, body longitudinal
    vy: float = 0.0  # m/s, body lateral
    r: float = 0.0  # rad/s, yaw rate
    theta_l: float = 15.0  # degC
    theta_r: float = 15.0  # degC
    fuel: float = 0.0  # kg used
    dist: float = 0.0  # m travelled

    def as_tuple(self) -> tuple[float, ...]:
        return tuple(getattr(self, k) for k in STATE)


@dataclass(frozen=True)
class Command:
    torque_l: float  # N m, requested
    torque_r: float  # N m, requested
    steering: float  # rad, nose-gear angle delta
    parked: bool = False  # wheel brakes hold the aircraft at rest (motors off)
    brake: float = 0.0  # N >= 0, wheel-brake force against the motion (a hold's stop)


def limit_torque(torque: float, omega: float, params: Params) -> float:
    """Apply eq. (11) and the exact power bound (12) |T omega| <= P_max."""
    mo = params.motor
    cap = mo.torque_max
    if abs(omega) > 1e-9:
        cap = min(cap, mo.power_max / abs(omega))
    return max(-cap, min(cap, torque))


def wheel_speeds(vx: float, r: float, params: Params) -> tuple[float, float]:
    """omega_l, omega_r in rad/s, with the yaw motion (left wheel at +a)."""
    ac = params.aircraft
    return (vx - ac.half_track * r) / ac.wheel_radius, (vx + ac.half_track * r) / ac.wheel_radius


def _sat(value: float, cap: float) -> float:
    return max(-cap, min(cap, value))


def _parked(s: tuple, params: Params) -> tuple:
    """At rest on the brakes: the motors cool, the APU idles, nothing moves."""
    mo = params.motor
    cool_l = -mo.cooling_coefficient * (s[6] - mo.ambient_temperature)
    cool_r = -mo.cooling_coefficient * (s[7] - mo.ambient_temperature)
    return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, cool_l, cool_r, params.apu.idle_fuel_flow, 0.0)


def derivatives(s: tuple, cmd: Command, params: Params, resistive_force: float = 0.0) -> tuple:
    """Time derivative of the state tuple (order STATE); `resistive_force` (N) acts along -x
    body (a headwind or an upslope; negative: a tailwind or a downslope)."""
    if cmd.parked:
        return _parked(s, params)
    ac, mo, apu = params.aircraft, params.motor, params.apu
    _, _, psi, vx, vy, r, th_l, th_r, _, _ = s
    vxs = max(vx, 1e-3)
    om_l, om_r = wheel_speeds(vx, r, params)
    t_l = limit_torque(cmd.torque_l, om_l, params)
    t_r = limit_torque(cmd.torque_r, om_r, params)
    delta = cmd.steering
    alpha_f = delta - math.atan2(vy + ac.nose_gear_x * r, vxs)  # eq. (4)
    alpha_l = -math.atan2(vy - ac.main_gear_x * r, vxs - ac.half_track * r)  # eq. (5)
    alpha_r = -math.atan2(vy - ac.main_gear_x * r, vxs + ac.half_track * r)
    weight = ac.friction_coefficient * ac.mass * ac.gravity
    nose_cap = ac.main_gear_x / (ac.nose_gear_x + ac.main_gear_x) * weight
    f_cf = _sat(ac.nose_cornering_stiffness * alpha_f, nose_cap)  # eq. (6)
    f_yl = _sat(ac.main_cornering_stiffness * alpha_l, ac.main_force_max)
    f_yr = _sat(ac.main_cornering_stiffness * alpha_r, ac.main_force_max)
    f_roll = ac.rolling_resistance * math.tanh(vx / V_CREEP)
    f_brake = cmd.brake * math.tanh(vx / V_CREEP)  # fades in at creep speed, as F_r
    fx = (-f_cf * math.sin(delta) + (t_l + t_r) / ac.wheel_radius - f_roll  # eq. (1)
          - resistive_force - f_brake)
    fy = f_yl + f_yr + f_cf * math.cos(delta)  # eq. (2)
    mz = (ac.nose_gear_x * f_cf * math.cos(delta)  # eq. (3)
          + ac.half_track * (t_r - t_l) / ac.wheel_radius - ac.main_gear_x * (f_yl + f_yr))
    dvx = fx / ac.mass + r * vy
    dvy = fy / ac.mass - r * vx
    dr = mz / ac.yaw_inertia
    c, sn = math.cos(psi), math.sin(psi)
    dth_l = mo.heat_coefficient * t_l**2 - mo.cooling_coefficient * (th_l - mo.ambient_temperature)
    dth_r = mo.heat_coefficient * t_r**2 - mo.cooling_coefficient * (th_r - mo.ambient_temperature)
    drive = max(0.0, t_l * om_l) + max(0.0, t_r * om_r)
    dfuel = apu.idle_fuel_flow + apu.fuel_per_watt * drive  # eq. (14)
    return (vx * c - vy * sn, vx * sn + vy * c, r, dvx, dvy, dr, dth_l, dth_r, dfuel,
            math.hypot(vx, vy))


def _substeps(state: State, dt: float, params: Params) -> int:
    ac = params.aircraft
    rate = 2.0 * ac.main_cornering_stiffness / (ac.mass * max(abs(state.vx), 0.02))
    return max(1, math.ceil(dt * rate / 1.0))


def rk4_step(state: State, cmd: Command, dt: float, params: Params,
             resistive_force: float = 0.0) -> State:
    """Advance by dt seconds (split into stable sub-steps at low speed). A parked command
    first sets the velocities to zero (the brakes hold the aircraft)."""
    if cmd.parked:
        state = replace(state, vx=0.0, vy=0.0, r=0.0)
    n = 1 if cmd.parked else _substeps(state, dt, params)
    h, f = dt / n, resistive_force
    s = state.as_tuple()
    for _ in range(n):
        k1 = derivatives(s, cmd, params, f)
        k2 = derivatives(tuple(a + 0.5 * h * b for a, b in zip(s, k1)), cmd, params, f)
        k3 = derivatives(tuple(a + 0.5 * h * b for a, b in zip(s, k2)), cmd, params, f)
        k4 = derivatives(tuple(a + h * b for a, b in zip(s, k3)), cmd, params, f)
        s = tuple(a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
                  for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))
    return replace(state, **dict(zip(STATE, s)))
