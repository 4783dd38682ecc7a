"""A previous plan as the first linearisation point of the sequential loop (warm start).

A replan of the rest of a route (route.plan_route with `warm`) starts the sequential convex
loop (sequential.solve_sequential) from the previous plan instead of the cold first guess: its
node speeds b (the power tangents of eq. (12) and the interval-time tangents of the limit
rows; the accelerations follow from b by eq. (18)), sideslip beta (the trust region's centre
and the main-gear linearisation), nose-gear force (the steering angle (4) linearisation),
whether the temperature rows (13) are on, and its reversal rows. Everything is mapped onto
the new grid by the arc length s (m of the route): the new grid covers [s0, end], the
previous one may start earlier. The seed is only a linearisation point: the solves, and the
tests that accept their answer, are those of a cold start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..route.geometry import Grid
from ..route.operators import midpoints

SAME_NODE = 1e-6  # m: a reversal row maps onto a new node this close to its old one
# m: a previous plan is of the same route if its path is this close to the new grid's at the
# same s (smoothing with other planner parameters moves it by less; another route by more)
SAME_ROUTE = 1.0

# per signal (F_yf, T_r - T_l): rows (step k, direction d), the step k = x_k+1 - x_k of the
# interval values (flyability.reversal_rows); stored with a plan as (s of node k + 1 in m, d)
ReversalRows = tuple[set[tuple[int, float]], set[tuple[int, float]]]
ReversalRowsS = tuple[set[tuple[float, float]], set[tuple[float, float]]]


class PreviousPlan(Protocol):
    """What a seed reads of a previous plan (a plan.Plan)."""

    grid: Grid
    v: np.ndarray  # m/s per node
    sideslip: np.ndarray  # rad per node
    nose_gear_force: np.ndarray  # N, held per interval (the last entry repeats)
    temperature_left: np.ndarray  # degC per node
    temperature_right: np.ndarray  # degC per node
    reversal_rows: ReversalRowsS


@dataclass(frozen=True)
class Seed:
    """The sequential loop's first linearisation point on a grid, SI units.

    b: m^2/s^2 per node, as mapped (sequential.solve_sequential clips it to the grid's limits and
    boundary conditions); beta: rad per node; nose_force: N per interval; hottest: degC, the
    previous plan's hottest motor temperature over the new grid's nodes (the temperature
    rows are on from the first solve if it came close to the limit); reversal: the rows
    against reversals of F_yf and T_r - T_l, in the new grid's steps.
    """

    b: np.ndarray
    beta: np.ndarray
    nose_force: np.ndarray
    hottest: float
    reversal: ReversalRows


def other_route(previous: Grid, grid: Grid) -> str | None:
    """Why the plan on grid `previous` is not one of the route of `grid` (None if it is): it
    must cover [grid.s[0], grid.s[-1]] and pass within SAME_ROUTE of every node there."""
    if previous.s[0] > grid.s[0] + SAME_ROUTE or abs(previous.s[-1] - grid.s[-1]) > SAME_ROUTE:
        return (f"the previous plan covers s = [{previous.s[0]:,.1f}, {previous.s[-1]:,.1f}] m, "
                f"not [{grid.s[0]:,.1f}, {grid.s[-1]:,.1f}] m: not a plan of this route")
    gap = np.hypot(np.interp(grid.s, previous.s, previous.x) - grid.x,
                   np.interp(grid.s, previous.s, previous.y) - grid.y)
    if gap.max() > SAME_ROUTE:
        k = int(np.argmax(gap))
        return (f"the previous plan's path is {gap[k]:,.1f} m off this route at s = "
                f"{grid.s[k]:,.1f} m: not a plan of this route")
    return None


def seed_from_plan(previous: PreviousPlan, grid: Grid) -> Seed:
    """The previous plan's linearisation point mapped by s onto `grid`: linear interpolation
    in s, held beyond the previous grid's ends."""
    old = previous.grid.s
    return Seed(b=np.interp(grid.s, old, previous.v**2),
                beta=np.interp(grid.s, old, previous.sideslip),
                nose_force=np.interp(midpoints(grid.s), midpoints(old),
                                     previous.nose_gear_force[:-1]),
                hottest=float(np.interp(grid.s, old, np.maximum(
                    previous.temperature_left, previous.temperature_right)).max()),
                reversal=(_map_rows(previous.reversal_rows[0], grid.s),
                          _map_rows(previous.reversal_rows[1], grid.s)))


def rows_at_s(rows: ReversalRows, s: np.ndarray) -> ReversalRowsS:
    """Reversal rows of the grid s as (arc length in m of the node between the step's two
    intervals, direction), for a later seed."""
    def at_s(kept: set[tuple[int, float]]) -> set[tuple[float, float]]:
        return {(float(s[k + 1]), d) for k, d in kept}

    return at_s(rows[0]), at_s(rows[1])


def _map_rows(rows: set[tuple[float, float]], s: np.ndarray) -> set[tuple[int, float]]:
    """Rows at node arc lengths (m) as steps of the grid s, where s has a node within
    SAME_NODE of the old one with an interval on either side (the others are dropped: the
    loop adds its own rows where an iterate reverses)."""
    out = set()
    for s_row, d in rows:
        node = int(np.argmin(np.abs(s - s_row)))
        if abs(s[node] - s_row) <= SAME_NODE and 1 <= node <= s.size - 2:
            out.add((node - 1, d))
    return out
