"""The solver section of the parameters (params.Solver): its values reach Clarabel, from the
YAML as from Params.replace, and a solve stopped at its iteration or time limit is reported
as a solver stop (a VerificationError that names the status), never a crash or a plan."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from taxi_planner.errors import InputError, VerificationError
from taxi_planner.params import Params, load_params, params_from_dict
from taxi_planner.plan import plan_route
from taxi_planner.plan import sequential as plan_sequential
from taxi_planner.route.load import RouteInput
from taxi_planner.solve import clarabel_backend

# a straight 300 m line, planned by the default model through Clarabel
LINE = RouteInput(np.linspace(0.0, 300.0, 4), np.zeros(4), "line")


def test_the_solver_section_sets_clarabels_settings():
    """Each field of the section is the Clarabel setting it names; the defaults are the
    planner's 1e-6 gap and Clarabel's own reduced tolerances and 200 iterations, no time
    limit; iterative refinement stays off."""
    solver = Params().solver
    s = clarabel_backend.settings(solver)
    assert (s.tol_gap_abs, s.tol_gap_rel, s.tol_feas) == (1e-6, 1e-6, 1e-7)
    default = clarabel_backend.clarabel.DefaultSettings()
    for key in ("reduced_tol_gap_abs", "reduced_tol_gap_rel", "reduced_tol_feas", "max_iter",
                "time_limit"):
        assert getattr(s, key) == getattr(default, key), key
    assert s.iterative_refinement_enable is False and s.verbose is False
    tight = Params().replace("solver", gap_tolerance_rel=1e-8, max_iterations=50.0,
                             time_limit_s=2.5).solver
    s = clarabel_backend.settings(tight)
    assert (s.tol_gap_rel, s.max_iter, s.time_limit) == (1e-8, 50, 2.5)


def test_the_section_is_read_from_the_yaml(tmp_path):
    given = tmp_path / "given.yaml"
    given.write_text("taxi_planner:\n  ros__parameters:\n    solver:\n      max_iterations: 80\n"
                     "      time_limit_s: 0.5\n      gap_tolerance_abs: 1.0e-07\n")
    solver = load_params(given).solver
    assert (solver.max_iterations, solver.time_limit_s, solver.gap_tolerance_abs) == (
        80.0, 0.5, 1e-7)


@pytest.mark.parametrize("key, value, needle", [
    ("max_iterations", 20.5, "not a whole number"),
    ("max_iterations", 0.0, "outside"),
    ("time_limit_s", 0.0, "outside"),
    ("gap_tolerance_rel", -1e-6, "outside"),
    ("feasibility_tolerance", "tight", "not a number"),
])
def test_impossible_solver_values_name_the_key(key, value, needle):
    with pytest.raises(InputError, match=rf"solver\.{key} .*{needle}"):
        params_from_dict({"solver": {key: value}})


@pytest.mark.parametrize("change, status", [({"time_limit_s": 1e-9}, "time_limit"),
                                            ({"max_iterations": 1.0}, "iteration_limit")])
def test_a_solve_stopped_at_a_limit_is_a_solver_stop(change, status, monkeypatch):
    """A time limit far below one iteration (or a single iteration allowed): Clarabel stops
    (MaxTime, MaxIterations), the loop ends on that status, and the plan raises the
    VerificationError that names it; no plan is published."""
    seen = []
    real = plan_sequential.solve

    def watched(request):
        seen.append(real(request))
        return seen[-1]

    monkeypatch.setattr(plan_sequential, "solve", watched)
    params = Params().replace("solver", **change)
    with pytest.raises(VerificationError, match=f"solver stopped with status {status}; no "
                                                "plan published"):
        plan_route(LINE, params)
    assert [sol.status for sol in seen] == [status]
    assert seen[0].backend == "clarabel" and np.isnan(seen[0].objective)


def test_a_kept_solver_is_reused_only_with_its_own_settings(monkeypatch):
    """The sequential loop's kept Clarabel solver (one grid, one pattern) is updated only for
    a solve at the settings it was made with; other settings get a solver of their own."""
    calls = []
    real = plan_sequential.solve

    def recording(request):
        calls.append(request)
        return real(request)

    monkeypatch.setattr(plan_sequential, "solve", recording)
    plan_route(LINE, Params().replace("planner", solver="clarabel"))
    monkeypatch.undo()
    made = []
    factory = clarabel_backend.clarabel.DefaultSolver

    def counting(*a):
        made.append(a[-1])
        return factory(*a)

    monkeypatch.setattr(clarabel_backend.clarabel, "DefaultSolver", counting)
    monkeypatch.setattr(clarabel_backend, "_REUSE", clarabel_backend._Reuse())
    call = calls[-1]
    first = clarabel_backend.solve(call)
    again = clarabel_backend.solve(call)
    assert len(made) == 1 and again.status == first.status == "optimal"
    stopped = clarabel_backend.solve(dataclasses.replace(
        call, params=call.params.replace("solver", max_iterations=1.0)))
    assert len(made) == 2 and stopped.status == "iteration_limit"
    assert made[1].max_iter == 1
