"""The steering family of eq. (33): the nose-wheel steering angle, eq. (4) linearised at the
previous iterate (LimitRows.steering), within its bound, and its rate between neighbouring
intervals on the tangent of the interval times (elastic)."""

from __future__ import annotations

from .formulation import Formulation
from .rates import time_gaps


def add(f: Formulation) -> None:
    """The steering angle and rate rows, where the aircraft has those bounds."""
    st, ac = f.limits.steering, f.request.params.aircraft
    if st is None:
        return
    v, cones, m = f.v, f.cones, f.request.grid.n_points - 1
    # eq. (4) linearised
    delta = st.angle + st.d_force * (f.scales.f_ref * f.efforts.nose - st.force)
    if v.sideslip is not None:
        delta = (delta + st.d_beta * (v.sideslip.mid - st.beta)
                 + st.d_dbeta * (v.sideslip.rate - st.dbeta))
    if ac.steering_angle_max is not None:
        cones.abs_le(delta / ac.steering_angle_max, 1 + f.slack("steering_angle", m))
    gaps = time_gaps(f)
    if ac.steering_rate_max is not None and gaps is not None:
        cones.abs_le(delta.diff() / (ac.steering_rate_max * gaps.gap0),
                     gaps.gap_rel + f.slack("steering_rate", m - 1))
