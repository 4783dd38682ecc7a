"""What every back end of eq. (33) shares: the weights of the scaled problem, the call
(Request) with its linearised flyability limits (LimitRows), the raw answer (Solution, or
failed's), and the rows each back end builds the same way (the power tangent, the deadlines,
the APU's idle time).

The discretisation and scaling are described in solve.constraints.formulation; the readable
reference model in cvxpy is a test oracle (test/cvxpy_reference.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..model.flyability import REVERSAL_SHARE
from ..model.vehicle import EffortMap, wheel_speed_factors
from ..params import Params
from ..route.geometry import Grid
from ..route.schedule import rest_nodes
from .affine import Affine

# The solver's tolerances and limits are parameters (params.Solver, the `solver` section).
SMOOTHING = 1e-5  # weight of the total variation of a (s^2/m) in the scaled objective
BETA_MAX = 0.8  # rad, physical bound on a free sideslip
BETA_TRUST = 0.2  # rad, trust region of a free sideslip around its linearisation point
REVERSAL_ROW_SHARE = REVERSAL_SHARE * (1 - 1e-3)  # of the bound, a little inside the count's
LIMIT_WEIGHT = 100.0  # exact L1 penalty per unit of slack on the flyability limits (scaled)
DEADLINE_WEIGHT = 1e3  # the same per unit of deadline slack (of the deadline)


@dataclass(frozen=True)
class TimeTangent:
    """The tangent of the interval times at node speeds b (m^2/s^2; model.interval_time_tangent):
    dt (s per interval) at b, and its slopes in the interval's start and end node's b
    (s^3/m^2): dt + slope_start (b_i - b[i]) + slope_end (b_i+1 - b[i+1]) <= the true time."""

    dt: np.ndarray
    slope_start: np.ndarray
    slope_end: np.ndarray
    b: np.ndarray


@dataclass(frozen=True)
class SteeringRows:
    """Eq. (4) linearised per interval (model.steering_slopes) at the nose force `force` (N),
    the sideslip beta (rad) and its derivative dbeta (rad/m): the angle there (rad) and its
    slopes in the force (rad/N), beta (rad/rad) and beta' (rad m/rad)."""

    angle: np.ndarray
    d_force: np.ndarray
    d_beta: np.ndarray
    d_dbeta: np.ndarray
    force: np.ndarray
    beta: np.ndarray
    dbeta: np.ndarray


@dataclass(frozen=True)
class CoolingRows:
    """Eq. (13) per interval at the previous interval times (model.cooling_factors): the
    temperature rise over ambient decays by `decay` (1) over the interval and gains
    k_h `gain` (1) per unit of its heat dt T^2 (N^2 m^2 s)."""

    decay: np.ndarray
    gain: np.ndarray


@dataclass(frozen=True)
class LimitRows:
    """The flyability limits, linearised at the previous iterate (plan.sequential).

    thermal: eq. (13)'s cooling factors (CoolingRows), or None for no temperature limit.
    dt_tangent: the tangent of the interval times (TimeTangent); needed by the rate limits.
    steering: eq. (4) linearised (SteeringRows), or None without steering limits.
    reversal: ((steps, directions) of F_yf, (steps, directions) of T_r - T_l), the rows
      d (x_k+1 - x_k) >= -10 % of the bound against reversals (model.flyability.reversal_rows,
      collected by the sequential loop), or None.
    start_acceleration: the start state's acceleration a0 (m/s^2), or None: with a jerk
      limit, |a_0 - a0| <= jerk_max dt_0 / 2 on the first interval (dt_0 by dt_tangent).
    Every limit is elastic with its own slack at LIMIT_WEIGHT: each solve is feasible, and a
    plan is accepted only with zero slack; the slack says where a limit cannot be met.
    """

    thermal: CoolingRows | None = None
    dt_tangent: TimeTangent | None = None
    steering: SteeringRows | None = None
    reversal: tuple | None = None
    start_acceleration: float | None = None


@dataclass(frozen=True, kw_only=True, eq=False)
class Request:
    """One convex solve of eq. (33) on the grid, as every back end takes it.

    effort: the effort map at the interval midpoints (model.effort_map of the interval
      curvature), one row per interval: eqs. (23)-(25) as efforts (N m, N m, N) affine in
      a (m/s^2), b (m^2/s^2) and, with a free sideslip, beta (rad), beta' (rad/m), beta''.
    params: the parameters (the objective's, the bounds', the solver section's settings).
    epsilon: the objective weight of eq. (33), eps C_T + (1 - eps) C_F (1: time only).
    heat_limit: the heat budget E_h,max per motor of eq. (29) (N^2 m^2 s), or None.
    tangent_at: None applies the paper's power line (28); b (m^2/s^2) per node applies the
      tangents of the exact power limit (12) there instead, for each wheel (power_tangent).
    elastic: if given, every effort bound may be exceeded by a slack sigma >= 0 per interval
      (in units of T_max and F_yf,max) at a cost of `elastic` per unit in the scaled
      objective (an exact L1 penalty: zero slack whenever the hard problem is feasible and
      the weight is large enough). The solution's `slack` reports it.
    beta_hat: with an effort map that has a free sideslip, the sideslip (rad per node) it
      was linearised at; beta is then a variable within beta_trust (rad) of it (and
      |beta| <= BETA_MAX).
    limits: the temperature (13), steering (4), jerk and reversal rows (LimitRows), or None.
    """

    grid: Grid
    effort: EffortMap
    params: Params
    epsilon: float
    heat_limit: float | None
    tangent_at: np.ndarray | None = None
    elastic: float | None = None
    beta_hat: np.ndarray | None = None
    beta_trust: float = BETA_TRUST
    limits: LimitRows | None = None


