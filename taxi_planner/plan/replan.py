"""When and from where to replan a route that is being driven (plain numpy).

The planner node measures the aircraft (odometry: x, y, speed) against the plan it serves,
whose time 0 is its start stamp. A replan is due when the aircraft is more than
`distance_m` along-track from where the plan puts it, or, with deadlines, when the arrival
it predicts (the plan's, delayed by how far the aircraft lags the plan in time) misses the
last deadline by more than `time_s`. The replan starts from the measured state projected
onto the route, with the served plan's speed and acceleration while the aircraft tracks it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import Params
from ..route.schedule import StartState
from .record import Plan

MOVING = 0.5  # m/s: below this the start acceleration is left free (from rest, or nearly)
STANDING = 0.05  # m/s: slower is standing still
TRACKING = 0.5  # m/s: a speed error within this is tracking: a replan continues the plan
END_MARGIN = 2.0  # m before the route's end: no replan that close
NOT_STARTED = (0.5, 0.1)  # m from a first plan's start and m/s: the aircraft has not set off


@dataclass(frozen=True)
class Tolerances:
    """Replan when the aircraft is more than distance_m (m) along-track from the plan, or the
    predicted arrival misses the last deadline by more than time_s (s)."""

    time_s: float = 2.0
    distance_m: float = 5.0


def along_track(plan: Plan, x: float, y: float) -> float:
    """Arc length s in m of the point of the plan's path nearest to (x, y) in m: the
    polyline through the grid nodes, each segment projected onto exactly."""
    g = plan.grid
    px, py = g.x[:-1], g.y[:-1]
    dx, dy = np.diff(g.x), np.diff(g.y)
    length2 = np.maximum(dx * dx + dy * dy, 1e-12)
    u = np.clip(((x - px) * dx + (y - py) * dy) / length2, 0.0, 1.0)
    d2 = (px + u * dx - x) ** 2 + (py + u * dy - y) ** 2
    k = int(np.argmin(d2))
    return float(g.s[k] + u[k] * (g.s[k + 1] - g.s[k]))


def planned_s(plan: Plan, t: float) -> float:
    """Where the plan puts the aircraft (s in m) at t s after its start: constant
    acceleration over each interval, standing still through the dwell of each stop."""
    k, tau = _interval_at(plan, t)
    g = plan.grid
    return float(min(g.s[k] + plan.v[k] * tau + 0.5 * plan.a[k] * tau * tau, g.s[k + 1]))


def _interval_at(plan: Plan, t: float) -> tuple[int, float]:
    """(k, tau): at t (s after the plan's start) the aircraft is tau s into interval k, or
    standing at its end node (a stop, or the route's end) with tau its duration."""
    dep = plan.departures()
    k = int(np.clip(np.searchsorted(dep, t, side="right") - 1, 0, plan.grid.n_points - 2))
    return k, float(np.clip(t - dep[k], 0.0, plan.t[k + 1] - dep[k]))


def planned_time(plan: Plan, s: float) -> float:
    """When the plan reaches s (m), in s after its start (the arrival at the node interval's
    end is interpolated in time; leaving a stop counts from its departure)."""
    g = plan.grid
    s = float(np.clip(s, g.s[0], g.s[-1]))
    k = int(np.clip(np.searchsorted(g.s, s, side="right") - 1, 0, g.n_points - 2))
    ds = s - g.s[k]
    v0, a = plan.v[k], plan.a[k]
    if abs(a) > 1e-9:
        tau = (np.sqrt(max(v0 * v0 + 2 * a * ds, 0.0)) - v0) / a
    else:
        tau = ds / max(v0, 1e-9)
    tau = min(max(float(tau), 0.0), plan.t[k + 1] - plan.departures()[k])
    return float(plan.departures()[k] + tau)


def replan_reason(plan: Plan, t: float, s: float, tol: Tolerances,
                  deadline: float | None = None, speed: float | None = None) -> str | None:
    """Why the plan no longer serves an aircraft at s (m) at t (s after the plan's start),
    or None. deadline: the last deadline, in s after the plan's start, if any. speed (m/s,
    measured): an aircraft standing where the plan starts from rest is served (a replan
    would be the same plan, later; the plan waits for it, and once it moves it is judged
    again)."""
    if speed is not None and standing_at_start(plan, s, speed):
        return None
    off = s - planned_s(plan, t)
    if abs(off) > tol.distance_m:
        side = "behind" if off < 0 else "ahead of"
        return f"position {abs(off):.1f} m {side} the plan at s = {s:,.1f} m"
    if deadline is not None:
        lag = t - planned_time(plan, s)  # s the aircraft runs behind the plan
        miss = plan.departures()[-1] + lag - deadline
        if abs(miss) > tol.time_s:
            word = "late" if miss > 0 else "early"
            return f"predicted arrival {abs(miss):.1f} s {word} for the deadline"
    return None


def standing_at_start(plan: Plan, s: float, speed: float) -> bool:
    """The aircraft stands (< STANDING m/s) within 0.5 m of where the plan starts from rest."""
    start = plan.start
    return (speed < STANDING and start is not None and (start.speed or 0.0) < STANDING
            and abs(s - start.s) < 0.5)


def start_state(plan: Plan, t: float, s: float, speed: float) -> tuple[StartState, str]:
    """The state to replan from, and where its speed comes from ("plan" or "measured").

    s is the measured position (m, on the route). While the aircraft tracks the served plan
    (speed within TRACKING m/s of the plan's at t, s after its start), speed and acceleration
    are the plan's there: the new setpoints continue the old ones exactly, and the jerk limit
    holds across the switch. Otherwise (held, or pushed off the plan) the measured speed
    (m/s), with the acceleration left free from (near) rest and the plan's when moving.
    """
    k = _interval_at(plan, t)[0]
    planned = planned_speed(plan, t)
    if abs(speed - planned) <= TRACKING:
        return StartState(s=s, speed=planned, acceleration=float(plan.a[k])), "plan"
    if speed < MOVING:
        return StartState(s=s, speed=max(speed, 0.0), acceleration=None), "measured"
    return StartState(s=s, speed=speed, acceleration=float(plan.a[k])), "measured"


def planned_speed(plan: Plan, t: float) -> float:
    """The plan's speed in m/s at t s after its start (0 through a stop's dwell)."""
    k, tau = _interval_at(plan, t)
    return float(max(plan.v[k] + plan.a[k] * tau, 0.0))


def replans_here(plan: Plan, s: float, speed: float) -> bool:
    """Whether a replan from s (m, measured on the route) at speed (m/s) continues the plan:
    not within END_MARGIN of its end (arrived), and not still standing at the start of a
    first plan (one from the route's beginning), which a plan from the start serves."""
    near, slow = NOT_STARTED
    not_started = plan.start is None and s <= plan.grid.s[0] + near and speed < slow
    return s < float(plan.grid.s[-1]) - END_MARGIN and not not_started


def last_deadline(arrive: np.ndarray | None) -> float | None:
    """The last deadline (s) of per-vertex deadlines (nan: none), or None without any."""
    if arrive is None or np.all(np.isnan(arrive)):
        return None
    return float(arrive[np.flatnonzero(np.isfinite(arrive))[-1]])


def replan_params(params: Params, temperatures: dict[str, float], deadline_lost: bool) -> Params:
    """The parameters of a replan: the motors as measured (degC per side; the hotter for
    both, conservatively), and time-optimal (epsilon 1) once the deadline is lost, to arrive
    as early as possible."""
    if temperatures:
        params = params.replace("motor", initial_temperature=max(temperatures.values()))
    return params.replace("planner", epsilon=1.0) if deadline_lost else params
