"""Route input to planning grid: pushbacks, corner smoothing, turn and given speed limits,
the grid."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..params import Planner
from .geometry import (
    Grid,
    ProfilePath,
    RoutePath,
    SmoothPath,
    SpeedLimitAt,
    build_grid,
    clean_points,
    reversals,
    simplify_polyline,
    vertex_turns,
)
from .load import RouteInput
from .schedule import (
    StartState,
    check_schedule,
    check_start,
    node_values,
    vertex_arc_lengths,
    vertex_schedule,
)
from .smoothing import SIMPLIFY_SHARE, SmoothedRoute, smooth_polyline

# auto: points that turn by less than SMOOTH_TURN at every vertex, SMOOTH_SEGMENT or less
# apart, already sample a smooth path (a few sparse vertices with small turns would not)
SMOOTH_TURN = np.deg2rad(2.0)
SMOOTH_SEGMENT = 25.0  # m
# m: a reversal at most this far from the start (end) of a route is a pushback out of (into)
# a stand; a pushback moves an A320 (37.6 m long) one to a few lengths, turn included
PUSHBACK_MAX = 200.0


def already_smooth(route: RouteInput) -> bool:
    """True where the points sample a smooth path (see SMOOTH_TURN, SMOOTH_SEGMENT)."""
    x, y, _ = clean_points(route.x, route.y, route.where)
    return bool(np.max(vertex_turns(x, y), initial=0.0) < SMOOTH_TURN
                and np.hypot(np.diff(x), np.diff(y)).max() <= SMOOTH_SEGMENT)


@dataclass(frozen=True)
class PreparedRoute:
    grid: Grid
    path: RoutePath  # a SmoothPath, or a ProfilePath of the smoothed corners
    smoothed: SmoothedRoute | None  # None where the points were splined as given
    # m, route length left out as a pushback before the forward taxi and after it
    pushback_left_out_m: dict[str, float] = dataclasses.field(
        default_factory=lambda: {"start": 0.0, "end": 0.0})


def split_pushbacks(route: RouteInput, tolerance: float) -> tuple[RouteInput, dict[str, float]]:
    """The route without the pushbacks at its ends, and their lengths (m).

    A vertex that turns back by more than 150 deg (geometry.REVERSAL_ANGLE) within
    PUSHBACK_MAX of the start is where a pushback out of a stand ends and the forward taxi
    begins: the route before it is left out (likewise at the end). Reversals are found on
    the polyline simplified within `tolerance` (m), so that centimetre jitter of dense samples
    does not count. A reversal farther from both ends stays an error (smoothing names it).
    """
    x, y, pose = clean_points(route.x, route.y, route.where)
    keep = simplify_polyline(x, y, tolerance)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    back = keep[reversals(x[keep], y[keep])]
    start = back[s[back] <= PUSHBACK_MAX]
    end = back[s[-1] - s[back] <= PUSHBACK_MAX]
    i0 = int(start[-1]) if start.size else 0
    i1 = int(end[0]) if end.size and end[0] > i0 else x.size - 1
    left_out = {"start": float(s[i0]), "end": float(s[-1] - s[i1])}
    if i0 == 0 and i1 == x.size - 1:
        return route, left_out
    a, b = int(pose[i0]), int(pose[i1]) + 1

    def cut(values: np.ndarray) -> np.ndarray:
        return np.asarray(values)[a:b]

    def cut_given(values: np.ndarray | None) -> np.ndarray | None:
        return None if values is None else cut(values)

    for key, values, empty in (("arrive_by", route.arrive_by, np.nan),
                               ("dwell_s", route.dwell, 0.0)):
        if values is not None:
            given = ~np.isnan(values) if np.isnan(empty) else values != empty
            given[a:b] = False
            if given.any():
                raise InputError(f"{route.where}: pose {route.first_pose + int(np.argmax(given))}"
                                 f": {key} on a pushback that is left out of the plan")
    return dataclasses.replace(route, x=cut(route.x), y=cut(route.y),
                               times=cut_given(route.times),
                               speed_limit=cut_given(route.speed_limit),
                               arrive_by=cut_given(route.arrive_by), dwell=cut_given(route.dwell),
                               first_pose=route.first_pose + a), left_out


def corner_speed_limit(turn: float, planner: Planner) -> float:
    """Speed limit in m/s in a corner turning `turn` rad: 10 kt at 90 deg and beyond,
    interpolated linearly in the angle towards the straight limit."""
    share = min(abs(turn) / (np.pi / 2), 1.0)
    return planner.speed_limit_straight + share * (planner.speed_limit_turn_90
                                                   - planner.speed_limit_straight)


def _vertex_limits(route: RouteInput, sx: np.ndarray, sy: np.ndarray,
                   s: np.ndarray) -> SpeedLimitAt | None:
    """Per-vertex limits (m/s, applying from a vertex to the next) as a function of path s
    (m); None without any."""
    if route.speed_limit is None or not np.isfinite(route.speed_limit).any():
        return None
    s_vertex = vertex_arc_lengths(route.x, route.y, sx, sy, s)
    limits = np.where(np.isfinite(route.speed_limit), route.speed_limit, np.inf)

    def at(q: np.ndarray) -> np.ndarray:
        idx = np.clip(np.searchsorted(s_vertex, q, side="right") - 1, 0, limits.size - 1)
        return limits[idx]

    return at


def _scheduled_grid(route: RouteInput, path: RoutePath, planner: Planner,
                    limit_at: SpeedLimitAt | None,
                    samples: tuple[np.ndarray, np.ndarray, np.ndarray],
                    start: StartState | None, arrive_by: float | None) -> Grid:
    """The grid from the start state on, with the route's deadlines and stops at its nodes
    (route.schedule); samples: the path's (x, y, s) that the vertices map to."""
    if start is not None:
        check_start(start, path.length, route.where)
    if route.arrive_by is None and route.dwell is None and arrive_by is None:
        return build_grid(path, planner, limit_at, start=None if start is None else start.s)
    s0 = 0.0 if start is None else start.s
    s_vertex = vertex_arc_lengths(route.x, route.y, *samples)
    schedule = vertex_schedule(s_vertex, route.arrive_by, route.dwell, s0)
    grid = build_grid(path, planner, limit_at, extra_nodes=schedule.nodes,
                      start=None if start is None else start.s)
    deadline, dwell = node_values(grid.s, schedule, arrive_by, route.where)
    return dataclasses.replace(grid, deadline=deadline, dwell=dwell)


