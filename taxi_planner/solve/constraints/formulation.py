"""What the constraint families of eq. (33) share: the request's scales, the decision
variables and the kinematics they fix, the effort rows, and what the families collect (the
slacks of the elastic limits, the quantities a Solution is read from, the interval heats).

Discretisation (model notes 5), staggered: b = v^2 (and a free sideslip beta) at the grid
nodes; the efforts (T_l, T_r, F_yf) are held over each interval, with the interval's exact
acceleration a = (b[i+1] - b[i]) / (2 ds[i]) (eq. 18 for constant a), b at the midpoint the
mean of the ends, and beta, beta' and beta'' at the midpoint from the nodes. Every variable
is scaled to order 1 (model notes 6): b by v_ref^2 (v_ref the route's top speed limit),
torques by T_max, the nose force by F_yf,max, sqrt(b) by v_ref.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ...route.operators import interval_derivative_matrix, interval_second_derivative_matrix
from ..affine import Affine
from ..cones import ConeBuilder
from ..problem import LimitRows, Request


@dataclass(frozen=True)
class Scales:
    """The scales of the variables: v_ref (m/s, the route's top speed limit), b_ref = v_ref^2
    (m^2/s^2), t_ref = T_max (N m), f_ref = F_yf,max (N)."""

    v_ref: float
    b_ref: float
    t_ref: float
    f_ref: float


@dataclass(frozen=True)
class SideslipVariables:
    """The free sideslip: beta at the nodes (rad), and at the interval midpoints beta, beta'
    (rad/m) and beta'' (rad/m^2) from the nodes (route.operators)."""

    beta: Affine
    mid: Affine
    rate: Affine
    second: Affine


@dataclass(frozen=True)
class Variables:
    """The decision variables and the kinematics they fix, as Affine expressions.

    bt: b / b_ref at the nodes, the ends fixed by the boundary speeds, the hold-short stops 0;
    b: b in m^2/s^2; c: c <= sqrt(b) / v_ref at the nodes (the time epigraph, eq. 30);
    d: d >= v_ref / (sqrt b_i + sqrt b_i+1) per interval; sigma: the elastic slack per
    interval (0.0 without elastic bounds); a: m/s^2 per interval (eq. 18); b_mid: m^2/s^2,
    the intervals' means; sideslip: the free sideslip, or None (a prescribed one)."""

    bt: Affine
    b: Affine
    c: Affine
    d: Affine
    sigma: Affine | float
    a: Affine
    b_mid: Affine
    sideslip: SideslipVariables | None


@dataclass(frozen=True)
class EffortRows:
    """Eqs. (23)-(25) per interval, each effort by its bound: T_l / T_max, T_r / T_max and
    F_yf / F_yf,max (solve.constraints.efforts)."""

    torque_l: Affine
    torque_r: Affine
    nose: Affine


@dataclass
class Formulation:
    """Eq. (33) under construction: the request, its cone rows, scales, variables, effort
    rows and power caps (c0, k per wheel: c0 - k b in N m per node, problem.power_caps);
    quantities (name -> SI Affine, for the Readout), slacks (name -> the slack variables of
    an elastic limit, in creation order) and heats (the scaled interval heats per motor,
    left and right) as the families add them."""

    request: Request
    cones: ConeBuilder
    scales: Scales
    v: Variables
    efforts: EffortRows
    caps: list[tuple[np.ndarray, np.ndarray]]
    quantities: dict[str, Affine] = field(default_factory=dict)
    slacks: dict[str, Affine] = field(default_factory=dict)
    heats: list[Affine] = field(default_factory=list)

    @property
    def limits(self) -> LimitRows:
        """The request's limit rows (none: LimitRows())."""
        return self.request.limits or LimitRows()

    def slack(self, name: str, size: int) -> Affine:
        """A new nonnegative slack of an elastic limit, weighted in the objective."""
        self.slacks[name] = self.cones.variable(f"slack_{name}", size, nonneg=True)
        return self.slacks[name]


def midpoints(x: Affine) -> Affine:
    """The mean of each interval's end values (as route.operators.midpoints)."""
    return 0.5 * (x[:-1] + x[1:])


def scales(request: Request) -> Scales:
    """The request's scales (Scales)."""
    v_ref = float(np.max(request.grid.speed_limit))
    params = request.params
    return Scales(v_ref=v_ref, b_ref=v_ref**2, t_ref=params.motor.torque_max,
                  f_ref=params.aircraft.nose_force_max)


def pinned(var: Affine, n: int, first: float, last: float | None = None,
           zeros: np.ndarray | None = None) -> Affine:
    """A node vector of n entries: first (and last, and those at zeros: 0) fixed, the others
    the entries of var."""
    inner = np.arange(1, n - (last is not None))
    if zeros is not None:
        inner = np.setdiff1d(inner, zeros)
    embed = sp.csr_matrix((np.ones(inner.size), (inner, np.arange(inner.size))),
                          shape=(n, inner.size))
    const = np.zeros(n)
    const[0] = first
    if last is not None:
        const[-1] = last
    return embed @ var + const


def variables(request: Request, cones: ConeBuilder, scale: Scales) -> Variables:
    """The decision variables b, beta (a free sideslip), c, d and sigma (elastic), in this
    order, and the kinematics of eq. (18)."""
    grid, pl = request.grid, request.params.planner
    n, ds, b_ref = grid.n_points, grid.ds, scale.b_ref
    m = n - 1  # intervals: the efforts are held over each
    # b / v_ref^2 at the nodes, the ends fixed by the boundary speeds, the hold-short stops 0
    stops = grid.stops
    zeros = stops if stops.size else None
    ends = pl.start_speed**2 / b_ref, pl.end_speed**2 / b_ref
    bt = pinned(cones.variable("b", n - 2 - stops.size), n, ends[0], ends[1], zeros)
    free = request.effort.D_beta is not None
    beta = cones.variable("beta", n) if free else None  # at the nodes
    # c <= sqrt(b) / v_ref, tight at the optimum (the time needs it): sqrt(b) at the fixed ends
    # and 0 at the stops (a node at rest has c = 0 exactly, not to the cone's tolerance, which
    # would show in its intervals' times)
    root = np.sqrt(ends)
    c = pinned(cones.variable("c", n - 2 - stops.size), n, float(root[0]), float(root[1]),
               zeros)
    d = cones.variable("d", m)  # d >= v_ref / (sqrt b_i + sqrt b_i+1)
    sigma = cones.variable("sigma", m, nonneg=True) if request.elastic is not None else 0.0
    b = b_ref * bt
    # eq. (18) per interval, exactly: constant a over the interval, b_mid the ends' mean
    a = (b_ref / (2 * ds)) * bt.diff()
    sideslip = None
    if beta is not None:
        sideslip = SideslipVariables(beta=beta, mid=midpoints(beta),
                                     rate=interval_derivative_matrix(grid.s) @ beta,
                                     second=interval_second_derivative_matrix(grid.s) @ beta)
    return Variables(bt=bt, b=b, c=c, d=d, sigma=sigma, a=a, b_mid=midpoints(b),
                     sideslip=sideslip)
