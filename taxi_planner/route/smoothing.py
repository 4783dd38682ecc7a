"""Corner smoothing: a polyline with sharp corners to a curvature-continuous path.

1. Simplify (Douglas-Peucker, SIMPLIFY_SHARE of `max_deviation`): near-collinear runs, such as
   dense samples along straight lines (a Nav2 path every 5 cm) or junction nodes that bend by
   centimetres, collapse to their corner vertices, so the same geometry gives the same corners
   however it is sampled. Where a corner does not fit (step 4), coarser tolerances are
   tried (SIMPLIFY_RETRY): a small jog between two close opposite corners is then left out.
2. Each corner gets a symmetric clothoid-arc-clothoid fillet whose clothoids take
   CLOTHOID_SHARE of the turn, so a fillet's shape scales with its radius R. R is the largest
   that (a) fits the neighbouring segments, each segment shared by the fillets at its ends in
   proportion to their needs, and (b) keeps the fillet within DEVIATION_MARGIN of
   `max_deviation` of the input points near the corner, measured exactly (the largest
   distance from the fillet to that stretch of the input polyline).
3. A corner squeezed by short segments (a curve drawn as a chain of short chords, or a
   cluster of junction nodes a few metres apart) is merged with its neighbour across the
   limiting segment, into one corner at the intersection of the outer tangents, where that
   gives a larger radius.
4. The assembled path's distance to the original polyline (every input point, not the
   simplified one) is measured at every output sample; a corner whose stretch leaves the
   bound is shrunk until it fits. Only a corner that does not fit even at `min_radius` is an
   error, naming it (pose index and s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .deviation import PolylineDistance
from .geometry import check_reversals, clean_points, simplify_polyline

CLOTHOID_SHARE = 0.5  # share of each corner's turn taken by its two clothoids
SAMPLE_STEP = 0.5  # m, spacing of the output samples
UNIT_STEP = 0.002  # arc-length step of the unit-radius fillet (0.2 m at R = 100 m)
MIN_UNIT_SAMPLES = 400  # at least this many, however small the turn
MAX_RADIUS = 1e5  # m, cap for nearly straight vertices
MAX_MERGED_TURN = np.deg2rad(170.0)
MIN_STRAIGHT = 1e-6  # m: shorter straights between fillets are left out
DEVIATION_MARGIN = 0.995  # aim a little inside the bound: the output is resampled
SIMPLIFY_SHARE = 0.1  # simplification tolerance, as a share of max_deviation
SIMPLIFY_RETRY = (0.2, 0.4)  # coarser ones, tried where a corner does not fit
MAX_SHRINK = 40  # rounds of shrinking corners whose measured deviation is over the bound
SHRINK_MAX_FACTOR = 0.98  # each round shrinks an offending corner's radius at least this much


@dataclass
class Corner:
    """A corner between two straight lines, at an original or a virtual (merged) vertex."""

    point: np.ndarray  # m
    d_in: np.ndarray  # unit direction into the corner
    d_out: np.ndarray  # unit direction out of it
    first: int  # first and last vertex (of the simplified polyline) it covers
    last: int
    dev_radius: float | None = None  # cached: the largest R within the deviation bound
    _unit: UnitFillet | None = None

    @property
    def unit(self) -> UnitFillet:
        if self._unit is None:
            self._unit = UnitFillet.of(self.turn)
        return self._unit

    @property
    def turn(self) -> float:
        """Signed turn in rad, positive left."""
        cross = self.d_in[0] * self.d_out[1] - self.d_in[1] * self.d_out[0]
        return float(np.arctan2(cross, self.d_in @ self.d_out))


@dataclass(frozen=True)
class UnitFillet:
    """A fillet of radius 1 starting at the origin heading +x."""

    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    tangent: float  # distance from the fillet's start to the vertex, per metre of radius

    @classmethod
    def of(cls, turn: float) -> UnitFillet:
        k = float(np.sign(turn))
        # each clothoid of length L_c turns L_c / 2 (R = 1): together CLOTHOID_SHARE of the
        # turn, so L_c = share |turn| and the whole fillet is |turn| (1 + share) long
        clothoid = CLOTHOID_SHARE * abs(turn)
        length = abs(turn) + clothoid
        # enough samples for any radius: the shape is scaled by R when placed
        s = np.linspace(0.0, length, max(int(np.ceil(length / UNIT_STEP)), MIN_UNIT_SAMPLES) + 1)
        ramp_up = np.clip(s / max(clothoid, 1e-12), 0, 1)
        ramp_down = np.clip((length - s) / max(clothoid, 1e-12), 0, 1)
        kappa = k * np.minimum(ramp_up, ramp_down) if clothoid > 0 else np.full(s.size, k)
        psi = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))])
        x = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(psi[1:]) + np.cos(psi[:-1]))
                                             * np.diff(s))])
        y = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(psi[1:]) + np.sin(psi[:-1]))
                                             * np.diff(s))])
        # a symmetric fillet ends at V + T d_out with V = (T, 0): least squares for T
        a = np.array([1 + np.cos(turn), np.sin(turn)])
        tangent = float(a @ np.array([x[-1], y[-1]]) / (a @ a))
        return cls(x, y, psi, kappa, tangent)

    def place(self, corner: Corner, radius: float, step: float = SAMPLE_STEP
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """World samples (x, y in m, kappa in 1/m, heading in rad) of this fillet at radius R
        (m) for the corner, about `step` m apart."""
        unit_step = abs(self.x[1] - self.x[0]) if self.x.size > 1 else UNIT_STEP
        stride = max(int(step / (radius * max(unit_step, 1e-12))), 1)
        idx = np.arange(0, self.x.size, stride)
        if idx[-1] != self.x.size - 1:
            idx = np.append(idx, self.x.size - 1)
        c, s = corner.d_in
        start = corner.point - radius * self.tangent * corner.d_in
        px, py = radius * self.x[idx], radius * self.y[idx]
        return (start[0] + c * px - s * py, start[1] + s * px + c * py,
                self.kappa[idx] / radius, np.arctan2(s, c) + self.psi[idx])


class CornerFit(NamedTuple):
    """One corner's fillet: the first and last input pose index it spans, its turn (deg) and
    its radius R (m)."""

    first: int
    last: int
    turn_deg: float
    radius: float


@dataclass(frozen=True)
class SmoothedRoute:
    s: np.ndarray  # m, arc length of the samples (about SAMPLE_STEP apart, and at the breaks)
    x: np.ndarray  # m
    y: np.ndarray
    heading: np.ndarray  # rad, exact
    curvature: np.ndarray  # 1/m, exact (piecewise linear in s)
    corners: list[CornerFit]  # per corner
    spans: list[tuple[float, float, float]]  # (s start, s end in m, turn in rad) per fillet
    max_deviation: float  # m, largest distance from the path to the original polyline
    deviation_at: tuple[float, float]  # (x, y) of the path point where it occurs
    breaks: np.ndarray  # m, s of every curvature kink (fillet, clothoid, arc ends), ends too
    distance: np.ndarray  # m, per sample: distance to the original polyline


def _deviation_radius(corner: Corner, unit: UnitFillet, vx: np.ndarray, vy: np.ndarray,
                      budget: float, distance: PolylineDistance) -> float:
    """The largest R whose fillet stays within `budget` (m) of the original polyline near
    the corner (`distance`, to its stretch from two vertices before the corner to two after),
    by _largest_within.

    A merged corner's fillet may start beyond its first vertex, on the extension of the
    incoming line (and end before its last): those straight stretches count too.
    """
    first = np.array([vx[corner.first], vy[corner.first]])
    last = np.array([vx[corner.last], vy[corner.last]])

    def dev(radius: float) -> float:
        x, y, _, _ = unit.place(corner, radius, step=max(radius * 0.01, 0.05))
        start, end = np.array([x[0], y[0]]), np.array([x[-1], y[-1]])
        extra = [np.linspace(first, start, 20)] if (start - first) @ corner.d_in > 0 else []
        extra += [np.linspace(end, last, 20)] if (last - end) @ corner.d_out > 0 else []
        if extra:
            ext = np.concatenate(extra)
            x, y = np.concatenate([x, ext[:, 0]]), np.concatenate([y, ext[:, 1]])
        return distance(x, y).max()

    top = dev(MAX_RADIUS)
    if top <= budget:
        return MAX_RADIUS
    return _largest_within(dev, budget, MAX_RADIUS, top)


def _largest_within(dev: Callable[[float], float], budget: float, hi: float, dev_hi: float,
                    rel: float = 1e-3, floor: float = 1e-3, max_evaluations: int = 60) -> float:
    """R in [floor, hi] at the edge of dev(R) <= budget, to rel: lo with dev(lo) <= budget
    and a probed R above it, within rel, with dev(R) > budget; or 0 if no probe down to
    floor is within. dev(hi) = dev_hi > budget.

    The probes start as a geometric bisection of [floor, hi] does (the one this replaces)
    and go on that way until a first R within the budget is found; below 100 floor, floor
    itself is probed next. From then on the bracket [lo, hi] is narrowed by regula falsi
    (Illinois) on log dev - log budget against log R: a fillet is its unit shape scaled by
    R, so where the nearest input is its corner's straight legs dev grows as a power of R
    (R itself against the legs alone), and that line's root is exact. Once a root is
    predicted within a few rel of the bracket's ends, it is probed just either side, which
    closes the bracket; a bracket that two steps do not halve (in log R) is bisected.
    """
    lo, dev_lo, evaluations = 0.0, None, 0

    def probe(r: float) -> bool:
        """True if r is within the budget."""
        nonlocal lo, dev_lo, hi, dev_hi, evaluations
        d = dev(r)
        evaluations += 1
        if d <= budget:
            lo, dev_lo = r, d
            return True
        hi, dev_hi = r, d
        return False

    while dev_lo is None:  # bisect down towards floor, then floor itself
        if evaluations >= max_evaluations or (hi < 100 * floor and not probe(floor)):
            return 0.0
        if hi >= 100 * floor:
            probe(np.sqrt(floor * hi))
    tiny = 1e-12 * budget

    def value(d: float) -> float:  # the function whose root is sought, of log R
        return np.log(max(d, tiny) / budget)

    f_lo, f_hi = value(dev_lo), value(dev_hi)
    last, stalled, width = 0, 0, np.log(hi / lo)
    while hi - lo >= rel * hi and evaluations < max_evaluations:
        u_lo, u_hi = np.log(lo), np.log(hi)
        r = np.exp((u_lo * f_hi - u_hi * f_lo) / (f_hi - f_lo))
        probes: tuple[float, ...]
        if min(r - lo, hi - r) < 2 * rel * r:  # close to an end: probe either side of it
            r = min(max(r, lo * (1 + 0.6 * rel)), hi * (1 - 0.6 * rel))
            probes = (r * (1 - 0.4 * rel), r * (1 + 0.4 * rel))
        else:
            probes = (r,)
        for q in probes:
            if not lo < q < hi:
                continue
            if probe(q):  # Illinois: an end kept twice in a row has its value halved
                f_lo, f_hi, last = value(dev_lo), (0.5 * f_hi if last == 1 else f_hi), 1
            else:
                f_lo, f_hi, last = (0.5 * f_lo if last == -1 else f_lo), value(dev_hi), -1
        if np.log(hi / lo) <= 0.5 * width:
            stalled, width = 0, np.log(hi / lo)
        else:
            stalled += 1
        if stalled == 2 and hi - lo >= rel * hi:  # not halved in two steps: bisect
            probe(np.sqrt(lo * hi))
            f_lo, f_hi = value(dev_lo), value(dev_hi)
            last, stalled, width = 0, 0, np.log(hi / lo)
    return lo


def _merge(a: Corner, b: Corner) -> Corner | None:
    """One corner replacing a and b, at the intersection of a's in-line and b's out-line."""
    m = np.column_stack([a.d_in, b.d_out])
    if abs(np.linalg.det(m)) < 1e-9:
        return None
    alpha, beta = np.linalg.solve(m, b.point - a.point)
    merged = Corner(a.point + alpha * a.d_in, a.d_in, b.d_out, a.first, b.last)
    if alpha < 0 or beta < 0 or abs(merged.turn) > MAX_MERGED_TURN:
        return None
    return merged


Window = Callable[[Corner], PolylineDistance]  # the input points near a corner


def _radii(corners: list[Corner], ends: list[np.ndarray], max_deviation: float,
           vx: np.ndarray, vy: np.ndarray,
           window: Window) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per corner: (allowed R, R the segments allow, R the deviation allows, in m; whether
    the limiting side is the incoming one).

    Each segment is first shared by the fillets at its ends at a common R; then, smallest R
    first, each corner takes what its neighbours leave of its two segments (a tiny turn next
    to a sharp corner limited by the deviation gets a long, gentle fillet, not a kink).
    """
    # signed: consecutive corners lie on one line, the later one ahead (else the merge failed)
    lines = [corners[0].d_in] + [c.d_out for c in corners]
    gaps = np.array([(b - a) @ d for a, b, d in zip(ends[:-1], ends[1:], lines)])
    need = np.array([0.0] + [c.unit.tangent for c in corners] + [0.0])
    share = gaps / np.maximum(need[:-1] + need[1:], 1e-12)  # common R each gap allows
    share[0] = share[-1] = np.inf  # end fillets may reach past the route's ends (_assemble)
    for c in corners:
        if c.dev_radius is None:
            c.dev_radius = _deviation_radius(c, c.unit, vx, vy,
                                             DEVIATION_MARGIN * max_deviation, window(c))
    dev = np.array([c.dev_radius for c in corners])
    radii = np.minimum(np.minimum(np.minimum(share[:-1], share[1:]), dev), MAX_RADIUS)
    r = np.concatenate([[0.0], radii, [0.0]])  # padded: the route's ends need nothing
    room = np.empty((len(corners), 2))
    for k in np.argsort(radii, kind="stable") + 1:  # Gauss-Seidel: stays feasible
        n = max(need[k], 1e-12)
        left = np.inf if k == 1 else (gaps[k - 1] - r[k - 1] * need[k - 1]) / n
        right = np.inf if k == len(corners) else (gaps[k] - r[k + 1] * need[k + 1]) / n
        room[k - 1] = left, right
        r[k] = min(left, right, dev[k - 1], MAX_RADIUS)
    fit = room.min(axis=1)
    return r[1:-1], fit, dev, room[:, 0] <= room[:, 1]


