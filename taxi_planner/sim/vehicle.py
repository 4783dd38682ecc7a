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
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

from ..compiled import compiled
from ..params import Params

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
        """The state as a tuple, in the order of STATE (the fields')."""
        return (self.x, self.y, self.psi, self.vx, self.vy, self.r, self.theta_l,
                self.theta_r, self.fuel, self.dist)


STATE = tuple(f.name for f in fields(State))  # the order of every state tuple here


@dataclass(frozen=True)
class Command:
    torque_l: float  # N m, requested
    torque_r: float  # N m, requested
    steering: float  # rad, nose-gear angle delta
    parked: bool = False  # wheel brakes hold the aircraft at rest (motors off)
    brake: float = 0.0  # N >= 0, wheel-brake force against the motion (a hold's stop)


class Coefficients(NamedTuple):
    """The parameters the equations of motion read, as plain floats (SI units), taken from
    Params once (`of`), so that the compiled kernels below can read them."""

    mass: float  # kg
    yaw_inertia: float  # kg m^2
    wheel_radius: float  # m
    half_track: float  # m
    nose_x: float  # m, nose gear ahead of the centre of gravity
    main_x: float  # m, main gear behind it
    nose_stiffness: float  # N/rad
    main_stiffness: float  # N/rad
    nose_cap: float  # N: the nose tyre's force bound, mu times its static load (eq. 6)
    main_cap: float  # N
    rolling: float  # N
    torque_max: float  # N m
    power_max: float  # W
    heat: float  # degC/s per (N m)^2
    cooling: float  # 1/s
    ambient: float  # degC
    idle_fuel: float  # kg/s
    fuel_per_watt: float  # kg/J

    @classmethod
    def of(cls, params: Params) -> Coefficients:
        ac, mo, apu = params.aircraft, params.motor, params.apu
        weight = ac.friction_coefficient * ac.mass * ac.gravity
        return cls(ac.mass, ac.yaw_inertia, ac.wheel_radius, ac.half_track, ac.nose_gear_x,
                   ac.main_gear_x, ac.nose_cornering_stiffness, ac.main_cornering_stiffness,
                   ac.main_gear_x / (ac.nose_gear_x + ac.main_gear_x) * weight,
                   ac.main_force_max, ac.rolling_resistance, mo.torque_max, mo.power_max,
                   mo.heat_coefficient, mo.cooling_coefficient, mo.ambient_temperature,
                   apu.idle_fuel_flow, apu.fuel_per_watt)


_last: tuple = (None, None)  # the last Params and its coefficients (the mock reuses one)


def _coefficients(params: Params) -> Coefficients:
    global _last
    seen, coefficients = _last
    if seen is not params:
        coefficients = Coefficients.of(params)
        _last = (params, coefficients)
    return coefficients


@compiled
def _limit(torque: float, omega: float, torque_max: float, power_max: float) -> float:
    """Eq. (11) and the exact power bound (12) |T omega| <= P_max on a requested torque."""
    cap = torque_max if abs(omega) <= 1e-9 else min(torque_max, power_max / abs(omega))
    return -cap if torque < -cap else cap if torque > cap else torque


def limit_torque(torque: float, omega: float, params: Params) -> float:
    """Apply eq. (11) and the exact power bound (12) |T omega| <= P_max."""
    return _limit(torque, omega, params.motor.torque_max, params.motor.power_max)


@compiled
def _wheel_speeds(vx: float, r: float, half_track: float,
                  wheel_radius: float) -> tuple[float, float]:
    return (vx - half_track * r) / wheel_radius, (vx + half_track * r) / wheel_radius


def wheel_speeds(vx: float, r: float, params: Params) -> tuple[float, float]:
    """omega_l, omega_r in rad/s, with the yaw motion (left wheel at +a)."""
    return _wheel_speeds(vx, r, params.aircraft.half_track, params.aircraft.wheel_radius)


@compiled
def _sat(value: float, cap: float) -> float:
    return -cap if value < -cap else cap if value > cap else value


def derivatives(s: tuple, cmd: Command, params: Params, resistive_force: float = 0.0) -> tuple:
    """Time derivative of the state tuple (order STATE); `resistive_force` (N) acts
    along -x body (a headwind or an upslope; negative: a tailwind or a downslope)."""
    return _derivatives(s, cmd.torque_l, cmd.torque_r, cmd.steering, cmd.brake, cmd.parked,
                        _coefficients(params), resistive_force)


