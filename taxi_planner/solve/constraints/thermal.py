"""The thermal family of eq. (33): the interval heats of each motor, the heat budget (29)
and the temperature limit (13) with cooling (elastic)."""

from __future__ import annotations

import numpy as np

from .formulation import Formulation, pinned


def add(f: Formulation) -> None:
    """The heat epigraphs where a heat budget or the temperature rows need them, then the
    rows of eq. (29) and of eq. (13)."""
    request, cones, v, e = f.request, f.cones, f.v, f.efforts
    grid, mo, heat_limit = request.grid, request.params.motor, request.heat_limit
    n, ds, m = grid.n_points, grid.ds, grid.n_points - 1
    limits = f.limits
    heat_scale = f.scales.t_ref**2 / f.scales.v_ref
    if heat_limit is not None or limits.thermal is not None:
        # the heat of each interval, dt T^2 = 2 ds T^2 / (sqrt b_i + sqrt b_i+1), is
        # heat_scale * ds * g with g * (c_i + c_i+1) >= 2 T^2
        c_sum = v.c[:-1] + v.c[1:]
        for side, tt in (("l", e.torque_l), ("r", e.torque_r)):
            g = cones.variable(f"g_{side}", m)
            cones.rotated_soc(g, c_sum, np.sqrt(2) * tt)
            f.heats.append(g)
    if heat_limit is not None:
        # eq. (29): the sum of the interval heats, row scaled to order 1
        for side, g in zip("lr", f.heats):
            f.quantities[f"heat_{side}"] = heat_scale * g.dot(ds)
            cones.nonneg(1 - (heat_scale / heat_limit) * g.dot(ds))
    if limits.thermal is not None:
        # eq. (13) per interval, theta in units of (theta_max - theta_amb) above ambient:
        # theta_k+1 >= decay theta_k + k_h gain heat_k. Exact where it is tight, and theta is
        # only bounded from above, so any feasible theta bounds the true temperature.
        decay, gain = limits.thermal.decay, limits.thermal.gain
        span = mo.temperature_max - mo.ambient_temperature
        rise = f.slack("temperature", n)
        for side, g in zip("lr", f.heats):
            theta = pinned(cones.variable(f"theta_{side}", n - 1), n,
                           (mo.start_temperature - mo.ambient_temperature) / span)
            cones.nonneg(theta[1:] - decay * theta[:-1]
                         - (mo.heat_coefficient * heat_scale / span * gain * ds) * g,
                         1 + rise - theta)