def smooth_polyline(x: ArrayLike, y: ArrayLike, min_radius: float, max_deviation: float,
                    where: str = "route", first_pose: int = 0) -> SmoothedRoute:
    """Fillet every corner of the polyline (m) with radii of at least min_radius (m), the
    path within max_deviation (m) of it; see the module docstring.

    first_pose: the input pose index of the first point, for messages (after a cut).
    Where a corner does not fit, the simplification is retried with the coarser tolerances
    of SIMPLIFY_RETRY (a small jog between two close opposite corners is then left out, the
    deviation measured against the input as always); if none fits, the error is the first
    one's.
    """
    x, y, pose = clean_points(x, y, where)
    keep = simplify_polyline(x, y, SIMPLIFY_SHARE * max_deviation)
    check_reversals(x[keep], y[keep], pose[keep], where, first_pose)
    errors: list[InputError] = []
    for share in (SIMPLIFY_SHARE,) + SIMPLIFY_RETRY:
        try:
            return _smooth_simplified(x, y, pose, share * max_deviation, min_radius,
                                      max_deviation, where, first_pose)
        except InputError as exc:
            errors.append(exc)
    raise errors[0]


def _smooth_simplified(x: np.ndarray, y: np.ndarray, pose: np.ndarray, tolerance: float,
                       min_radius: float, max_deviation: float, where: str,
                       first_pose: int) -> SmoothedRoute:
    """smooth_polyline on the polyline simplified within `tolerance` (m)."""
    keep = simplify_polyline(x, y, tolerance)
    vx, vy = x[keep], y[keep]

    def window(c: Corner) -> PolylineDistance:  # the input points near a corner
        lo, hi = keep[max(c.first - 2, 0)], keep[min(c.last + 2, keep.size - 1)]
        return PolylineDistance(x[lo:hi + 1], y[lo:hi + 1])

    s_vertex = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])[keep]

    def name(c: Corner) -> str:
        poses = (f"pose {first_pose + pose[keep[c.first]]}" if c.first == c.last else
                 f"poses {first_pose + pose[keep[c.first]]}-{first_pose + pose[keep[c.last]]}")
        return (f"{where}: corner at {poses} turns {np.rad2deg(abs(c.turn)):.0f} deg "
                f"at s = {s_vertex[c.first]:,.1f} m")

    pts = np.column_stack([vx, vy])
    corners = _corners(pts, max_deviation, vx, vy, window)
    ends = [pts[0]] + [c.point for c in corners] + [pts[-1]]
    radii = _radii(corners, ends, max_deviation, vx, vy, window)[0] if corners else np.array([])
    for c, r in zip(corners, radii):
        if r < min_radius:
            raise InputError(
                f"{name(c)} with room for R = {r:.1f} m within {max_deviation:g} m of the route "
                f"(planner.max_deviation), below planner.min_turn_radius = {min_radius:g} m")
    # measure the path against every input point; shrink the corners where it is over
    whole = PolylineDistance(x, y)
    for _ in range(MAX_SHRINK):
        route = _assemble(pts, corners, radii, whole, first_pose + pose[keep])
        over = np.flatnonzero(route.distance > max_deviation)
        if not over.size or not corners:
            break
        starts = np.array([a for a, _, _ in route.spans])
        stops = np.array([b for _, b, _ in route.spans])
        q = route.s[over][:, None]
        owner = np.argmin(np.maximum(np.maximum(starts - q, q - stops), 0.0), axis=1)
        for k in np.unique(owner):
            worst = float(route.distance[over][owner == k].max())
            if radii[k] <= min_radius * (1 + 1e-9):
                raise InputError(
                    f"{name(corners[k])}: even R = planner.min_turn_radius = {min_radius:g} m "
                    f"leaves the route by {worst:.1f} m > {max_deviation:g} m "
                    f"(planner.max_deviation)")
            factor = min(DEVIATION_MARGIN * max_deviation / worst, SHRINK_MAX_FACTOR)
            radii[k] = max(radii[k] * factor, min_radius)
    else:
        raise InputError(f"{where}: the smoothed path leaves the route by "
                         f"{route.max_deviation:.1f} m > {max_deviation:g} m "
                         f"(planner.max_deviation) near x = {route.deviation_at[0]:.0f} m, "
                         f"y = {route.deviation_at[1]:.0f} m")
    return route