@compiled
def _derivatives(s: tuple, torque_l: float, torque_r: float, delta: float, brake: float,
                 parked: bool, c: Coefficients, resistive_force: float) -> tuple:
    """derivatives() on plain values: the command's torques (N m), steering (rad), brake
    force (N) and parked flag."""
    _, _, psi, vx, vy, r, th_l, th_r, _, _ = s
    if parked:  # at rest on the brakes: the motors cool, the APU idles, nothing moves
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -c.cooling * (th_l - c.ambient),
                -c.cooling * (th_r - c.ambient), c.idle_fuel, 0.0)
    vxs = max(vx, 1e-3)
    om_l, om_r = _wheel_speeds(vx, r, c.half_track, c.wheel_radius)
    t_l = _limit(torque_l, om_l, c.torque_max, c.power_max)  # eqs. (11)-(12)
    t_r = _limit(torque_r, om_r, c.torque_max, c.power_max)
    alpha_f = delta - math.atan2(vy + c.nose_x * r, vxs)  # eq. (4)
    alpha_l = -math.atan2(vy - c.main_x * r, vxs - c.half_track * r)  # eq. (5)
    alpha_r = -math.atan2(vy - c.main_x * r, vxs + c.half_track * r)
    f_cf = _sat(c.nose_stiffness * alpha_f, c.nose_cap)  # eq. (6)
    f_yl = _sat(c.main_stiffness * alpha_l, c.main_cap)
    f_yr = _sat(c.main_stiffness * alpha_r, c.main_cap)
    fade = math.tanh(vx / V_CREEP)  # rolling resistance and brakes fade in at creep speed
    cos_d, sin_d = math.cos(delta), math.sin(delta)
    fx = (-f_cf * sin_d + (t_l + t_r) / c.wheel_radius - c.rolling * fade  # eq. (1)
          - resistive_force - brake * fade)
    fy = f_yl + f_yr + f_cf * cos_d  # eq. (2)
    mz = (c.nose_x * f_cf * cos_d  # eq. (3)
          + c.half_track * (t_r - t_l) / c.wheel_radius - c.main_x * (f_yl + f_yr))
    cos_p, sin_p = math.cos(psi), math.sin(psi)
    dth_l = c.heat * t_l**2 - c.cooling * (th_l - c.ambient)  # eq. (13)
    dth_r = c.heat * t_r**2 - c.cooling * (th_r - c.ambient)
    drive = max(0.0, t_l * om_l) + max(0.0, t_r * om_r)
    dfuel = c.idle_fuel + c.fuel_per_watt * drive  # eq. (14)
    return (vx * cos_p - vy * sin_p, vx * sin_p + vy * cos_p, r, fx / c.mass + r * vy,
            fy / c.mass - r * vx, mz / c.yaw_inertia, dth_l, dth_r, dfuel, math.hypot(vx, vy))


@compiled
def _shift(s: tuple, k: tuple, h: float) -> tuple:
    """s + h k for the 10-element state tuples (written out: numba builds no tuple from a
    generator)."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3],
            s[4] + h * k[4], s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7],
            s[8] + h * k[8], s[9] + h * k[9])


@compiled
def _rk4(s: tuple, torque_l: float, torque_r: float, delta: float, brake: float,
         parked: bool, c: Coefficients, resistive_force: float, h: float, n: int) -> tuple:
    """n classical RK4 steps of h seconds from the state tuple s, the command held."""
    for _ in range(n):
        k1 = _derivatives(s, torque_l, torque_r, delta, brake, parked, c, resistive_force)
        k2 = _derivatives(_shift(s, k1, 0.5 * h), torque_l, torque_r, delta, brake, parked, c,
                          resistive_force)
        k3 = _derivatives(_shift(s, k2, 0.5 * h), torque_l, torque_r, delta, brake, parked, c,
                          resistive_force)
        k4 = _derivatives(_shift(s, k3, h), torque_l, torque_r, delta, brake, parked, c,
                          resistive_force)
        s = _shift(_shift(_shift(_shift(s, k1, h / 6.0), k2, h / 3.0), k3, h / 3.0), k4, h / 6.0)
    return s


def warm_up() -> None:
    """Compile the step kernel now (with numba: about 2 s the first time, then 0.6 s to load
    it from numba's cache), so that a running simulation does not stall on its first step."""
    rk4_step(State(), Command(0.0, 0.0, 0.0), 0.01, Params())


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
    return State(*_rk4(state.as_tuple(), float(cmd.torque_l), float(cmd.torque_r),
                       float(cmd.steering), float(cmd.brake), bool(cmd.parked),
                       _coefficients(params), float(resistive_force), dt / n, n))
