"""Eq. (33) for the time-optimal case by reachability: the greatest speed profile, exactly.

With epsilon = 1 (time only), no heat budget (29), zero sideslip and none of the flyability
limits, every constraint of eq. (33) couples neighbouring nodes only. Per interval k, with
a = (b_k+1 - b_k) / (2 ds) (eq. 18) and b_mid their mean, the efforts (eqs. 23-25 through
the effort map) are affine in (b_k, b_k+1), and so are the torque bounds (11), the nose-gear
bound (at both ends' b, conic.build) and the power line (28) or the tangents of (12) at both
ends: rows c_y b_k+1 + c_x b_k <= g. The speed limits (34), the boundary speeds and the
hold-short stops bound each b_k.

Where every row has c_y c_x <= 0, each interval's feasible set of (b_k, b_k+1) is closed under
the elementwise max, so the whole feasible set has a greatest element. The travel time (30)
decreases in every b, so that greatest profile is the unique time optimum. TOPP-RA's two
passes (Pham and Pham, IEEE T-RO 2018) find it:
- backward, the controllable set of each node, the interval of b_k from which the end can
  still be reached: b_k+1 is eliminated (Fourier-Motzkin) from the interval's rows and
  b_k+1's own controllable set;
- forward, from the start speed, the largest b_k+1 in its controllable set that the rows
  allow from b_k. By induction every feasible profile lies below it: given a feasible
  (b'_k, b'_k+1) with b'_k <= b_k, the max (b_k, max(b'_k+1, b_k+1)) is feasible too.

The conic back ends add a total variation of a at weight SMOOTHING (problem.py) to pick a
smooth optimum among near-equal ones; the time optimum here is unique, and their travel
time is within that weight of this one (test_reach). A row set that is not a lattice (an
effort whose b_mid term outweighs its acceleration term over one interval) is reported as
unsupported: backends.solve then takes the conic solver.
"""

from __future__ import annotations

import time

import numpy as np

from ..compiled import compiled
from ..model.vehicle import EffortMap, interval_times
from ..params import Params
from ..route.geometry import Grid
from ..route.operators import midpoints
from .problem import LimitRows, Request, Solution, failed, power_caps

TOL = 1e-9  # feasibility tolerance of the scaled rows (order 1: bounds and b / v_ref^2)
ZERO = 1e-12  # a scaled coefficient below this is 0: its term is below the tolerance
UNSUPPORTED = "unsupported"  # the status of a call this back end does not solve


def _static_reason(request: Request) -> str | None:
    """Why the call is not the time-optimal problem solved here (one phrase), or None: the
    rows conic.build would add beyond eqs. (11), (12) or (28), (34) and the time (30)."""
    limits = request.limits or LimitRows()
    ac, pl = request.params.aircraft, request.params.planner
    epsilon = request.epsilon
    rate_rows = limits.dt_tangent is not None and (pl.jerk_max is not None
                                                   or ac.steering_rate_max is not None)
    steering = limits.steering is not None and ac.steering_angle_max is not None
    reversal = limits.reversal is not None and any(s.size for s, _ in limits.reversal)
    checks = ((epsilon != 1.0, f"planner.epsilon = {epsilon:g} (needs 1: time only)"),
              (request.heat_limit is not None, "a heat budget (planner.heat_limit)"),
              (request.effort.D_beta is not None, "a free sideslip (cornering_model sideslip)"),
              (request.elastic is not None, "elastic bounds"),
              (limits.thermal is not None or rate_rows or steering or reversal,
               "flyability limit rows"),
              (request.grid.deadline is not None, "required arrival times"))
    return next((why for bad, why in checks if bad), None)