def _corners(pts: np.ndarray, max_deviation: float, vx: np.ndarray, vy: np.ndarray,
             window: Window) -> list[Corner]:
    """The corners of the simplified polyline, merged across short segments where that
    gives a larger radius (chord chains, clusters of junction nodes)."""
    seg = np.diff(pts, axis=0)
    dirs = seg / np.linalg.norm(seg, axis=1)[:, None]
    cross = dirs[:-1, 0] * dirs[1:, 1] - dirs[:-1, 1] * dirs[1:, 0]
    corners = [Corner(pts[i], dirs[i - 1], dirs[i], i, i) for i in range(1, len(pts) - 1)
               if abs(cross[i - 1]) > 1e-12]
    blocked: set[tuple[int, int]] = set()
    while corners:
        ends = [pts[0]] + [c.point for c in corners] + [pts[-1]]
        radii, fit, dev, left = _radii(corners, ends, max_deviation, vx, vy, window)
        # segment-limited corners, smallest first: merge across the limiting gap if it helps
        order = [k for k in np.argsort(radii) if fit[k] < dev[k] * (1 - 1e-6)]
        for k in order:
            a, b = (k - 1, k) if left[k] else (k, k + 1)
            if a < 0 or b >= len(corners):
                continue
            key = (corners[a].first, corners[b].last)
            if key in blocked:
                continue
            merged = _merge(corners[a], corners[b])
            if merged is not None:
                trial = corners[:a] + [merged] + corners[b + 1:]
                t_ends = [pts[0]] + [c.point for c in trial] + [pts[-1]]
                t_radii = _radii(trial, t_ends, max_deviation, vx, vy, window)[0]
                if t_radii.min() > 0 and t_radii[a] > max(radii[a], radii[b]):
                    corners = trial
                    break
            blocked.add(key)
        else:
            break
    return corners


