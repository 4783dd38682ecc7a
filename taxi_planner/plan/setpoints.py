"""A plan as setpoints: resampled at a fixed period, the joints the ROS layer publishes, and
the blended (C1) steering angle between the planned intervals."""

from __future__ import annotations

import numpy as np

from .record import Plan


def resample(plan: Plan, period: float) -> dict[str, np.ndarray]:
    """The plan at a fixed time step `period` (s), for setpoints.

    Within each interval the acceleration is constant (the same assumption as the time
    formula), so s(t) and v(t) are exact; the torques and the nose-gear force are held over
    their interval, as planned (zero-order hold); the steering angle follows
    blended_steering through the intervals' midpoints, flat before the first and after the
    last; the sideslip and the path are interpolated in s. At a hold-short stop the aircraft
    stands for the dwell (zero speed, acceleration and efforts); the steering angle runs
    between the neighbouring intervals' as blended_steering has it.
    """
    if not period > 0:
        raise ValueError("period must be positive")
    t_out = np.arange(0.0, plan.t[-1], period)
    t_out = np.append(t_out, plan.t[-1]) if plan.t[-1] - t_out[-1] > 1e-9 else t_out
    k = np.clip(np.searchsorted(plan.t, t_out, side="right") - 1, 0, plan.t.size - 2)
    depart = plan.departures()
    tau = t_out - depart[k]
    acc = plan.a[k]
    standing = None
    if plan.grid.dwell is not None:
        standing = tau < 0  # within the dwell at node k
        tau, acc = np.maximum(tau, 0.0), np.where(standing, 0.0, acc)
    v = plan.v[k] + acc * tau
    s = np.minimum(plan.grid.s[k] + plan.v[k] * tau + 0.5 * acc * tau**2, plan.grid.s[-1])
    out = {"t": t_out, "s": s, "v": v, "a": acc}
    for key in ("torque_left", "torque_right", "nose_gear_force"):
        out[key] = getattr(plan, key)[k] if standing is None else np.where(
            standing, 0.0, getattr(plan, key)[k])
    delta = plan.held("steering_angle")
    # the intervals' midpoints in time, each from its node's departure to the next arrival
    knots = np.concatenate([[0.0], 0.5 * (depart[:-1] + plan.t[1:]), [plan.t[-1]]])
    out["steering_angle"], out["steering_rate"] = blended_steering(
        knots, np.concatenate([delta[:1], delta, delta[-1:]]), t_out)
    out["sideslip"] = np.interp(s, plan.grid.s, plan.sideslip)
    out["heading"] = np.interp(s, plan.grid.s, plan.grid.heading)
    out["x"] = np.interp(s, plan.grid.s, plan.grid.x)
    out["y"] = np.interp(s, plan.grid.s, plan.grid.y)
    return out


def setpoint_arrays(plan: Plan, period: float) -> dict[str, np.ndarray]:
    """Positions, velocities and accelerations (n_samples, 4) of the joints, and t.

    Within a sample interval every joint moves at the constant acceleration given at its start
    (the last point's is 0: the plan ends at rest when planner.end_speed is 0). The path and
    wheel joints are exact within each grid interval (constant acceleration, the time formula's
    assumption); the nose-gear angle and rate are those of resample (C1, the rate within
    the planned steps, so within aircraft.steering_rate_max). The joints of the ROS
    setpoints (ros.convert.JOINTS): path s (m), the wheel angles s / R_R (rad), the steering
    angle (rad).
    """
    out = resample(plan, period)
    t, rr = out["t"], plan.params.aircraft.wheel_radius
    v = out["v"].copy()
    if plan.params.planner.end_speed == 0:
        v[-1] = 0.0  # the solver's last b is 0 to its tolerance (v about 1e-6 m/s)
    delta, rate = out["steering_angle"], out["steering_rate"].copy()
    if v[-1] == 0:
        rate[-1] = 0.0
    pos = np.column_stack([out["s"], out["s"] / rr, out["s"] / rr, delta])
    vel = np.column_stack([v, v / rr, v / rr, rate])
    acc = np.zeros_like(vel)
    acc[:-1] = np.diff(vel, axis=0) / np.diff(t)[:, None]
    effort = np.column_stack([np.zeros_like(t), out["torque_left"], out["torque_right"],
                              out["nose_gear_force"]])
    return {"t": t, "positions": pos, "velocities": vel, "accelerations": acc,
            "effort": effort}


def blended_steering(knots: np.ndarray, angle: np.ndarray,
                     t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steering angle (rad) and rate (rad/s) at times t (s): the lines between the knots
    (t, angle), each corner rounded by a parabola over +-h around its knot, h half the shorter
    of the two segments there. C1 (a rate without jumps, for a controller), and the rate runs
    linearly from one segment's slope to the next, so it never exceeds the larger of the two:
    the steps that the steering rate limit bounds (plan.verify.verify). The angle stays between the
    two lines, within |change of slope| h / 4 of the knot's value."""
    span = np.diff(knots)
    slope = np.diff(angle) / span
    k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, span.size - 1)
    value, rate = angle[k] + slope[k] * (t - knots[k]), slope[k].copy()
    half = 0.5 * np.minimum(span[:-1], span[1:])  # per interior knot 1 .. m-1
    for j in (k, k + 1):  # the knots either side; their blends do not overlap
        inner = (j >= 1) & (j <= half.size)
        jj = np.where(inner, j, 1)
        h = half[jj - 1]
        tau = t - (knots[jj] - h)
        on = inner & (tau >= 0) & (tau <= 2 * h)
        s0, s1 = slope[jj - 1], slope[jj]
        blend = angle[jj] - s0 * h + s0 * tau + (s1 - s0) * tau**2 / (4 * h)
        value, rate = (np.where(on, blend, value),
                       np.where(on, s0 + (s1 - s0) * tau / (2 * h), rate))
    return value, rate