def rows(grid: Grid, effort: EffortMap, params: Params, tangent_at: np.ndarray | None,
         b_ref: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows c_y x_k+1 + c_x x_k <= g of every interval, x = b / b_ref: (c_y, c_x, g),
    each (n - 1, 16), scaled by the bound they hold (T_max or F_max), as conic.build's."""
    ac, mo = params.aircraft, params.motor
    bounds = np.array([mo.torque_max, mo.torque_max, ac.nose_force_max])
    ds = grid.ds[:, None]
    # eqs. (18), (23)-(25): e = A (x_k+1 - x_k) b_ref / (2 ds) + B b_at + C, with b_at the
    # midpoint's b (x_k + x_k+1) b_ref / 2 for the torques, each end's for the nose gear
    rate, level, c = b_ref * effort.A / (2 * ds) / bounds, b_ref * effort.B / bounds, (
        effort.C / bounds)
    p, q = rate + level / 2, -rate + level / 2
    cy, cx, g = [p[:, :2], -p[:, :2]], [q[:, :2], -q[:, :2]], [1 - c[:, :2], 1 + c[:, :2]]
    for end_y, end_x in ((rate + level, -rate), (rate, level - rate)):  # F_yf at x_k+1, x_k
        cy += [end_y[:, 2:], -end_y[:, 2:]]
        cx += [end_x[:, 2:], -end_x[:, 2:]]
        g += [1 - c[:, 2:], 1 + c[:, 2:]]  # eq. (11) and the nose-gear bound, |e| <= 1
    # eq. (28) or the tangents of (12), per wheel, at both ends' b (conic.build)
    caps = power_caps(grid, params, tangent_at)
    cap0 = np.column_stack([c0 / mo.torque_max for c0, _ in caps])
    slope = np.column_stack([k * b_ref / mo.torque_max for _, k in caps])
    for end in (0, 1):  # the cap at b_k (end 0) and at b_k+1 (end 1)
        h, top = slope[end:grid.n_points - 1 + end], cap0[end:grid.n_points - 1 + end]
        hy, hx = (h, np.zeros_like(h)) if end else (np.zeros_like(h), h)
        cy += [p[:, :2] + hy, -p[:, :2] + hy]
        cx += [q[:, :2] + hx, -q[:, :2] + hx]
        g += [top - c[:, :2], top + c[:, :2]]
    out = [np.concatenate(part, axis=1) for part in (cy, cx, g)]
    for coefficient in out[:2]:
        coefficient[np.abs(coefficient) < ZERO] = 0.0
    return out[0], out[1], out[2]


def _not_lattice(grid: Grid, cy: np.ndarray, cx: np.ndarray) -> str | None:
    """Where a row's feasible set is not closed under the elementwise max (c_y c_x > 0)."""
    bad = np.flatnonzero(np.any(cy * cx > 0.0, axis=1))
    if not bad.size:
        return None
    return (f"an effort row at s = {grid.s[bad[0]]:.1f} m is not monotone in speed "
            f"({bad.size} of {cy.shape[0]} intervals)")


def why_unsupported(request: Request) -> str | None:
    """Why solve answers this request "unsupported", or None."""
    static = _static_reason(request)
    if static is not None:
        return static
    grid = request.grid
    b_ref = float(np.max(grid.speed_limit)) ** 2
    cy, cx, _ = rows(grid, request.effort, request.params, request.tangent_at, b_ref)
    return _not_lattice(grid, cy, cx)


@compiled
def _passes(cy: np.ndarray, cx: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            tol: float) -> tuple[np.ndarray, int]:
    """TOPP-RA's backward and forward passes on x = b / b_ref (module docstring).

    lo, hi (n,): the bounds of each node; cy, cx, g (n - 1, r): the rows. Returns (x, k):
    the greatest profile and k = -1, or k the first node (from the end) whose controllable
    set is empty (node 0: the start speed cannot reach the end)."""
    m, r = cy.shape
    klo, khi = lo.copy(), hi.copy()
    ay, ax, gg = np.empty(r + 2), np.empty(r + 2), np.empty(r + 2)
    for k in range(m - 1, -1, -1):
        ay[:r], ax[:r], gg[:r] = cy[k], cx[k], g[k]
        ay[r], ax[r], gg[r] = 1.0, 0.0, khi[k + 1]  # x_k+1 <= its controllable upper end
        ay[r + 1], ax[r + 1], gg[r + 1] = -1.0, 0.0, -klo[k + 1]
        xlo, xhi = klo[k], khi[k]
        for i in range(r + 2):
            for j in range(r + 2):
                if ay[i] > 0.0 and ay[j] < 0.0:  # eliminate x_k+1: ay_i row_j - ay_j row_i
                    cf = ay[i] * ax[j] - ay[j] * ax[i]
                    rhs = ay[i] * gg[j] - ay[j] * gg[i]
                elif ay[i] == 0.0 and j == 0:  # a row in x_k alone
                    cf, rhs = ax[i], gg[i]
                else:
                    continue
                if cf > ZERO:
                    xhi = min(xhi, rhs / cf)
                elif cf < -ZERO:
                    xlo = max(xlo, rhs / cf)
                elif rhs < -tol:
                    return klo, k
        if xlo > xhi + tol:
            return klo, k
        klo[k], khi[k] = min(xlo, xhi), xhi
    x = khi.copy()
    for k in range(m):
        yhi, ylo = khi[k + 1], klo[k + 1]
        for i in range(r):
            if cy[k, i] > 0.0:
                yhi = min(yhi, (g[k, i] - cx[k, i] * x[k]) / cy[k, i])
            elif cy[k, i] < 0.0:
                ylo = max(ylo, (g[k, i] - cx[k, i] * x[k]) / cy[k, i])
        x[k + 1] = max(yhi, ylo)  # yhi >= ylo up to rounding: x_k is controllable
    return x, -1


def solve(request: Request) -> Solution:
    """Eq. (33) of the request (SI units) for the time-optimal case of the module
    docstring; status "unsupported" for any other request (why_unsupported says why).
    setup_time is building the rows, solve_time the two passes."""
    t0 = time.perf_counter()
    grid, effort, params = request.grid, request.effort, request.params
    n, pl = grid.n_points, params.planner
    if _static_reason(request) is not None:
        return failed(status=UNSUPPORTED, n=n, solve_time=0.0, setup_time=0.0)
    b_ref = float(np.max(grid.speed_limit)) ** 2
    cy, cx, g = rows(grid, effort, params, request.tangent_at, b_ref)
    if _not_lattice(grid, cy, cx) is not None:
        return failed(status=UNSUPPORTED, n=n, solve_time=0.0,
                      setup_time=time.perf_counter() - t0)
    lo, hi = np.zeros(n), grid.speed_limit**2 / b_ref  # eq. (34)
    for end, speed in ((0, pl.start_speed), (-1, pl.end_speed)):  # fixed, within (34)
        lo[end], hi[end] = speed**2 / b_ref, min(hi[end], speed**2 / b_ref)
    hi[grid.stops] = 0.0
    t1 = time.perf_counter()
    x, empty = _passes(cy, cx, g, lo, hi, TOL)
    t2 = time.perf_counter()
    if empty >= 0:
        return failed(status="infeasible", n=n, solve_time=t2 - t1, setup_time=t1 - t0)
    b = b_ref * np.maximum(x, 0.0)
    b[grid.stops] = 0.0
    root = np.sqrt(b)
    if np.any(root[:-1] + root[1:] <= 0.0):  # an interval at rest: no finite time, eq. (30)
        return failed(status="infeasible", n=n, solve_time=t2 - t1, setup_time=t1 - t0)
    a = np.diff(b) / (2 * grid.ds)  # eq. (18)
    e = effort.efforts(a, midpoints(b))
    time_s = float(np.sum(interval_times(grid.s, root)))  # eq. (30)
    if grid.dwell is not None:
        time_s += float(grid.dwell.sum())
    return Solution(status="optimal", objective=time_s, b=b, a=a, torque_l=e[:, 0],
                    torque_r=e[:, 1], nose_force=e[:, 2], travel_time=time_s, drive_fuel=0.0,
                    heat=(np.nan, np.nan), solve_time=t2 - t1, setup_time=t1 - t0,
                    limit_slack={})
