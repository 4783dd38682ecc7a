"""The objective family of eq. (33): the travel time (30) with its epigraphs, the fuel (32)
(drive fuel, and the APU idling to a take-off slot), the weighted sum (33) and its scale,
the weights of the elastic and limit slacks, and the smoothing term."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..affine import Affine
from ..problem import DEADLINE_WEIGHT, LIMIT_WEIGHT, SMOOTHING, idle_time_to_slot
from .formulation import Formulation


@dataclass(frozen=True)
class Costs:
    """The travel time (s, eq. 30) and the drive fuel (kg, eq. 32) as Affine expressions."""

    travel_time: Affine
    drive_fuel: Affine


def add_costs(f: Formulation) -> Costs:
    """The time epigraphs (30), the travel time and the drive fuel's positive torque parts."""
    request, cones, v, e = f.request, f.cones, f.v, f.efforts
    grid, ac, apu = request.grid, request.params.aircraft, request.params.apu
    n, ds, m = grid.n_points, grid.ds, grid.n_points - 1
    # eq. (30) epigraphs: c^2 <= b, d (c_i + c_i+1) >= 1
    stops = grid.stops
    if stops.size:
        moving = np.setdiff1d(np.arange(1, n - 1), stops)
        cones.rotated_soc(v.bt[moving], Affine.constant(np.ones(moving.size)), v.c[moving])
    else:
        cones.rotated_soc(v.bt[1:-1], Affine.constant(np.ones(n - 2)), v.c[1:-1])
    cones.rotated_soc(v.d, v.c[:-1] + v.c[1:], Affine.constant(np.ones(m)))
    travel_time = (2 / f.scales.v_ref) * v.d.dot(ds)  # eq. (30)
    if grid.dwell is not None:  # the stops' dwells, a constant
        travel_time = travel_time + float(grid.dwell.sum())
    drive_fuel = Affine.constant(np.zeros(1))
    if request.epsilon < 1:
        pos_l = cones.variable("pos_l", m, nonneg=True)
        pos_r = cones.variable("pos_r", m, nonneg=True)
        cones.nonneg(pos_l - e.torque_l, pos_r - e.torque_r)
        # eq. (32): c_1 / R_R * integral of (T_l^+ + T_r^+) ds, exact for held torques
        drive_fuel = (apu.fuel_per_watt * f.scales.t_ref / ac.wheel_radius) * (
            pos_l + pos_r).dot(ds)
    return Costs(travel_time=travel_time, drive_fuel=drive_fuel)


def add(f: Formulation, costs: Costs) -> Affine:
    """Eq. (33) scaled to order 1, with the slacks' weights and the smoothing term: the
    objective the conic solver minimises. Records the Solution's quantities in f."""
    request, cones, v, e = f.request, f.cones, f.v, f.efforts
    grid, apu, epsilon = request.grid, request.params.apu, request.epsilon
    m = grid.n_points - 1
    travel_time = costs.travel_time
    late = f.slacks.get("deadline")  # solve.constraints.deadlines
    idle_time = travel_time if late is None else idle_time_to_slot(
        grid, travel_time, late[late.rows - 1:])
    fuel = apu.idle_fuel_flow * idle_time + costs.drive_fuel  # eq. (32), idling to the slot
    objective = epsilon * travel_time + (1 - epsilon) * fuel  # eq. (33)
    # objective scale: the cost of a plan at v_ref
    t_nominal = float((grid.s[-1] - grid.s[0]) / f.scales.v_ref)
    cost_scale = (epsilon + (1 - epsilon) * apu.idle_fuel_flow) * t_nominal
    scaled = objective / cost_scale
    if request.elastic is not None and isinstance(v.sigma, Affine):
        scaled = scaled + request.elastic * v.sigma.total()
    for name, rows in f.slacks.items():
        weight = DEADLINE_WEIGHT if name == "deadline" else LIMIT_WEIGHT
        scaled = scaled + weight * rows.total()
    if m > 1:
        # The efforts see b through the interval means and the accelerations; an alternating
        # b under a binding midpoint bound (the nose-gear force in a tight arc) is seen by the
        # time only at second order, so the solver's tolerance leaves it in a (chatter of the
        # torque sum); a tiny total variation of a picks the smooth optimum:
        # |diff a| <= u, SMOOTHING * sum u
        u = cones.variable("abs_da", m - 1)
        cones.abs_le(v.a.diff(), u)
        scaled = scaled + SMOOTHING * u.total()
    t_ref, f_ref = f.scales.t_ref, f.scales.f_ref
    f.quantities.update(objective=objective, b=v.b, a=v.a, torque_l=t_ref * e.torque_l,
                        torque_r=t_ref * e.torque_r, nose_force=f_ref * e.nose,
                        travel_time=travel_time, drive_fuel=costs.drive_fuel)
    if isinstance(v.sigma, Affine):
        f.quantities["sigma"] = v.sigma
    if v.sideslip is not None:
        f.quantities["beta"] = v.sideslip.beta
    return scaled