def _assemble(pts: np.ndarray, corners: list[Corner], radii: np.ndarray,
              distance: PolylineDistance, poses: np.ndarray) -> SmoothedRoute:
    """Straights and fillets in order, resampled about every SAMPLE_STEP in arc length and at
    every curvature break; `distance` to the original polyline measures the deviation,
    poses are the input pose index of each vertex of pts."""
    pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []  # x, y, k, h
    spans: list[tuple[float, float, float]] = []  # (s start, s end in m, turn in rad)
    clothoids: list[float] = []  # m, length of each fillet's clothoids
    current, s_at = pts[0], 0.0

    def straight(a: np.ndarray, b: np.ndarray, direction: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # heading from the line's direction, never from b - a
        n = max(int(np.ceil(np.linalg.norm(b - a) / SAMPLE_STEP)), 1)
        line = np.linspace(a, b, n + 1)
        return (line[:, 0], line[:, 1], np.zeros(n + 1),
                np.full(n + 1, np.arctan2(direction[1], direction[0])))

    for c, r in zip(corners, radii):
        fx, fy, fk, fh = c.unit.place(c, r)
        start = np.array([fx[0], fy[0]])
        ahead = (start - current) @ c.d_in  # < 0: an end fillet reaching behind the start
        if ahead > MIN_STRAIGHT:
            pieces.append(straight(current, start, c.d_in))
            s_at += float(np.linalg.norm(start - current))
        length = float(r * abs(c.turn) * (1 + CLOTHOID_SHARE))
        spans.append((s_at, s_at + length, c.turn))
        clothoids.append(float(r * abs(c.turn) * CLOTHOID_SHARE))
        s_at += length
        pieces.append((fx, fy, fk, fh))
        current = np.array([fx[-1], fy[-1]])
    last_dir = corners[-1].d_out if corners else (pts[-1] - pts[0]) / np.linalg.norm(
        pts[-1] - pts[0])
    if (pts[-1] - current) @ last_dir > MIN_STRAIGHT or not pieces:
        pieces.append(straight(current, pts[-1], last_dir))
    x, y, k, h = (np.concatenate([p[i] for p in pieces]) for i in range(4))
    # an end fillet longer than its end segment starts behind the first vertex (ends past
    # the last): the path then starts (ends) on the fillet where it passes nearest to it
    half = max(x.size // 2, 1)
    first = int(np.argmin(np.hypot(x[:half] - pts[0][0], y[:half] - pts[0][1])))
    last = half + int(np.argmin(np.hypot(x[half:] - pts[-1][0], y[half:] - pts[-1][1])))
    sa = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    spans = [(a - sa[first], b - sa[first], t) for a, b, t in spans]
    x, y, k, h = x[first:last + 1], y[first:last + 1], k[first:last + 1], h[first:last + 1]
    step = np.hypot(np.diff(x), np.diff(y))
    keep = np.concatenate([[True], step > 1e-9])
    x, y, k, h = x[keep], y[keep], k[keep], np.unwrap(h[keep])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    total = s[-1]
    # the curvature profile, exactly: linear between the kinks of each fillet, 0 between
    # (np.interp holds the end values, 0, beyond the first and last knots)
    knots = [[a, a + lc, b - lc, b] for (a, b, _), lc in zip(spans, clothoids)]
    knot_s = np.maximum.accumulate(np.ravel(knots)) if knots else np.zeros(1)
    knot_k = np.ravel([[0.0, np.sign(t) / r, np.sign(t) / r, 0.0]
                       for (_, _, t), r in zip(spans, radii)]) if knots else np.zeros(1)
    breaks = np.unique(np.clip(np.concatenate([[0.0, total], knot_s]), 0.0, total))
    uniform = np.linspace(0.0, total, max(int(np.ceil(total / SAMPLE_STEP)), 1) + 1)
    u = np.union1d(uniform, breaks)
    u = u[np.concatenate([[True], np.diff(u) > 1e-9])]
    x, y, h = (np.interp(u, s, a) for a in (x, y, h))
    k = np.interp(u, knot_s, knot_k)
    dist = distance(x, y)
    i = int(np.argmax(dist))
    info = [CornerFit(int(poses[c.first]), int(poses[c.last]), float(np.rad2deg(c.turn)),
                      float(r))
            for c, r in zip(corners, radii)]
    return SmoothedRoute(s=u, x=x, y=y, heading=h, curvature=k, corners=info, spans=spans,
                         max_deviation=float(dist[i]),
                         deviation_at=(float(x[i]), float(y[i])), breaks=breaks,
                         distance=dist)
