"""The rates family of eq. (33): the longitudinal jerk bound between neighbouring intervals
and, from a start state, against its acceleration (elastic), on the tangent of the interval
times (LimitRows.dt_tangent)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...route.operators import midpoints
from ..affine import Affine
from .formulation import Formulation


@dataclass(frozen=True)
class TimeGaps:
    """The tangent of the interval times (s) at the linearisation point, per interval
    (dt_tan); the time between neighbouring intervals' midpoints there (gap0, s); and that
    time's tangent as a fraction of gap0 (gap_rel)."""

    dt_tan: Affine
    gap0: np.ndarray
    gap_rel: Affine


def time_gaps(f: Formulation) -> TimeGaps | None:
    """The rate limits' time gaps, or None without an interval-time tangent (or one
    interval)."""
    tangent, v = f.limits.dt_tangent, f.v
    if tangent is None or f.request.grid.n_points - 1 <= 1:
        return None
    dt0, g_lo, g_hi, b_hat = tangent.dt, tangent.slope_start, tangent.slope_end, tangent.b
    # the time between neighbouring intervals' midpoints, (dt_k + dt_k+1) / 2, by the
    # tangent of the interval times (a lower bound, so every rate bound below is
    # conservative), as a fraction of its value at b_hat
    dt_tan = dt0 + g_lo * (v.b[:-1] - b_hat[:-1]) + g_hi * (v.b[1:] - b_hat[1:])
    gap0 = midpoints(dt0)
    gap_rel = (0.5 / gap0) * (dt_tan[:-1] + dt_tan[1:])
    return TimeGaps(dt_tan=dt_tan, gap0=gap0, gap_rel=gap_rel)


def add(f: Formulation) -> None:
    """The jerk rows, and the start state's."""
    jerk_max, gaps, limits = f.request.params.planner.jerk_max, time_gaps(f), f.limits
    if gaps is None or jerk_max is None or limits.dt_tangent is None:
        return
    a, m, cones = f.v.a, f.request.grid.n_points - 1, f.cones
    # |a_k+1 - a_k| <= j_max * gap
    cones.abs_le(a.diff() / (jerk_max * gaps.gap0), gaps.gap_rel + f.slack("jerk", m - 1))
    if limits.start_acceleration is not None:
        # continuity with the start state: |a_0 - a0| <= j_max dt_0 / 2
        dt0 = limits.dt_tangent.dt
        cones.abs_le((a[:1] - limits.start_acceleration) / (jerk_max * dt0[0] / 2),
                     gaps.dt_tan[:1] / dt0[0] + f.slack("start_jerk", 1))
