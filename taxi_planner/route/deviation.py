"""The exact distance from points to a polyline: how far a smoothed path deviates from the
route it smooths (route.smoothing keeps it within planner.max_deviation)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from .geometry import segment_distance

SHORT_SEGMENT = 2.0  # m: segments up to this long are indexed in a k-d tree
BRUTE_FORCE_PAIRS = 4_000_000  # point-segment pairs computed at once


class PolylineDistance:
    """Exact distance (m) from points to the nearest point of a polyline (vx, vy), as a
    callable built once per polyline.

    Long segments are checked by brute force (in chunks); short ones (dense samples) through
    a k-d tree of their midpoints, within the radius that can hold the nearest one.
    """

    def __init__(self, vx: ArrayLike, vy: ArrayLike):
        vx, vy = np.asarray(vx, dtype=float), np.asarray(vy, dtype=float)
        if vx.size == 1:
            vx, vy = np.repeat(vx, 2), np.repeat(vy, 2)
        ax, ay, bx, by = vx[:-1], vy[:-1], vx[1:], vy[1:]
        long = np.hypot(bx - ax, by - ay) > SHORT_SEGMENT
        self.long = ax[long], ay[long], bx[long], by[long]
        self.short = ax[~long], ay[~long], bx[~long], by[~long]
        self.tree: cKDTree | None = None
        if (~long).any():
            ax, ay, bx, by = self.short
            self.tree = cKDTree(np.column_stack([ax + bx, ay + by]) / 2)

    def __call__(self, px: ArrayLike, py: ArrayLike) -> np.ndarray:
        px, py = np.asarray(px, dtype=float).ravel(), np.asarray(py, dtype=float).ravel()
        best = np.full(px.size, np.inf)
        la, lb, lc, ld = self.long
        if la.size:
            chunk = max(BRUTE_FORCE_PAIRS // la.size, 1)
            for i in range(0, px.size, chunk):
                q = slice(i, i + chunk)
                best[q] = segment_distance(px[q, None], py[q, None], la, lb, lc, ld).min(axis=1)
        if self.tree is None:
            return best
        ax, ay, bx, by = self.short
        pts = np.column_stack([px, py])
        _, j = self.tree.query(pts)
        # the nearest short segment has its midpoint within (upper bound) + half a length
        upper = np.minimum(best, segment_distance(px, py, ax[j], ay[j], bx[j], by[j]))
        found = self.tree.query_ball_point(pts, upper + SHORT_SEGMENT / 2 + 1e-9)
        counts = np.fromiter((len(f) for f in found), dtype=int, count=px.size)
        owner = np.repeat(np.arange(px.size), counts)
        seg = np.concatenate([np.asarray(f, dtype=int) for f in found])
        d = segment_distance(px[owner], py[owner], ax[seg], ay[seg], bx[seg], by[seg])
        np.minimum.at(upper, owner, d)
        return upper


def distance_to_polyline(px: ArrayLike, py: ArrayLike, vx: ArrayLike,
                         vy: ArrayLike) -> np.ndarray:
    """Exact distance (m) from each point (px, py) to the nearest point of the polyline
    (vx, vy), all in m."""
    return PolylineDistance(vx, vy)(px, py)
