"""The deadlines family of eq. (33): the required arrival times at the grid's deadline
nodes, on the inverse interval speeds of eq. (30)'s epigraph (elastic, at DEADLINE_WEIGHT:
the objective family charges the APU's idling to a take-off slot from the last one's slack)."""

from __future__ import annotations

from ..problem import deadline_rows
from .formulation import Formulation


def add(f: Formulation) -> None:
    """time to k + the dwell before k <= T_k (1 + late_k) per deadline node k."""
    grid = f.request.grid
    if grid.deadline is None:
        return
    # required arrival times, elastic (DEADLINE_WEIGHT)
    rows, bound = deadline_rows(grid, f.scales.v_ref)
    late = f.slack("deadline", bound.size)
    f.cones.nonneg(bound + late - rows @ f.v.d)