@dataclass(frozen=True, kw_only=True)
class Solution:
    """Raw optimiser output in SI units: b and beta per grid node, a and the efforts per
    interval (held from node i to node i+1), the slacks per interval or node as their rows."""

    status: str
    objective: float  # eps * time + (1 - eps) * fuel, in s and kg as eq. (33) mixes them
    b: np.ndarray  # m^2/s^2
    a: np.ndarray  # m/s^2, per interval
    torque_l: np.ndarray  # N m
    torque_r: np.ndarray  # N m
    nose_force: np.ndarray  # N
    travel_time: float  # s, from the solver's epigraph variables
    drive_fuel: float  # kg, from the solver's epigraph variables
    heat: tuple[float, float]  # N^2 m^2 s, solver's (left, right); nan if not modelled
    solve_time: float  # s, Clarabel's own time
    setup_time: float  # s, building and compiling the problem
    slack: np.ndarray | None = None  # elastic mode: bound violation per point (of T_max, F_max)
    beta: np.ndarray | None = None  # rad, the free sideslip where the effort map has one
    limit_slack: dict | None = None  # name -> slack per point / interval of LimitRows' limits
    backend: str = ""  # the back end that solved it (solve.backends.solve names it)


def failed(*, status: str, n: int, solve_time: float, setup_time: float) -> Solution:
    """A Solution without values (NaN, for n grid nodes) for a solve that ended with
    `status`, after solve_time and setup_time (s)."""
    nan = np.full(n, np.nan)
    return Solution(status=status, objective=np.nan, b=nan, a=nan, torque_l=nan, torque_r=nan,
                    nose_force=nan, travel_time=np.nan, drive_fuel=np.nan,
                    heat=(np.nan, np.nan), solve_time=solve_time, setup_time=setup_time)


def power_tangent(b_hat: np.ndarray, wheel_factor: np.ndarray, params: Params,
                  stops: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Tangent of the exact power limit (12) near b_hat, as a line in b: T <= c0 - k b, per
    node; returns (c0, k), in N m and N m s^2/m^2.

    |T| omega <= P_max with omega = wheel_factor * sqrt(b) / R_R gives
    |T| <= f(b) = P_max R_R / (wheel_factor sqrt b). f is convex, so its tangent lies below it:
    a conservative, convex restriction that is exact at its tangent point (model notes 7).
    The tangent point is b_hat, or the wheel's knee b_knee = (P_max R_R / (wheel_factor
    T_max))^2 where b_hat is below it: there f >= T_max and the torque bound (11) is the
    limit, which the knee's tangent (at least T_max for every b <= b_knee) leaves as it is,
    while a tangent at a lower b_hat would cap b at 3 b_hat (its root) and, near standstill,
    have slopes of 1e10 that break the conic solve.
    stops: nodes where b = 0 (hold-short stops): no power there, the cap is T_max (k = 0).
    """
    pr = params.motor.power_max * params.aircraft.wheel_radius / np.maximum(wheel_factor, 0.05)
    point = np.maximum(b_hat, (pr / params.motor.torque_max) ** 2)
    k = 0.5 * pr * point**-1.5
    c0 = 1.5 * pr / np.sqrt(point)  # f(point) + k point
    if stops is not None and stops.size:
        c0[stops], k[stops] = params.motor.torque_max, 0.0
    return c0, k


def power_caps(grid: Grid, params: Params, tangent_at: np.ndarray | None
               ) -> list[tuple[np.ndarray, np.ndarray]]:
    """The power limit's cap on |T| per wheel (left, right) as lines in b, c0 - k b per
    node: (c0, k) in N m and N m s^2/m^2. The power line (28), T_max - k_P (b - b_P), where
    tangent_at is None; else the tangents of (12) at tangent_at (power_tangent, with T_max
    at the nodes at rest)."""
    if tangent_at is None:
        mo, n = params.motor, grid.n_points
        line = (np.full(n, mo.torque_max + mo.power_slope * mo.power_knee),
                np.full(n, mo.power_slope))
        return [line, line]
    stops = rest_nodes(grid, params.planner)
    return [power_tangent(tangent_at, factor, params, stops)
            for factor in wheel_speed_factors(grid.curvature, params.aircraft)]


def deadline_rows(grid: Grid, v_ref: float) -> tuple[sp.csr_matrix, np.ndarray]:
    """The deadlines as rows L d <= r on the inverse interval speeds d (eq. 30's epigraph):
    per deadline node k, (time to k + the dwell of the stops before k) / T_k <= 1, with the
    time to k = 2 / v_ref * sum of ds_i d_i over the intervals before k."""
    if grid.deadline is None:
        raise ValueError("deadline_rows: the grid has no deadlines")
    nodes = grid.deadline_nodes
    due = grid.deadline[nodes]
    before = np.arange(grid.n_points - 1)[None, :] < nodes[:, None]
    rows = sp.csr_matrix(before * (2 * grid.ds / v_ref)[None, :] / due[:, None])
    return rows, 1.0 - grid.waited()[nodes] / due


def idle_time_to_slot(grid: Grid, travel_time: Affine, late_last: Affine) -> Affine:
    """The APU's running time in s that eq. (32) charges idle fuel for. With a deadline at
    the end (a take-off slot) the APU runs until the slot whether the aircraft waits at the
    holding point or not: max(T, T_end), which is T_end (1 + late) at the optimum, late being
    the end row's deadline slack (minimised, and >= T / T_end - 1 by deadline_rows). Without
    one, the travel time T. The travel time and the slack are Affine expressions
    (solve.affine)."""
    if grid.deadline is None or grid.deadline_nodes[-1] != grid.n_points - 1:
        return travel_time
    return (late_last + 1.0) * float(grid.deadline[-1])
