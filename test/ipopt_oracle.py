"""CasADi + IPOPT on the planner's grid: the oracle for the fuel-optimal and heat-limited setups.

Problem (33) of the paper with the zero-sideslip model, written again from the paper (the
main-gear forces from test/paper_model.py; nothing from taxi_planner.model or .solve), as a
smooth nonlinear programme that IPOPT solves by its own interior-point method:

- the planner's staggered discretisation: b = v^2 per grid node; T_l, T_r, F_yf and the
  positive parts T_l^+, T_r^+ held per interval, with the interval's exact acceleration
  a = (b_i+1 - b_i) / (2 ds) (eq. 18 for constant a) and b, kappa at the midpoint (the
  means of the ends), kappa' the interval's slope;
- eqs. (23)-(25) as equality constraints at the interval midpoints;
- bounds (11), the power line (28) on |T| at both ends of each interval, the nose-gear
  bound at both ends' b of each interval (eq. 24 there: F_yf + m kappa (b_end - b_mid)),
  eq. (34), b(0), b(end);
- cost eps C_T + (1 - eps) C_F, eqs. (30) and (32): time sum 2 ds / (sqrt b_i + sqrt b_i+1),
  drive fuel c_1 / R_R times the sum of (T_l^+ + T_r^+) ds;
- heat (29) per motor as dt T^2 per interval.

The problem is convex, so IPOPT's local optimum is the global one: the planner's answer must
be no worse.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import paper_model

from taxi_planner.params import Params


def ipopt_plan(s, curvature, speed_limit, params: Params, epsilon: float,
               heat_limit: float | None) -> dict:
    """Solve on the grid; returns the arrays (SI) and paper_model.objective of the answer."""
    ac, mo, apu, pl = params.aircraft, params.motor, params.apu, params.planner
    n = s.size
    ds = ca.DM(np.diff(s))
    v_ref = float(speed_limit.max())
    b_ref, t_ref, f_ref = v_ref**2, mo.torque_max, ac.nose_force_max
    weight = ac.mass * ac.gravity
    rr = ac.wheel_radius

    m = n - 1  # intervals: the efforts are held over each (the planner's staggered scheme)
    kap_mid = ca.DM(0.5 * (curvature[:-1] + curvature[1:]))
    rate = ca.DM(np.diff(curvature) / np.diff(s))  # the exact slope of a linear curvature
    f_main = ca.DM(np.sum(paper_model.main_gear_forces(np.asarray(kap_mid).ravel(), params),
                          axis=0))

    x = ca.SX.sym("x", n + 5 * m)
    bt = x[:n]  # b / v_ref^2 at the nodes
    tl, tr, f, p_l, p_r = ca.vertsplit(x[n:], m)  # T / T_max, F / F_max, T^+ per interval
    b, t_l, t_r, f_yf = b_ref * bt, t_ref * tl, t_ref * tr, f_ref * f
    a = b_ref * (bt[1:] - bt[:-1]) / (2 * ds)  # eq. (18): constant a over each interval
    b_mid = 0.5 * (b[1:] + b[:-1])
    rows, lo, hi = [], [], []

    def add(expr, low, high):
        rows.append(expr)
        lo.append(np.broadcast_to(low, expr.shape[0]))
        hi.append(np.broadcast_to(high, expr.shape[0]))

    # eqs. (23)-(25) at the interval midpoints, rows scaled by m g (and m g b_f for yaw)
    f_r = ac.rolling_coefficient * weight
    add(((t_l + t_r) / rr - f_r - ac.mass * a) / weight, 0, 0)
    add((f_yf + f_main - ac.mass * kap_mid * b_mid) / weight, 0, 0)
    add((ac.nose_gear_x * f_yf + ac.half_track * (t_r - t_l) / rr - ac.main_gear_x * f_main
         - ac.yaw_inertia * (rate * b_mid + kap_mid * a)) / (weight * ac.nose_gear_x), 0, 0)
    line = (mo.torque_max - mo.power_slope * (b - mo.power_knee)) / t_ref
    for tt in (tl, tr):  # eq. (28) on |T|, as in (33), at both ends of each interval
        for end in (line[:-1], line[1:]):
            add(end - tt, 0, np.inf)
            add(end + tt, 0, np.inf)
    for end in (b[:-1], b[1:]):  # the nose-gear bound at both ends' b, by eq. (24)
        add((f_yf + ac.mass * kap_mid * (end - b_mid)) / f_ref, -1, 1)
    add(p_l - tl, 0, np.inf)  # positive parts
    add(p_r - tr, 0, np.inf)
    root = ca.sqrt(bt)  # sqrt(b) / v_ref
    dt = 2 * ds / (v_ref * (root[:-1] + root[1:]))
    time = ca.sum1(dt)
    if heat_limit is not None:
        for tt in (tl, tr):  # eq. (29), the held torque's T^2 dt per interval
            heat = t_ref**2 * ca.sum1(dt * tt**2)
            add(heat / heat_limit, -np.inf, 1)
    plus = p_l + p_r
    drive = apu.fuel_per_watt * t_ref / rr * ca.sum1(ds * plus)
    cost = epsilon * time + (1 - epsilon) * (apu.idle_fuel_flow * time + drive)
    scale = (epsilon + (1 - epsilon) * apu.idle_fuel_flow) * float(s[-1] / v_ref)

    # variable bounds: eq. (34) and the end speeds on b, eq. (11), the nose-gear bound
    b_hi = speed_limit**2 / b_ref
    b_lo = np.full(n, 1e-8)
    b_lo[0] = b_hi[0] = pl.start_speed**2 / b_ref
    b_lo[-1] = b_hi[-1] = pl.end_speed**2 / b_ref
    one = np.ones(m)
    lbx = np.concatenate([b_lo, -one, -one, -one, 0 * one, 0 * one])
    ubx = np.concatenate([b_hi, one, one, one, one, one])
    # start: accelerate and brake at 0.3 m/s^2 under the speed limits (feasible in b only)
    guess = np.minimum.reduce([speed_limit**2, pl.start_speed**2 + 0.6 * s,
                               pl.end_speed**2 + 0.6 * (s[-1] - s)])
    x0 = np.concatenate([guess / b_ref, np.zeros(5 * m)])
    solver = ca.nlpsol("oracle", "ipopt", {"x": x, "f": cost / scale, "g": ca.vertcat(*rows)},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                       "tol": 1e-10, "max_iter": 500}})
    res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lo), ubg=np.concatenate(hi))
    stats = solver.stats()
    val = np.asarray(res["x"]).ravel()
    b_val = b_ref * val[:n]
    tl_val, tr_val = t_ref * val[n:n + m], t_ref * val[n + m:n + 2 * m]
    out = paper_model.objective(s, b_val, tl_val, tr_val, params, epsilon)
    return {**out, "b": b_val, "a": np.diff(b_val) / (2 * np.diff(s)), "torque_left": tl_val,
            "torque_right": tr_val, "nose_force": f_ref * val[n + 2 * m:n + 3 * m],
            "status": stats["return_status"], "iterations": stats["iter_count"]}