def prepare_route(route: RouteInput, planner: Planner, start: StartState | None = None,
                  arrive_by: float | None = None) -> PreparedRoute:
    """Leave out pushbacks at the ends, smooth the route (unless it is already smooth) and
    build its grid and limits; from start.s on (m) if a start state is given, with the
    route's deadlines and stops and a deadline arrive_by (s after the start) at the end.
    planner.start_speed is the speed at the first node."""
    check_schedule(route.arrive_by, route.dwell, route.where)
    route, pushback = split_pushbacks(route, SIMPLIFY_SHARE * planner.max_deviation)
    if route.smooth or planner.smoothing == "spline" or (
            planner.smoothing == "auto" and already_smooth(route)):
        spline = SmoothPath(route.x, route.y, route.where)
        s_samples = spline.table()
        samples = (s_samples["x"], s_samples["y"], s_samples["s"])
        vertex = _vertex_limits(route, *samples)
        grid = _scheduled_grid(route, spline, planner, vertex, samples, start, arrive_by)
        return PreparedRoute(grid, spline, None, pushback)
    smoothed = smooth_polyline(route.x, route.y, planner.min_turn_radius,
                               planner.max_deviation, route.where, route.first_pose)
    path = ProfilePath(smoothed.s, smoothed.x, smoothed.y, smoothed.heading,
                       smoothed.curvature, route.where, smoothed.breaks)
    vertex = _vertex_limits(route, smoothed.x, smoothed.y, smoothed.s)
    spans = [(a, b, corner_speed_limit(t, planner)) for a, b, t in smoothed.spans]

    def limit_at(q: np.ndarray) -> np.ndarray:
        out = np.full(np.shape(q), np.inf)
        for a, b, v in spans:
            out[(q >= a) & (q <= b)] = np.minimum(out[(q >= a) & (q <= b)], v)
        return out if vertex is None else np.minimum(out, vertex(q))

    grid = _scheduled_grid(route, path, planner, limit_at, (smoothed.x, smoothed.y, smoothed.s),
                           start, arrive_by)
    return PreparedRoute(grid, path, smoothed, pushback)
