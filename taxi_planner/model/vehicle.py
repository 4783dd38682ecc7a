"""The planner's vehicle model along a path (Sec. II-III of the paper).

Everything is a function of the path coordinate s. The speed enters only through
b = v^2 and a = dv/dt = b'/2 (eqs. 17-18). For a sideslip beta(s) fixed in advance
(beta = 0 is the paper's model) the actuator efforts (T_l, T_r, F_yf) are affine in
(a, b) at each point (model notes 2 and 4). SI units throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import compiled
from ..params import Aircraft, Apu, Motor
from ..route.operators import midpoints


@dataclass(frozen=True)
class Sideslip:
    """A prescribed sideslip beta(s) in rad with its derivatives in 1/m and 1/m^2."""

    beta: np.ndarray
    dbeta: np.ndarray
    ddbeta: np.ndarray

    @classmethod
    def zero(cls, n: int) -> Sideslip:
        z = np.zeros(n)
        return cls(z, z, z)


def body_turn_rate(curvature: np.ndarray, slip: Sideslip) -> np.ndarray:
    """Yaw rate per unit speed, r / v = kappa - beta' in 1/m."""
    return curvature - slip.dbeta


def main_gear_slip(curvature: np.ndarray, slip: Sideslip,
                   ac: Aircraft) -> tuple[np.ndarray, np.ndarray]:
    """Slip angles (alpha_l, alpha_r) in rad, eq. (5) with its leading minus (notes 1).

    With v_x = v cos(beta), v_y = v sin(beta), r = (kappa - beta') v the speed cancels.
    The left gear sits at +a (inside of a left turn).
    """
    rho = body_turn_rate(curvature, slip)
    num = np.sin(slip.beta) - ac.main_gear_x * rho
    den_l = np.cos(slip.beta) - ac.half_track * rho
    den_r = np.cos(slip.beta) + ac.half_track * rho
    return -np.arctan(num / den_l), -np.arctan(num / den_r)


def main_gear_forces(curvature: np.ndarray, slip: Sideslip,
                     ac: Aircraft) -> tuple[np.ndarray, np.ndarray]:
    """Lateral forces (F_yl, F_yr) in N: linear tyres saturating at F_yi,max, eq. (6)."""
    alpha_l, alpha_r = main_gear_slip(curvature, slip, ac)
    cap = ac.main_force_max
    c = ac.main_cornering_stiffness
    return np.clip(c * alpha_l, -cap, cap), np.clip(c * alpha_r, -cap, cap)


def _main_force(curvature: np.ndarray, slip: Sideslip, ac: Aircraft) -> np.ndarray:
    """F_yl + F_yr in N, added from 0 as sum() adds them (a zero force sums to +0, not -0)."""
    f_l, f_r = main_gear_forces(curvature, slip, ac)
    return 0 + f_l + f_r


def nose_kinematic_angle(curvature: np.ndarray, slip: Sideslip, ac: Aircraft) -> np.ndarray:
    """atan((v_y + b_f r) / v_x) in rad: the steering angle at zero nose-tyre slip, eq. (4)."""
    rho = body_turn_rate(curvature, slip)
    return np.arctan((np.sin(slip.beta) + ac.nose_gear_x * rho) / np.cos(slip.beta))


@dataclass(frozen=True)
class EffortMap:
    """efforts = A a + B b + C (+ D_beta beta + D_dbeta beta') per point.

    Columns are (T_l [N m], T_r [N m], F_yf [N]). With a prescribed sideslip D_beta and
    D_dbeta are None; with a free one (the sideslip model) the main-gear force is linearised
    in (beta, beta') around the sideslip the map was built at.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D_beta: np.ndarray | None = None
    D_dbeta: np.ndarray | None = None
    D_ddbeta: np.ndarray | None = None

    def efforts(self, a: np.ndarray, b: np.ndarray, slip: Sideslip | None = None) -> np.ndarray:
        """(T_l, T_r, F_yf) per point at accelerations a (m/s^2) and b = v^2 (m^2/s^2), with
        the sideslip's terms where the map has them and a sideslip is given."""
        out = self.A * a[:, None] + self.B * b[:, None] + self.C
        if self.D_beta is not None and slip is not None:
            out = (out + self.D_beta * slip.beta[:, None] + self.D_dbeta * slip.dbeta[:, None]
                   + self.D_ddbeta * slip.ddbeta[:, None])
        return out


