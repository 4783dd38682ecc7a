"""Independent oracles for optimality on the reference route (paper cornering model, power
line (28), so that problem (33) is convex and its optimum unique):

- TOPP-RA for the time-optimal setup T (test/toppra_oracle.py);
- CasADi + IPOPT for the fuel-optimal and heat-limited setups C, HC, HT
  (test/ipopt_oracle.py);
- Clarabel's own duality gap on the planner's convex problem, a dual certificate.

Both oracles build eqs. (23)-(25) from the paper (test/paper_model.py), not through
taxi_planner.model. Tolerances are the observed agreement, not a loose margin.
"""

import cvxpy as cp
import numpy as np
import paper_model
import pytest
from conftest import PAPER
from cvxpy_reference import plan_with_reference
from ipopt_oracle import ipopt_plan
from toppra_oracle import toppra_time

from taxi_planner.apps.table2 import HEAT_LIMIT_HT
from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.solve.clarabel_backend import options

LINE = PAPER.replace("planner", power_model="line")
SETUPS = {"T": (1.0, None), "C": (0.0, None), "HT": (1.0, HEAT_LIMIT_HT),
          "HC": (0.0, HEAT_LIMIT_HT)}


@pytest.fixture(scope="module")
def line_plans(reference_route):
    """The four Table II setups with the paper's line (28), keyed by name."""
    return {name: plan_route(reference_route, LINE.replace("planner", epsilon=eps,
                                                           heat_limit=heat))
            for name, (eps, heat) in SETUPS.items()}


def paper_objective(plan):
    """eps C_T + (1 - eps) C_F of the planner's arrays, recomputed from the paper."""
    return paper_model.objective(plan.grid.s, plan.v**2, plan.held("torque_left"),
                                 plan.held("torque_right"), plan.params, plan.epsilon)


def test_paper_efforts_reproduce_the_plan(line_plans):
    """The oracles' own eqs. (23)-(25) give the planner's held efforts from its node speeds,
    at each interval's midpoint with the interval's exact acceleration: the model, not only
    the solver, is checked (to 1e-6 of m g)."""
    for plan in line_plans.values():
        g, ac = plan.grid, plan.params.aircraft
        b = plan.v**2
        kappa = 0.5 * (g.curvature[:-1] + g.curvature[1:])
        e = paper_model.efforts(kappa, np.diff(g.curvature) / g.ds, plan.params).at(
            np.diff(b) / (2 * g.ds), 0.5 * (b[:-1] + b[1:]))
        weight = ac.mass * ac.gravity
        tol = 1e-6 * weight * ac.wheel_radius
        np.testing.assert_allclose(e[:, 0], plan.held("torque_left"), atol=tol)
        np.testing.assert_allclose(e[:, 1], plan.held("torque_right"), atol=tol)
        np.testing.assert_allclose(e[:, 2], plan.held("nose_gear_force"), atol=1e-6 * weight)


def test_time_optimal_matches_toppra(reference_route, line_plans):
    """T against TOPP-RA on the same grid. TOPP-RA checks its constraints at the nodes; the
    planner holds each torque over its interval within the power line at both ends' speeds
    (exact for the held torque), which costs time where the line binds on the 20 m straight
    intervals, and the nose-gear bound at both ends' speeds with each curve interval's own
    curvature (conic.build): first-order grid errors, never faster. Observed +0.37 % at the
    default grid and +0.15 % at 5 m straights (+0.30 % and +0.09 % with the nose-gear bound
    at the midpoints alone; +0.07 % at 2 m straights and 0.5 m in curves). So the check runs
    at 5 m, where a torque bound 5 % low or a power line 5 % steeper (+0.2 %) is caught."""
    plan = line_plans["T"]
    t_toppra, _ = toppra_time(plan.grid, plan.params)
    gap = plan.summary["travel_time_s"] / t_toppra - 1
    assert 0 < gap < 4e-3
    fine = plan_route(reference_route, plan.params.replace("planner", ds_straight=5.0))
    t_fine, v_fine = toppra_time(fine.grid, fine.params)
    gap_fine = fine.summary["travel_time_s"] / t_fine - 1
    assert 0 < gap_fine < min(2e-3, 0.5 * gap)  # shrinks with the grid step
    assert np.abs(fine.v - v_fine).max() < 0.02 * fine.v.max()


@pytest.mark.parametrize("name", ["C", "HC", "HT"])
def test_fuel_and_heat_setups_match_ipopt(line_plans, name):
    """The planner's objective, recomputed from its arrays, is no worse than IPOPT's optimum
    (1e-4 relative; observed: C +1.9e-6, HC +3.9e-7, HT +2.9e-7), and IPOPT's answer
    satisfies the same constraints."""
    eps, heat = SETUPS[name]
    plan = line_plans[name]
    g = plan.grid
    oracle = ipopt_plan(g.s, g.curvature, g.speed_limit, plan.params, eps,
                        heat)
    assert oracle["status"] == "Solve_Succeeded"
    mine = paper_objective(plan)
    assert mine["objective"] <= oracle["objective"] * (1 + 1e-4)
    # and IPOPT is not trivially worse: it found the same optimum
    assert mine["objective"] == pytest.approx(oracle["objective"], rel=1e-4)
    assert mine["time"] == pytest.approx(oracle["time"], rel=1e-3)
    # the speed profiles agree too (observed: max 0.031 m/s, rms 1.6e-3 m/s for C)
    dv = np.abs(plan.v - np.sqrt(oracle["b"]))
    assert dv.max() < 0.1 and np.sqrt(np.mean(dv**2)) < 5e-3
    if heat is not None:
        assert max(oracle["heat_left"], oracle["heat_right"]) <= heat * (1 + 1e-6)
        assert max(mine["heat_left"], mine["heat_right"]) <= heat * (1 + 1e-4)
    assert plan.summary["travel_time_s"] == pytest.approx(mine["time"], rel=1e-9)
    assert plan.summary["fuel_kg"] == pytest.approx(mine["fuel"], rel=1e-9)


def test_clarabel_duality_gap_certificate(reference_route, monkeypatch):
    """The planner's convex problem for C (in the cvxpy reference model, test/cvxpy_reference),
    handed to Clarabel again through cvxpy's data:
    its dual objective bounds the optimum from below, and the planner's primal value is
    within the requested 1e-6 relative gap of it (observed 7.6e-7); residuals below 1e-7."""
    problems = []
    solve = cp.Problem.solve

    def recording(self, *args, **kwargs):
        problems.append(self)
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(cp.Problem, "solve", recording)
    plan_with_reference(monkeypatch)
    plan_route(reference_route, LINE.replace("planner", epsilon=0.0))
    assert len(problems) == 1  # the paper model with the line: one convex solve
    problem = problems[0]
    data, chain, _ = problem.get_problem_data(cp.CLARABEL)
    raw = chain.solver.solve_via_data(data, False, False, options(Params().solver))
    assert str(raw.status) == "Solved"
    gap = (problem.value - raw.obj_val_dual) / abs(problem.value)
    print(f"Clarabel relative duality gap {gap:.2e}, residuals {raw.r_prim:.1e} / "
          f"{raw.r_dual:.1e}")
    assert -1e-7 <= gap <= 2e-6
    assert raw.r_prim < 1e-7 and raw.r_dual < 1e-7
