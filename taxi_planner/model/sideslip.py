"""The `sideslip` cornering model: a physically consistent prescribed sideslip beta(s).

For any fixed beta(s) the efforts stay affine in (a, b) (model notes 4), so each solve is
convex and globally optimal for that beta. beta is chosen from the speeds of the previous
solve: the turn's centripetal force m kappa b is split as in a steady turn without
differential torque (main gear b_f / (b_f + b_h), nose gear b_h / (b_f + b_h)); where the
nose share would pass NOSE_SHARE of its bound, the nose is held there and differential
torque takes the rest. beta then gives the main gear exactly the slip that carries its
share (eq. 5 with beta' included, see sideslip_from_speeds). Repeating until beta stops
changing is sequential convex programming.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..compiled import compiled
from ..params import Aircraft, Params
from ..route.geometry import Grid
from ..route.operators import (
    interval_derivative_matrix,
    interval_second_derivative_matrix,
    midpoints,
)
from .vehicle import Sideslip, interval_curvature, power_torque_limit

NOSE_SHARE = 0.9  # hold the nose gear at this fraction of its bound in steady turns
STEP = 0.25  # m, integration step of the sideslip ODE
ALPHA_SIGMA = 1.0  # m, Gaussian smoothing of the main-gear slip target over s
RHO_SIGMA = 1.0  # m, Gaussian smoothing of the body turn rate before differentiating it
START_ACCELERATION = 0.3  # m/s^2, for the first guess of the speeds
N_SPEEDS = 200  # candidate speeds per point for the steady cornering limit
STEADY_MARGIN = 0.9  # first guess at this fraction of the steady cornering limit in b


def _nose_and_main(lateral: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The model's split of a centripetal force (N) between nose gear and main gear."""
    ac = params.aircraft
    nose = lateral * ac.main_gear_x / (ac.nose_gear_x + ac.main_gear_x)
    nose = np.clip(nose, -NOSE_SHARE * ac.nose_force_max, NOSE_SHARE * ac.nose_force_max)
    return nose, lateral - nose


def steady_cornering_limit(grid: Grid, params: Params) -> np.ndarray:
    """Largest b (m^2/s^2) per point at which a steady turn with this model's beta keeps both
    motors within their torque and exact power limits (rolling resistance included)."""
    ac, mo = params.aircraft, params.motor
    b = grid.speed_limit[:, None] ** 2 * np.linspace(0.0, 1.0, N_SPEEDS)[None, :]
    kappa = grid.curvature[:, None]
    nose, main = _nose_and_main(ac.mass * kappa * b, params)
    yaw = ac.yaw_inertia * grid.curvature_rate[:, None] * b
    t_diff = ac.wheel_radius / ac.half_track * (yaw - ac.nose_gear_x * nose
                                                + ac.main_gear_x * main)
    t_sum = ac.wheel_radius * ac.rolling_resistance
    torque = 0.5 * (abs(t_sum) + np.abs(t_diff))
    cap = np.minimum(mo.torque_max, power_torque_limit(b, kappa, ac, mo))
    ok = torque <= cap
    ok[:, 0] = True  # creeping is always taken as possible; the solve will say if not
    last = N_SPEEDS - 1 - np.argmax(ok[:, ::-1], axis=1)
    return b[np.arange(grid.n_points), last]


def initial_speeds(grid: Grid, params: Params) -> np.ndarray:
    """First guess of b (m^2/s^2): within the limit, a gentle run-up from the start and
    run-down to the end, and STEADY_MARGIN of the steady cornering limit."""
    pl = params.planner
    up = pl.start_speed**2 + 2 * START_ACCELERATION * grid.s
    down = pl.end_speed**2 + 2 * START_ACCELERATION * (grid.s[-1] - grid.s)
    corner = np.maximum(STEADY_MARGIN * steady_cornering_limit(grid, params),
                        min(pl.start_speed, pl.end_speed) ** 2)
    return np.minimum.reduce([grid.speed_limit**2, up, down, corner])


def _mean_slip(beta: np.ndarray, rho: float, ac: Aircraft) -> np.ndarray:
    """Mean main-gear slip of eq. (5) for sideslip beta and body turn rate per metre rho."""
    num = np.sin(beta) - ac.main_gear_x * rho
    return -0.5 * (np.arctan(num / (np.cos(beta) - ac.half_track * rho))
                   + np.arctan(num / (np.cos(beta) + ac.half_track * rho)))


def _newton(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, *, iterations: int = 40,
            max_step: float = 0.1) -> np.ndarray:
    """Solve f(x) = 0 elementwise from x by Newton's method with a numerical slope; steps are
    bounded and a non-finite step leaves x where it is."""
    for _ in range(iterations):
        h = 1e-7
        with np.errstate(all="ignore"):
            step = f(x) / ((f(x + h) - f(x - h)) / (2 * h))
        step = np.where(np.isfinite(step), np.clip(step, -max_step, max_step), 0.0)
        x = x - step
        if np.max(np.abs(step), initial=0.0) < 1e-13:
            break
    return x