def _main_force_slopes(curvature: np.ndarray, slip: Sideslip,
                       ac: Aircraft) -> tuple[np.ndarray, np.ndarray]:
    """d(F_yl + F_yr)/d beta and d/d beta' at the given sideslip (central differences)."""
    h = 1e-6

    def total(beta: np.ndarray, dbeta: np.ndarray) -> np.ndarray:
        return _main_force(curvature, Sideslip(beta, dbeta, slip.ddbeta), ac)

    d_beta = (total(slip.beta + h, slip.dbeta) - total(slip.beta - h, slip.dbeta)) / (2 * h)
    d_dbeta = (total(slip.beta, slip.dbeta + h) - total(slip.beta, slip.dbeta - h)) / (2 * h)
    return d_beta, d_dbeta


def interval_curvature(s: np.ndarray, curvature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(kappa, kappa') per interval: the midpoint curvature and the interval's slope, exact
    where the curvature is linear between grid nodes (the grid has a node at every break)."""
    return midpoints(curvature), np.diff(curvature) / np.diff(s)


def effort_map(curvature: np.ndarray, curvature_rate: np.ndarray, slip: Sideslip,
               ac: Aircraft, free_beta: bool = False, a_hat: np.ndarray | None = None,
               b_hat: np.ndarray | None = None) -> EffortMap:
    """Solve eqs. (23)-(25) for (T_l, T_r, F_yf) as affine functions of (a, b).

    Body-axis CG acceleration for a prescribed beta (model notes 4):
      a_x = a cos(beta) - kappa b sin(beta),  a_y = a sin(beta) + kappa b cos(beta),
      yaw acceleration = (kappa' - beta'') b + (kappa - beta') a.
    """
    n = curvature.size
    cb, sb = np.cos(slip.beta), np.sin(slip.beta)
    f_main = _main_force(curvature, slip, ac)
    m, rr, aw = ac.mass, ac.wheel_radius, ac.half_track
    one, zero = np.ones(n), np.zeros(n)
    # eq. (23): T_l + T_r = R_R (m a_x + F_r)
    sum_a, sum_b = rr * m * cb * one, -rr * m * curvature * sb
    sum_c = rr * ac.rolling_resistance * one
    # eq. (24): F_yf = m a_y - (F_yl + F_yr)
    f_a, f_b, f_c = m * sb * one, m * curvature * cb, -f_main
    # eq. (25): T_r - T_l = (R_R / a) [J_z yaw_acc - b_f F_yf + b_h (F_yl + F_yr)]
    k = rr / aw
    yaw_a, yaw_b = ac.yaw_inertia * body_turn_rate(curvature, slip), \
        ac.yaw_inertia * (curvature_rate - slip.ddbeta)
    d_a = k * (yaw_a - ac.nose_gear_x * f_a)
    d_b = k * (yaw_b - ac.nose_gear_x * f_b)
    d_c = k * (-ac.nose_gear_x * f_c + ac.main_gear_x * f_main) + zero

    def split(s: np.ndarray, d: np.ndarray, f: np.ndarray) -> np.ndarray:
        return np.column_stack([0.5 * (s - d), 0.5 * (s + d), f])

    if not free_beta:
        return EffortMap(split(sum_a, d_a, f_a), split(sum_b, d_b, f_b),
                         split(sum_c, d_c, f_c))
    # free beta (linearised around the map's sideslip and the speeds a_hat, b_hat):
    # F_main = F(beta_hat) + F_beta (beta - beta_hat) + F_dbeta (beta' - beta_hat'), and in
    # the yaw acceleration beta'' b ~ beta_hat'' b + beta'' b_hat - beta_hat'' b_hat (so for
    # beta' a), the terms in a and b being those of the prescribed map above.
    if a_hat is None or b_hat is None:
        raise TypeError("effort_map: free_beta needs a_hat and b_hat")
    m_beta, m_dbeta = _main_force_slopes(curvature, slip, ac)
    shift = -(m_beta * slip.beta + m_dbeta * slip.dbeta)
    f_c = f_c - shift
    j = ac.yaw_inertia

    def through_main(main: np.ndarray) -> np.ndarray:
        # F_yf = ... - F_main; T_diff = k (-b_f F_yf + b_h F_main)
        return split(zero, k * (ac.nose_gear_x + ac.main_gear_x) * main, -main)

    d_c = (k * (-ac.nose_gear_x * f_c + ac.main_gear_x * (f_main + shift))
           + k * j * (slip.dbeta * a_hat + slip.ddbeta * b_hat))
    yaw_dbeta, yaw_ddbeta = split(zero, -k * j * a_hat, zero), split(zero, -k * j * b_hat, zero)
    return EffortMap(split(sum_a, d_a, f_a), split(sum_b, d_b, f_b), split(sum_c, d_c, f_c),
                     through_main(m_beta), through_main(m_dbeta) + yaw_dbeta, yaw_ddbeta)


def dynamics_residuals(a: np.ndarray, b: np.ndarray, torque_l: np.ndarray,
                       torque_r: np.ndarray, nose_force: np.ndarray, curvature: np.ndarray,
                       curvature_rate: np.ndarray, slip: Sideslip,
                       ac: Aircraft) -> np.ndarray:
    """Residuals of eqs. (23), (24) in N and (25) in N m, recomputed from the arrays."""
    cb, sb = np.cos(slip.beta), np.sin(slip.beta)
    f_l, f_r = main_gear_forces(curvature, slip, ac)
    ax = a * cb - curvature * b * sb
    ay = a * sb + curvature * b * cb
    yaw_acc = (curvature_rate - slip.ddbeta) * b + body_turn_rate(curvature, slip) * a
    r23 = ac.mass * ax - ((torque_l + torque_r) / ac.wheel_radius - ac.rolling_resistance)
    r24 = ac.mass * ay - (nose_force + f_l + f_r)
    r25 = ac.yaw_inertia * yaw_acc - (ac.nose_gear_x * nose_force
                                      + ac.half_track * (torque_r - torque_l) / ac.wheel_radius
                                      - ac.main_gear_x * (f_l + f_r))
    return np.stack([r23, r24, r25])


def steering_angle(nose_force: np.ndarray, curvature: np.ndarray, slip: Sideslip,
                   ac: Aircraft) -> np.ndarray:
    """Steering angle delta in rad from the nose lateral force, inverting eq. (4).

    F_yf = F_cf cos(delta) with a linear nose tyre F_cf = c_f alpha_f, so
    delta = phi + F_yf / (c_f cos(delta)); solved by fixed-point iteration.
    """
    phi = nose_kinematic_angle(curvature, slip, ac)
    delta = phi + nose_force / ac.nose_cornering_stiffness
    for _ in range(50):
        new = phi + nose_force / (ac.nose_cornering_stiffness * np.cos(delta))
        if np.max(np.abs(new - delta), initial=0.0) < 1e-12:
            return new
        delta = new
    return delta


def steering_slopes(nose_force: np.ndarray, curvature: np.ndarray, slip: Sideslip,
                    ac: Aircraft) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The steering angle of eq. (4) linearised at (F_yf, beta, beta'):
    delta ~ delta0 + d_force (F_yf - F0) + d_beta (beta - beta0) + d_dbeta (beta' - beta0').

    Returns (delta0 [rad], d_force [rad/N], d_beta [1], d_dbeta [m]). The implicit relation
    delta - F_yf / (c_f cos delta) = phi(beta, beta') is differentiated exactly; phi by
    central differences.
    """
    delta = steering_angle(nose_force, curvature, slip, ac)
    cf = ac.nose_cornering_stiffness
    # d/d delta of [delta - F / (c_f cos delta)]
    slope = 1 - nose_force * np.sin(delta) / (cf * np.cos(delta) ** 2)
    h = 1e-6

    def phi(beta: np.ndarray, dbeta: np.ndarray) -> np.ndarray:
        return nose_kinematic_angle(curvature, Sideslip(beta, dbeta, slip.ddbeta), ac)

    d_phi_beta = (phi(slip.beta + h, slip.dbeta) - phi(slip.beta - h, slip.dbeta)) / (2 * h)
    d_phi_dbeta = (phi(slip.beta, slip.dbeta + h) - phi(slip.beta, slip.dbeta - h)) / (2 * h)
    return (delta, 1 / (cf * np.cos(delta) * slope), d_phi_beta / slope, d_phi_dbeta / slope)


def motor_power(torque: np.ndarray, v: np.ndarray, ac: Aircraft) -> np.ndarray:
    """Mechanical motor power T omega in W with omega = v / R_R, eq. (26)."""
    return torque * v / ac.wheel_radius


def wheel_speed_factors(curvature: np.ndarray, ac: Aircraft) -> tuple[np.ndarray, np.ndarray]:
    """omega / (v / R_R) of the left and right wheel: 1 -/+ a kappa (yaw included)."""
    return 1 - ac.half_track * curvature, 1 + ac.half_track * curvature


def wheel_powers(torque_l: np.ndarray, torque_r: np.ndarray, v: np.ndarray,
                 curvature: np.ndarray, ac: Aircraft) -> tuple[np.ndarray, np.ndarray]:
    """Motor powers (P_l, P_r) in W with the true wheel speeds (1 -/+ a kappa) v / R_R."""
    w_l, w_r = wheel_speed_factors(curvature, ac)
    return motor_power(torque_l, v * w_l, ac), motor_power(torque_r, v * w_r, ac)


def power_torque_limit(b: np.ndarray, curvature: np.ndarray, ac: Aircraft,
                       mo: Motor) -> np.ndarray:
    """Torque in N m that eq. (12) allows the faster wheel at b = v^2:
    P_max R_R / ((1 + a |kappa|) sqrt b)."""
    outer = 1 + ac.half_track * np.abs(curvature)
    return mo.power_max * ac.wheel_radius / (outer * np.sqrt(np.maximum(b, 1e-12)))


def fuel_flow(torque_l: np.ndarray, torque_r: np.ndarray, v: np.ndarray, ac: Aircraft,
              apu: Apu) -> np.ndarray:
    """APU fuel flow in kg/s, eq. (14); braking power is dissipated, not stored."""
    drive = (np.maximum(motor_power(torque_l, v, ac), 0)
             + np.maximum(motor_power(torque_r, v, ac), 0))
    return apu.idle_fuel_flow + apu.fuel_per_watt * drive


def interval_times(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Time per interval in s, 2 ds / (v_i + v_{i+1}): exact for constant acceleration."""
    return 2.0 * np.diff(s) / (v[:-1] + v[1:])


def interval_time_tangent(s: np.ndarray, b_hat: np.ndarray, rest: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent of the interval time dt(b_i, b_i+1) = 2 ds / (sqrt b_i + sqrt b_i+1) at b_hat:
    dt ~ dt0 + g_lo (b_i - b_hat_i) + g_hi (b_i+1 - b_hat_i+1), in s and s/(m^2/s^2).

    dt is convex in b, so the tangent lies below it: a rate bound |dx| <= r_max * tangent is
    a conservative convex restriction of |dx| <= r_max * dt, exact at b_hat.
    rest: node indices where b = 0 is fixed (route.schedule.rest_nodes): dt is not smooth
    there, so dt0 takes sqrt b = 0 exactly and the slope towards such a node is 0.
    """
    root = np.sqrt(np.maximum(b_hat, 1e-8))
    dt0 = interval_times(s, root)
    common = -dt0 / (root[:-1] + root[1:])
    g_lo, g_hi = common / (2 * root[:-1]), common / (2 * root[1:])
    if rest is not None and rest.size:
        at_rest = root.copy()
        at_rest[rest] = 0.0
        dt0 = interval_times(s, at_rest)
        g_lo[rest[rest < g_lo.size]] = 0.0
        g_hi[rest[rest > 0] - 1] = 0.0
    return dt0, g_lo, g_hi


def heat_integral(torque: np.ndarray, dt: np.ndarray) -> float:
    """Heating energy integral of T^2 dt in N^2 m^2 s, eq. (29), for torques held over the
    intervals (one per interval)."""
    return float(np.sum(dt * torque * torque))


def cooling_factors(dt: np.ndarray, motor: Motor) -> tuple[np.ndarray, np.ndarray]:
    """Per interval of eq. (13) solved with constant heating: (decay, gain) with
    theta_k+1 - theta_amb = decay (theta_k - theta_amb) + k_h gain (dt T^2), where
    decay = exp(-k_c dt) and gain = (1 - decay) / (k_c dt) (1 without cooling)."""
    x = motor.cooling_coefficient * dt
    decay = np.exp(-x)
    gain = np.where(x > 1e-12, -np.expm1(-x) / np.maximum(x, 1e-300), 1.0)
    return decay, gain


def temperature(torque: np.ndarray, dt: np.ndarray, motor: Motor) -> np.ndarray:
    """Critical-point temperature in degC at the grid nodes: eq. (13) solved exactly per
    interval for the torque held over it (one per interval), from motor.start_temperature."""
    decay, gain = cooling_factors(dt, motor)
    rise = motor.heat_coefficient * gain * (dt * torque * torque)  # heat in N^2 m^2 s
    return motor.ambient_temperature + _linear_recurrence(
        decay, rise, motor.start_temperature - motor.ambient_temperature)


@compiled
def _linear_recurrence(decay: np.ndarray, rise: np.ndarray, x0: float) -> np.ndarray:
    """x_0 = x0, x_k+1 = decay_k x_k + rise_k (compiled where numba is installed)."""
    x = np.empty(decay.size + 1)
    x[0] = x0
    for i in range(decay.size):
        x[i + 1] = x[i] * decay[i] + rise[i]
    return x
