"""Online planning inputs: the start state, required arrival times and hold-short stops.

A plan may start mid-route from the aircraft's state (StartState) and carry per-vertex
deadlines (arrive by T s after the start) and stops (v = 0 for a dwell in s). Vertices map to
the arc length s (m) of their nearest point on the prepared path, monotone along the route;
each gets a grid node there (geometry.build_grid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from ..errors import InputError
from ..params import Planner


@dataclass(frozen=True)
class StartState:
    """Where a plan starts: s (m, arc length of the route after pushbacks are left out),
    speed (m/s, None: planner.start_speed) and acceleration (m/s^2, None: free). The
    acceleration holds the first interval's within the jerk limit of it, if one is set."""

    s: float = 0.0
    speed: float | None = None
    acceleration: float | None = None


def check_start(start: StartState, length: float, where: str) -> None:
    """InputError naming the bad field of a start state on a route of `length` m."""
    if not (math.isfinite(start.s) and 0.0 <= start.s < length):
        raise InputError(f"{where}: start s = {start.s} m is outside the route "
                         f"[0, {length:,.1f}) m")
    if start.speed is not None and not (math.isfinite(start.speed) and start.speed >= 0):
        raise InputError(f"{where}: start speed {start.speed} m/s must be finite and >= 0")
    if start.acceleration is not None and not math.isfinite(start.acceleration):
        raise InputError(f"{where}: start acceleration {start.acceleration} m/s^2 is not finite")


def per_vertex_values(values: object, n_vertices: int, key: str, where: str,
                      empty: float) -> np.ndarray:
    """A per-vertex GeoJSON property list (None entries -> empty) as floats."""
    if not isinstance(values, list):
        raise InputError(f"{where}: {key} must be a list, one entry per vertex")
    if len(values) != n_vertices:
        raise InputError(f"{where}: {key} has {len(values)} entries for {n_vertices} vertices")
    try:
        return np.array([empty if v is None else float(v) for v in values], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: {key} entries must be numbers or null") from None


def check_schedule(arrive_by: np.ndarray | None, dwell: np.ndarray | None,
                   where: str) -> None:
    """Deadlines (s, nan = none) must be positive, dwells (s, 0 = none) finite and >= 0 and
    not at the first or last vertex (a stop there is the start or the end of the route)."""
    if arrive_by is not None:
        bad = ~np.isnan(arrive_by) & ~(np.isfinite(arrive_by) & (arrive_by > 0))
        if bad.any():
            k = int(np.argmax(bad))
            raise InputError(f"{where}: pose {k}: arrive_by = {arrive_by[k]} s must be positive "
                             "(s after the start; a deadline <= 0 is in the past)")
    if dwell is not None:
        bad = ~(np.isfinite(dwell) & (dwell >= 0))
        if bad.any():
            k = int(np.argmax(bad))
            raise InputError(f"{where}: pose {k}: dwell_s = {dwell[k]} s must be finite "
                             "and >= 0")
        for k, what in ((0, "first"), (dwell.size - 1, "last")):
            if dwell[k] > 0:
                raise InputError(f"{where}: pose {k}: dwell_s at the {what} vertex: a stop "
                                 "must be at an interior vertex")


def vertex_arc_lengths(x: ArrayLike, y: ArrayLike, sx: np.ndarray, sy: np.ndarray,
                       s: np.ndarray) -> np.ndarray:
    """s (m) of the nearest path sample (sx, sy, s) to each vertex (x, y), monotone."""
    _, nearest = cKDTree(np.column_stack([sx, sy])).query(np.column_stack([x, y]))
    return np.maximum.accumulate(s[nearest])


@dataclass(frozen=True)
class Schedule:
    """Deadlines and stops along the prepared path: arc lengths (m) and values (s)."""

    deadline_s: np.ndarray
    deadline: np.ndarray
    stop_s: np.ndarray
    dwell: np.ndarray

    @property
    def nodes(self) -> np.ndarray:
        """The arc lengths that need a grid node."""
        return np.concatenate([self.deadline_s, self.stop_s])


def vertex_schedule(s_vertex: np.ndarray, arrive_by: np.ndarray | None,
                    dwell: np.ndarray | None, s0: float) -> Schedule:
    """The deadlines and stops of the vertices at s_vertex (m) beyond the start s0 (those at
    or before it are behind the aircraft and do not apply)."""
    ahead = s_vertex > s0
    arrive = np.full(s_vertex.size, np.nan) if arrive_by is None else arrive_by
    wait = np.zeros(s_vertex.size) if dwell is None else dwell
    has_deadline = ahead & np.isfinite(arrive)
    has_stop = ahead & (wait > 0)
    return Schedule(s_vertex[has_deadline], arrive[has_deadline], s_vertex[has_stop],
                    wait[has_stop])


def node_values(s_nodes: np.ndarray, schedule: Schedule, end_deadline: float | None,
                where: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Per grid node: the deadline (s after the start, nan = none; the earliest where several
    fall on one node) and the dwell (s, 0 = none; summed); None where there is none at all.
    end_deadline (s), if given, applies at the last node."""
    deadline = None
    if schedule.deadline.size or end_deadline is not None:
        deadline = np.full(s_nodes.size, np.nan)
        idx = _nearest(s_nodes, schedule.deadline_s)
        np.fmin.at(deadline, idx, schedule.deadline)
        if end_deadline is not None:
            deadline[-1] = np.fmin(deadline[-1], end_deadline)
    dwell = None
    if schedule.dwell.size:
        dwell = np.zeros(s_nodes.size)
        idx = _nearest(s_nodes, schedule.stop_s)
        np.add.at(dwell, idx, schedule.dwell)
        stops = np.flatnonzero(dwell > 0)
        for k, what in ((0, "the start"), (s_nodes.size - 1, "the end")):
            if dwell[k] > 0:
                raise InputError(f"{where}: the stop at s = {s_nodes[k]:,.1f} m is at "
                                 f"{what} of the plan (within one grid step)")
        close = np.flatnonzero(np.diff(stops) == 1)
        if close.size:
            a, b = s_nodes[stops[close[0]]], s_nodes[stops[close[0]] + 1]
            raise InputError(f"{where}: the stops at s = {a:,.1f} m and {b:,.1f} m are "
                             "neighbouring grid nodes: no room to move between them")
    return deadline, dwell


def _nearest(s_nodes: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Index of the nearest node to each q."""
    i = np.clip(np.searchsorted(s_nodes, q), 1, s_nodes.size - 1)
    return np.where(q - s_nodes[i - 1] <= s_nodes[i] - q, i - 1, i)


class GridStops(Protocol):
    """What rest_nodes reads of a grid (a route.geometry.Grid): its size and the indices of
    its hold-short stops."""

    @property
    def n_points(self) -> int: ...

    @property
    def stops(self) -> np.ndarray: ...


def rest_nodes(grid: GridStops, planner: Planner) -> np.ndarray:
    """The nodes where b = 0: the hold-short stops, the first node from standstill (a start
    state at rest) and the last with planner.end_speed = 0. There sqrt(b) = 0 is a constant,
    not a cone at its tip (where a solver's feasibility tolerance leaves sqrt(b) ~ 1e-4 of
    v_ref and the time epigraph inexact), and the tangents at b (power, interval time) are
    replaced (solve.problem.power_tangent, model.interval_time_tangent)."""
    first = [0] if planner.start_speed == 0 else []
    last = [grid.n_points - 1] if planner.end_speed == 0 else []
    return np.concatenate([first, grid.stops, last]).astype(int)
