"""The paper's zero-sideslip model, written again from the paper for the test oracles.

Nothing here imports taxi_planner.model or taxi_planner.solve: the oracles must check the
planner's model as well as its solver. Only the parameter values (Params) and the grid
(s, curvature, curvature rate, speed limits) are shared with the planner.

Frame: x along the path tangent, y to the left, yaw positive to the left (the paper's T(p) of
eq. (8) flips y; with y to the left the centripetal force of a left turn is +m kappa b).
With v_y = 0 (Sec. II) the yaw rate is r = kappa v, the CG acceleration is (a, kappa b) and
the yaw acceleration kappa' b + kappa a, with b = v^2 and a = b'/2 (eqs. 16-20).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taxi_planner.params import Params


@dataclass(frozen=True)
class Efforts:
    """(T_l, T_r, F_yf) = P a + Q b + W per point, columns (T_l [N m], T_r [N m], F_yf [N])."""

    P: np.ndarray
    Q: np.ndarray
    W: np.ndarray

    def at(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self.P * a[:, None] + self.Q * b[:, None] + self.W


def main_gear_forces(curvature: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """F_yl, F_yr in N from eq. (5) with its leading minus (model notes 1) and eq. (6).

    v_y = 0, r = kappa v: alpha_l = -atan((0 - b_h kappa v) / (v - a kappa v)), the speed
    cancels. Saturation at F_yi,max = 1/2 b_f / (b_f + b_h) mu m g (Sec. IV).
    """
    ac = params.aircraft
    alpha_l = -np.arctan(-ac.main_gear_x * curvature / (1 - ac.half_track * curvature))
    alpha_r = -np.arctan(-ac.main_gear_x * curvature / (1 + ac.half_track * curvature))
    cap = (0.5 * ac.nose_gear_x / (ac.nose_gear_x + ac.main_gear_x)
           * ac.friction_coefficient * ac.mass * ac.gravity)
    c = ac.main_cornering_stiffness
    return np.clip(c * alpha_l, -cap, cap), np.clip(c * alpha_r, -cap, cap)


def efforts(curvature: np.ndarray, curvature_rate: np.ndarray, params: Params) -> Efforts:
    """Eqs. (23)-(25) solved for the efforts at each point, as a 3 x 3 linear system.

    (23) m a = (T_l + T_r) / R_R - F_r, F_r = mu_R m g
    (24) m kappa b = F_yf + F_yl + F_yr
    (25) J_z (kappa' b + kappa a) = b_f F_yf + a (T_r - T_l) / R_R - b_h (F_yl + F_yr)
    """
    ac = params.aircraft
    n = curvature.size
    m, rr, jz = ac.mass, ac.wheel_radius, ac.yaw_inertia
    f_r = ac.rolling_coefficient * m * ac.gravity
    f_main = np.sum(main_gear_forces(curvature, params), axis=0)
    lhs = np.array([[1 / rr, 1 / rr, 0.0],
                    [0.0, 0.0, 1.0],
                    [-ac.half_track / rr, ac.half_track / rr, ac.nose_gear_x]])
    inv = np.linalg.inv(lhs)
    zero, one = np.zeros(n), np.ones(n)
    rhs_a = np.column_stack([m * one, zero, jz * curvature])
    rhs_b = np.column_stack([zero, m * curvature, jz * curvature_rate])
    rhs_c = np.column_stack([f_r * one, -f_main, ac.main_gear_x * f_main])
    return Efforts(rhs_a @ inv.T, rhs_b @ inv.T, rhs_c @ inv.T)


def power_line(b: np.ndarray, params: Params) -> np.ndarray:
    """Eq. (28): the torque bound T_max - k_P (b - b_P) in N m."""
    mo = params.motor
    return mo.torque_max - mo.power_slope * (b - mo.power_knee)


def interval_times(s: np.ndarray, b: np.ndarray) -> np.ndarray:
    """2 ds / (sqrt b_i + sqrt b_i+1) in s: constant acceleration per interval (notes 5)."""
    v = np.sqrt(np.maximum(b, 0.0))
    return 2 * np.diff(s) / (v[:-1] + v[1:])


def objective(s: np.ndarray, b: np.ndarray, torque_l: np.ndarray, torque_r: np.ndarray,
              params: Params, epsilon: float) -> dict[str, float]:
    """eps C_T + (1 - eps) C_F, eqs. (30), (32) and (33), for node speeds b and torques held
    over each interval (one per interval): the drive part sum of c_1 / R_R T^+ ds.

    Also the heat (29) per motor, dt T^2 per interval.
    """
    apu, rr = params.apu, params.aircraft.wheel_radius
    dt = interval_times(s, b)
    time = float(dt.sum())
    plus = np.maximum(torque_l, 0) + np.maximum(torque_r, 0)
    drive = float(apu.fuel_per_watt / rr * np.sum(np.diff(s) * plus))
    fuel = apu.idle_fuel_flow * time + drive
    heat = [float(np.sum(dt * t**2)) for t in (torque_l, torque_r)]
    return {"objective": epsilon * time + (1 - epsilon) * fuel, "time": time, "fuel": fuel,
            "drive_fuel": drive, "heat_left": heat[0], "heat_right": heat[1]}


def sideslip_residuals(a, b, torque_l, torque_r, nose_force, curvature, curvature_rate,
                       beta, dbeta, ddbeta, params: Params) -> np.ndarray:
    """Residuals of eqs. (23)-(25) in N, N, N m for a prescribed sideslip beta(s) (model
    notes 4), the nose force's longitudinal component neglected as in the plan:

    a_x = a cos(beta) - kappa b sin(beta), a_y = a sin(beta) + kappa b cos(beta),
    yaw acceleration (kappa' - beta'') b + (kappa - beta') a,
    alpha_l,r = -atan((sin(beta) - b_h (kappa - beta')) / (cos(beta) -/+ a (kappa - beta'))).
    """
    ac = params.aircraft
    rho = curvature - dbeta
    num = np.sin(beta) - ac.main_gear_x * rho
    cap = (0.5 * ac.nose_gear_x / (ac.nose_gear_x + ac.main_gear_x)
           * ac.friction_coefficient * ac.mass * ac.gravity)
    c = ac.main_cornering_stiffness
    f_l = np.clip(-c * np.arctan(num / (np.cos(beta) - ac.half_track * rho)), -cap, cap)
    f_r = np.clip(-c * np.arctan(num / (np.cos(beta) + ac.half_track * rho)), -cap, cap)
    a_x = a * np.cos(beta) - curvature * b * np.sin(beta)
    a_y = a * np.sin(beta) + curvature * b * np.cos(beta)
    yaw = (curvature_rate - ddbeta) * b + rho * a
    f_roll = ac.rolling_coefficient * ac.mass * ac.gravity
    rr = ac.wheel_radius
    return np.stack([
        ac.mass * a_x - ((torque_l + torque_r) / rr - f_roll),
        ac.mass * a_y - (nose_force + f_l + f_r),
        ac.yaw_inertia * yaw - (ac.nose_gear_x * nose_force
                                + ac.half_track * (torque_r - torque_l) / rr
                                - ac.main_gear_x * (f_l + f_r))])


def wheel_powers(torque_l, torque_r, v, curvature, params: Params):
    """T omega per motor in W, eq. (12), with the wheel speeds (v -/+ a r) / R_R, r = kappa v
    (the yaw motion included, as the exact power model does)."""
    ac = params.aircraft
    return (torque_l * v * (1 - ac.half_track * curvature) / ac.wheel_radius,
            torque_r * v * (1 + ac.half_track * curvature) / ac.wheel_radius)
