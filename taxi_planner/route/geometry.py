"""Route geometry: (x, y) samples to a smooth path, the planning grid and its speed limits.

All lengths in metres, angles in radians, curvature in 1/m (positive turning left).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import make_interp_spline

from ..compiled import compiled
from ..errors import InputError
from ..params import Planner

REVERSAL_ANGLE = np.deg2rad(150.0)  # a vertex turning more than this is a hairpin
TABLE_STEP = 0.25  # m, arc-length table resolution
MIN_CLOTHOID_INTERVALS = 3  # grid intervals at least in every piece where curvature changes
MIN_BREAK_GAP = 0.5  # m: a break closer than this to the previous one is not a node of its own

SpeedLimitAt = Callable[[np.ndarray], np.ndarray]  # arc lengths (m) to speed limits (m/s)


@dataclass(frozen=True)
class Grid:
    """The planning grid: node positions along the route and their geometry."""

    s: np.ndarray  # m, arc length
    x: np.ndarray  # m
    y: np.ndarray  # m
    heading: np.ndarray  # rad, course angle of the path tangent
    curvature: np.ndarray  # 1/m
    curvature_rate: np.ndarray  # 1/m^2, d(kappa)/ds
    speed_limit: np.ndarray  # m/s, eq. (34)
    # s after the start state, per node: arrive by then (nan = none); None: no deadlines
    deadline: np.ndarray | None = None
    dwell: np.ndarray | None = None  # s, per node: a hold-short stop (v = 0) there if > 0

    @property
    def ds(self) -> np.ndarray:
        """Interval lengths s[i+1] - s[i] in m."""
        return np.diff(self.s)

    @property
    def n_points(self) -> int:
        return self.s.size

    @property
    def stops(self) -> np.ndarray:
        """Indices of the nodes with a hold-short stop (b = 0 there)."""
        return np.zeros(0, dtype=int) if self.dwell is None else np.flatnonzero(self.dwell > 0)

    @property
    def deadline_nodes(self) -> np.ndarray:
        """Indices of the nodes with a deadline."""
        if self.deadline is None:
            return np.zeros(0, dtype=int)
        return np.flatnonzero(np.isfinite(self.deadline))

    def waited(self) -> np.ndarray:
        """s per node: the dwell of the stops before it (0 without stops)."""
        if self.dwell is None:
            return np.zeros(self.n_points)
        return np.concatenate([[0.0], np.cumsum(self.dwell[:-1])])

    def to_dict(self) -> dict[str, list[float]]:
        out = {k: getattr(self, k).tolist() for k in
               ("s", "x", "y", "heading", "curvature", "curvature_rate", "speed_limit")}
        if self.dwell is not None:
            out["dwell_s"] = self.dwell.tolist()
        return out


def clean_points(x: ArrayLike, y: ArrayLike,
                 where: str = "route") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check input points and drop exact consecutive repeats (zero-length segments).

    Returns x, y and, per point kept, its pose index in the input. Raises InputError naming
    the pose index of NaN/inf values, or too few distinct points.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.size != y.size:
        raise InputError(f"{where}: x and y have different lengths ({x.size}, {y.size})")
    bad = ~(np.isfinite(x) & np.isfinite(y))
    if bad.any():
        raise InputError(f"{where}: pose {int(np.argmax(bad))} is not finite")
    if x.size < 2:
        raise InputError(f"{where}: needs at least 2 points, got {x.size}")
    step = np.hypot(np.diff(x), np.diff(y))
    keep = np.concatenate([[True], step > 1e-9])
    if keep.sum() < 2:
        raise InputError(f"{where}: all {keep.size} points are identical")
    return x[keep], y[keep], np.flatnonzero(keep)


def vertex_turns(x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """Absolute heading change (rad) at each interior vertex of a polyline without repeats."""
    heading = np.arctan2(np.diff(y), np.diff(x))
    return np.abs(np.angle(np.exp(1j * np.diff(heading))))


def reversals(x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """Indices of the interior vertices that turn back by more than REVERSAL_ANGLE."""
    return np.flatnonzero(vertex_turns(x, y) > REVERSAL_ANGLE) + 1


def check_reversals(x: np.ndarray, y: np.ndarray, pose: np.ndarray, where: str,
                    first_pose: int = 0) -> None:
    """InputError naming the first reversal (pose index in the input, s in m), if any."""
    back = reversals(x, y)
    if back.size:
        k = int(back[0])
        s_at = float(np.sum(np.hypot(np.diff(x[:k + 1]), np.diff(y[:k + 1]))))
        turn = np.rad2deg(vertex_turns(x, y)[k - 1])
        raise InputError(f"{where}: reversal at pose {first_pose + int(pose[k])} "
                         f"(s = {s_at:,.1f} m): the route turns back by {turn:.0f} deg")


def clean_polyline(x: ArrayLike, y: ArrayLike,
                   where: str = "route") -> tuple[np.ndarray, np.ndarray]:
    """Check input points and drop exact consecutive repeats (zero-length segments).

    Raises InputError naming the pose index (and s in m) of NaN/inf values, too few distinct
    points, or a reversal (a vertex that turns back by more than 150 degrees).
    """
    x, y, pose = clean_points(x, y, where)
    check_reversals(x, y, pose, where)
    return x, y


def segment_distance(px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray,
                     bx: np.ndarray, by: np.ndarray) -> np.ndarray:
    """Distance (m) from points p to segments [a, b], elementwise (broadcasting)."""
    dx, dy = bx - ax, by - ay
    den = np.maximum(dx * dx + dy * dy, 1e-300)
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / den, 0.0, 1.0)
    return np.hypot(ax + t * dx - px, ay + t * dy - py)


def simplify_polyline(x: ArrayLike, y: ArrayLike, tol: float) -> np.ndarray:
    """Douglas-Peucker: the indices of the vertices to keep (ends included) so that every
    dropped one lies within tol (m) of the simplified polyline.

    Dense samples of a polyline simplify to its own vertices: the farthest sample from a
    chord is always a vertex.
    """
    x, y = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(y, dtype=float)
    keep = np.zeros(x.size, dtype=np.bool_)
    _douglas_peucker(x, y, float(tol), keep)
    return np.flatnonzero(keep)


@compiled
def _douglas_peucker(x: np.ndarray, y: np.ndarray, tol: float, keep: np.ndarray) -> None:
    """Marks in keep the vertices Douglas-Peucker keeps: the ends, then recursively (by a
    stack of index spans) the farthest vertex from each span's chord (the first of equals),
    if it is farther than tol; the distance to the chord segment as segment_distance."""
    n = x.size
    keep[0] = keep[n - 1] = True
    stack = [(0, n - 1)]
    while len(stack):
        i, j = stack.pop()
        if j - i < 2:
            continue
        dx, dy = x[j] - x[i], y[j] - y[i]
        den = max(dx * dx + dy * dy, 1e-300)
        best, at = -1.0, i + 1
        for m in range(i + 1, j):
            t = min(max(((x[m] - x[i]) * dx + (y[m] - y[i]) * dy) / den, 0.0), 1.0)
            d = np.hypot(x[i] + t * dx - x[m], y[i] + t * dy - y[m])
            if d > best:
                best, at = d, m
        if best > tol:
            keep[at] = True
            stack.append((i, at))
            stack.append((at, j))


class RoutePath(Protocol):
    """What the grid, the route's preparation and the mock aircraft read of a path
    (SmoothPath or ProfilePath): its length, its geometry at arc lengths s (m) and its dense
    arc-length table, and the arc lengths (m) of its curvature breaks, None where its
    curvature is smooth."""

    where: str  # names the route in messages
    breaks: np.ndarray | None

    @property
    def length(self) -> float: ...

    def sample(self, s: np.ndarray) -> dict[str, np.ndarray]: ...

    def table(self) -> dict[str, np.ndarray]: ...


class SmoothPath:
    """Quintic interpolating spline through the points (m), parametrised by arc length."""

    breaks: np.ndarray | None = None  # a spline's curvature is smooth: no breaks

    def __init__(self, x: ArrayLike, y: ArrayLike, where: str = "route"):
        x, y = clean_polyline(x, y, where)
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
        degree = min(5, x.size - 1)
        spline = make_interp_spline(chord, np.column_stack([x, y]), k=degree)
        # position and its first three derivatives, each its own spline: a derivative's
        # spline (degree k - d) evaluates faster than the quintic's derivative
        self._derivs = [spline] + [spline.derivative(d) if d <= degree
                                   else partial(spline, nu=d) for d in range(1, 4)]
        n_table = max(int(chord[-1] / TABLE_STEP), 4 * x.size, 64)
        u = np.linspace(0.0, chord[-1], n_table + 1)
        self._d1 = self._derivs[1](u)
        speed = np.linalg.norm(self._d1, axis=1)
        self._u = u
        self._s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
        self._table: dict[str, np.ndarray] | None = None
        self.where = where

    @property
    def length(self) -> float:
        """Total arc length in m."""
        return float(self._s[-1])

    def sample(self, s: np.ndarray) -> dict[str, np.ndarray]:
        """x, y, heading, curvature and curvature rate at arc lengths s (m)."""
        return self._at(np.interp(s, self._s, self._u))

    def _at(self, u: np.ndarray, first: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """sample at spline parameters u, with the first derivative there if known."""
        x, y = self._derivs[0](u).T
        x1, y1 = (self._derivs[1](u) if first is None else first).T
        x2, y2 = self._derivs[2](u).T
        x3, y3 = self._derivs[3](u).T
        speed2 = x1 * x1 + y1 * y1
        speed = np.sqrt(speed2)
        cross = x1 * y2 - y1 * x2
        kappa = cross / speed**3
        dkappa_du = ((x1 * y3 - y1 * x3) * speed2 - 3.0 * cross * (x1 * x2 + y1 * y2)) / speed**5
        return dict(x=x, y=y, heading=np.unwrap(np.arctan2(y1, x1)), curvature=kappa,
                    curvature_rate=dkappa_du / speed)

    def table(self) -> dict[str, np.ndarray]:
        """The dense arc-length table (about every 0.25 m) with its geometry, evaluated once
        (the route's preparation reads it twice; the arrays are shared: read only)."""
        if self._table is None:  # at the table's own parameters u
            self._table = dict(s=self._s, **self._at(self._u, self._d1))
        return dict(self._table)


class ProfilePath:
    """A path known exactly by samples of position, heading and (piecewise-linear) curvature,
    as from the corner smoother; the same interface as SmoothPath.

    breaks, if given: the arc lengths (m, samples among s, ends included) where the
    curvature profile has a kink (fillet, clothoid and arc junctions); it is linear between.
    """

    def __init__(self, s: ArrayLike, x: ArrayLike, y: ArrayLike, heading: ArrayLike,
                 curvature: ArrayLike, where: str = "route", breaks: ArrayLike | None = None):
        """s, x, y in m, heading in rad, curvature in 1/m, one value per sample."""
        self._s, self._x, self._y = np.asarray(s), np.asarray(x), np.asarray(y)
        self.breaks = None if breaks is None else np.asarray(breaks, dtype=float)
        self._heading, self._kappa = np.asarray(heading), np.asarray(curvature)
        self.where = where

    @property
    def length(self) -> float:
        """Total arc length in m."""
        return float(self._s[-1])

    def sample(self, s: np.ndarray) -> dict[str, np.ndarray]:
        """x, y (m), heading (rad), curvature (1/m) and curvature rate (1/m^2) at arc lengths
        s (m)."""

        def at(a: np.ndarray) -> np.ndarray:
            return np.interp(s, self._s, a)

        # kappa is linear between samples: its rate is that of the sample interval holding
        # s, and at a sample the mean of the two intervals meeting there
        q = np.asarray(s, dtype=float)
        slope = np.diff(self._kappa) / np.diff(self._s)
        i = np.clip(np.searchsorted(self._s, q, side="right") - 1, 0, slope.size - 1)
        on = (q == self._s[i]) & (i > 0)
        rate = np.where(on, 0.5 * (slope[i] + slope[np.maximum(i - 1, 0)]), slope[i])
        return dict(x=at(self._x), y=at(self._y), heading=at(self._heading),
                    curvature=at(self._kappa), curvature_rate=rate)

    def table(self) -> dict[str, np.ndarray]:
        """The samples' arc lengths s (m) with their geometry, as sample() gives it."""
        return dict(s=self._s, **self.sample(self._s))


def grid_nodes(s_table: np.ndarray, curved: np.ndarray, ds_straight: float,
               ds_curve: float) -> np.ndarray:
    """Grid nodes: runs of curved / straight table points split evenly at ds_curve / ds_straight."""
    change = np.flatnonzero(np.diff(curved.astype(int))) + 1
    bounds = np.concatenate([[0], change, [s_table.size - 1]])
    pieces = []
    for start, stop in zip(bounds[:-1], bounds[1:]):
        a, b = s_table[start], s_table[stop]
        step = ds_curve if curved[start] else ds_straight
        n = max(int(np.ceil((b - a) / step - 1e-9)), 1)
        pieces.append(np.linspace(a, b, n + 1)[:-1])
    pieces.append(s_table[-1:])
    return drop_close_nodes(np.concatenate(pieces))


def drop_close_nodes(s: np.ndarray) -> np.ndarray:
    """Nodes (m) without the interior ones closer than MIN_BREAK_GAP to the previous kept one
    or to the end: a step of centimetres makes difference quotients and rate limits
    ill-conditioned, and the curvature barely changes across it."""
    keep = np.ones(s.size, dtype=bool)
    last = s[0]
    for i in range(1, s.size - 1):
        keep[i] = s[i] - last >= MIN_BREAK_GAP and s[-1] - s[i] >= MIN_BREAK_GAP
        last = s[i] if keep[i] else last
    return s[keep]


def piece_nodes(breaks: np.ndarray, kappa: np.ndarray, planner: Planner) -> np.ndarray:
    """Grid nodes on a path whose curvature is linear between breaks (m; kappa there, 1/m).

    Every break is a node, so no grid step spans a change of curvature, and the nodes'
    curvature, linear between them, is the path's exactly. A piece is split evenly at
    ds_curve if it curves more than 1/curve_radius at either end, else at ds_straight; such a
    curved clothoid (curvature changing) gets at least MIN_CLOTHOID_INTERVALS.
    """
    keep = np.isin(breaks, drop_close_nodes(breaks))
    breaks, kappa = breaks[keep], kappa[keep]
    a, b = breaks[:-1], breaks[1:]
    curved = np.maximum(np.abs(kappa[:-1]), np.abs(kappa[1:])) > 1.0 / planner.curve_radius
    step = np.where(curved, planner.ds_curve, planner.ds_straight)
    clothoid = curved & (np.abs(kappa[1:] - kappa[:-1]) > 1e-12)
    n = np.maximum(np.ceil((b - a) / step - 1e-9).astype(int),
                   np.where(clothoid, MIN_CLOTHOID_INTERVALS, 1))
    pieces = [np.linspace(lo, hi, k + 1)[:-1] for lo, hi, k in zip(a, b, n)]
    return np.concatenate(pieces + [breaks[-1:]])


def speed_limits(curvature: np.ndarray, planner: Planner,
                 extra_limit: np.ndarray | None = None) -> np.ndarray:
    """Speed limit in m/s at each point: straight limit, lateral acceleration, given limits."""
    with np.errstate(divide="ignore", over="ignore"):
        lateral = np.sqrt(planner.lateral_acceleration_max / np.abs(curvature))
    limit = np.minimum(planner.speed_limit_straight, lateral)
    if extra_limit is not None:
        limit = np.minimum(limit, extra_limit)
    return limit


def with_nodes(s: np.ndarray, extra: np.ndarray, start: float = 0.0) -> np.ndarray:
    """Nodes s (m) with a node at each extra arc length (snapped to an existing node within
    MIN_BREAK_GAP), from `start` on: a node there, the nodes before it and the interior ones
    within MIN_BREAK_GAP after it dropped."""
    if start > s[0]:
        keep = (s >= start + MIN_BREAK_GAP) | (np.arange(s.size) == s.size - 1)
        s = np.concatenate([[start], s[keep]])
    for q in np.unique(extra[(extra > s[0]) & (extra < s[-1])]):
        i = int(np.argmin(np.abs(s - q)))
        if abs(s[i] - q) >= MIN_BREAK_GAP:
            s = np.insert(s, np.searchsorted(s, q), q)
    return s


def build_grid(path: RoutePath, planner: Planner, limit_at: SpeedLimitAt | None = None,
               extra_nodes: np.ndarray | None = None, start: float | None = None) -> Grid:
    """Resample the path onto the paper's grid (ds_curve in curves, ds_straight on straights;
    on a path with curvature breaks, a node at every break: piece_nodes).

    limit_at, if given, maps arc lengths (m) to extra speed limits (m/s), e.g. from the route.
    extra_nodes (m), if given, each get a node; start (m), if given, is the first node (the
    route's s is kept: with_nodes). planner.start_speed applies at the first node.
    """
    breaks = path.breaks
    if breaks is not None:
        s = piece_nodes(breaks, path.sample(breaks)["curvature"], planner)
    else:
        table = path.table()
        curved = np.abs(table["curvature"]) > 1.0 / planner.curve_radius
        s = grid_nodes(table["s"], curved, planner.ds_straight, planner.ds_curve)
    if extra_nodes is not None or start is not None:
        s = with_nodes(s, np.zeros(0) if extra_nodes is None else np.asarray(extra_nodes),
                       0.0 if start is None else start)
    geo = path.sample(s)
    extra = None if limit_at is None else limit_at(s)
    limit = speed_limits(geo["curvature"], planner, extra)
    check_boundary_speeds(s, limit, planner, path.where,
                          None if start is None else "the start state's speed")
    return Grid(s=s, speed_limit=limit, **geo)


def check_boundary_speeds(s: np.ndarray, limit: np.ndarray, planner: Planner,
                          where: str, start_name: str | None = None) -> None:
    """The start and end speeds must respect the speed limit where they apply; start_name
    names the start speed where it is not planner.start_speed."""
    for key, idx in (("start_speed", 0), ("end_speed", -1)):
        v = getattr(planner, key)
        name = start_name if idx == 0 and start_name else f"planner.{key}"
        if v > limit[idx]:
            raise InputError(f"{where}: {name} = {v} m/s exceeds the speed limit "
                             f"{limit[idx]:.2f} m/s at s = {s[idx]:,.1f} m")