@compiled
def _body_turn_rate(beta: float, alpha: float, bh: float, aw: float) -> float:
    """rho (1/m) with _mean_slip(beta, rho) = alpha, in closed form (the ODE's inner loop).

    With n = sin beta - b_h rho and d = cos beta -/+ a_w rho, eq. (5) averages the slips
    atan(n / d); the tangent of their sum, tan(-2 alpha) = 2 n cos beta / (d_1 d_2 - n^2), is a
    quadratic in rho. Its root that tends to the small-angle solution
    rho ~ (sin beta + tan alpha cos beta) / b_h is taken by the stable formula. Beyond the
    slips that eq. (5) can reach (no real root, far outside a taxiing aircraft's: |alpha|
    above 0.2 rad at |beta| 0.6) the discriminant is held at zero: the nearest reachable slip.
    """
    sb, cb, t = math.sin(beta), math.cos(beta), math.tan(-2.0 * alpha)
    qa = -t * (aw * aw + bh * bh)
    qb = 2.0 * bh * (t * sb + cb)
    qc = t * (cb * cb - sb * sb) - 2.0 * sb * cb
    root = math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))
    return -2.0 * qc / (qb + math.copysign(root, qb))


@compiled
def _integrate_sideslip(s: np.ndarray, kappa: np.ndarray, alpha: np.ndarray, beta0: float,
                        bh: float, aw: float) -> tuple[np.ndarray, np.ndarray]:
    """beta' = kappa - rho(beta, alpha) from beta0 along s by Heun's method: (beta, beta').
    A scalar recurrence (each step needs the last), compiled where numba is installed."""
    n = s.size
    beta, rate = np.empty(n), np.empty(n)
    beta[0] = beta0
    for k in range(n - 1):
        h = s[k + 1] - s[k]
        rate[k] = kappa[k] - _body_turn_rate(beta[k], alpha[k], bh, aw)
        guess = beta[k] + h * rate[k]
        beta[k + 1] = beta[k] + 0.5 * h * (rate[k] + kappa[k + 1]
                                           - _body_turn_rate(guess, alpha[k + 1], bh, aw))
    rate[n - 1] = kappa[n - 1] - _body_turn_rate(beta[n - 1], alpha[n - 1], bh, aw)
    return beta, rate


def sideslip_from_speeds(grid: Grid, b: np.ndarray,
                         params: Params) -> tuple[Sideslip, Sideslip]:
    """The model's beta(s), beta'(s), beta''(s) for speeds b (m^2/s^2) at the grid nodes:
    (at the nodes, at the interval midpoints with kappa' the interval's), from one design.

    The main gear behaves like a trailer axle: for the slip alpha its share of the turn
    needs, eq. (5) fixes the body turn rate rho = kappa - beta' given beta, so beta obeys
    beta' = kappa - rho(beta, alpha). Integrating that along s (Heun) makes the slip exact,
    beta' included; beta lags the geometry over about b_h.
    """
    ac = params.aircraft
    _, main = _nose_and_main(ac.mass * grid.curvature * b, params)
    main = np.clip(main, -2 * ac.main_force_max, 2 * ac.main_force_max)
    alpha_grid = main / (2 * ac.main_cornering_stiffness)  # per gear, linear tyre (eq. 6)
    s = np.arange(0.0, grid.s[-1] + STEP, STEP)
    s[-1] = min(s[-1], grid.s[-1])
    kappa = np.interp(s, grid.s, grid.curvature)
    # the slip target is a design quantity: smooth it, so that beta'' carries no grid kinks
    alpha = gaussian_filter1d(np.interp(s, grid.s, alpha_grid), ALPHA_SIGMA / STEP,
                              mode="nearest")

    beta0 = float(_newton(lambda x: _mean_slip(x, kappa[0], ac) - alpha[0],
                          np.arctan(ac.main_gear_x * kappa[0]) - alpha[0]))
    beta, rate = _integrate_sideslip(s, kappa, alpha, beta0, ac.main_gear_x, ac.half_track)
    # yaw acceleration is J (rho' b + rho a) with rho = kappa - beta' (smooth: the trailer
    # lag). Differentiate rho itself, so that the effort map's kappa' - beta'' equals rho'.
    rho_rate = np.gradient(gaussian_filter1d(kappa - rate, RHO_SIGMA / STEP, mode="nearest"), s)

    def sample(at: np.ndarray, kappa_rate: np.ndarray) -> Sideslip:
        return Sideslip(np.interp(at, s, beta), np.interp(at, s, rate),
                        kappa_rate - np.interp(at, s, rho_rate))

    return (sample(grid.s, grid.curvature_rate),
            sample(midpoints(grid.s), interval_curvature(grid.s, grid.curvature)[1]))


def interval_sideslip(s: np.ndarray, beta: np.ndarray) -> Sideslip:
    """beta, beta', beta'' on the intervals of the grid s from node values beta (rad), with
    the solver's own operators (route.operators.interval_*)."""
    return Sideslip(midpoints(beta), interval_derivative_matrix(s) @ beta,
                    interval_second_derivative_matrix(s) @ beta)
