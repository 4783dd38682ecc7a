"""The batch's worker: plans one route at one setting and returns a small result dict.

A plain class, so that it runs the same in-process and as a Ray actor (batch.py wraps it with
ray.remote). Constructed once per worker process, it keeps the planner's imports and the
parameters warm between routes. It never raises for a route: a failure is a result with the
one-line reason.
"""

from __future__ import annotations

import time
import warnings

from ..errors import USER_ERRORS
from ..params import Params
from ..plan import plan_route
from ..route.load import RouteInput
from .movements import PlanResult


def failure(kind: str, message: str, latency: float = float("nan"),
            cpu: float = float("nan")) -> PlanResult:
    """A failed result: kind is input, infeasible, verification or internal; the latency
    and CPU time in s."""
    return {"status": "failed", "error_kind": kind, "error": message, "plan_latency_s": latency,
            "plan_cpu_s": cpu}


class PlannerWorker:
    """Plans routes with fixed parameters; the setting (epsilon) varies per call."""

    def __init__(self, params: Params):
        self.params = params
        warnings.filterwarnings("ignore")  # solver chatter; failures come back as results

    def ping(self) -> float:
        """A no-op round trip (for measuring the engine's overhead per call)."""
        return time.perf_counter()

    def plan(self, route: RouteInput, epsilon: float) -> PlanResult:
        """Plan `route` at objective weight `epsilon`; a summary dict, SI units."""
        started, cpu = time.perf_counter(), time.process_time()
        try:
            plan = plan_route(route, self.params.replace("planner", epsilon=epsilon))
        except Exception as exc:  # noqa: BLE001 - one route's failure never stops a batch
            latency, cpu = time.perf_counter() - started, time.process_time() - cpu
            if isinstance(exc, USER_ERRORS):
                return failure(exc.kind, str(exc), latency, cpu)
            return failure("internal", f"internal error: {type(exc).__name__}: {exc}", latency,
                           cpu)
        s = plan.summary
        return {"status": "planned", "error_kind": "", "error": "",
                "planned_length_m": float(plan.grid.s[-1]),
                "travel_time_s": s["travel_time_s"], "fuel_kg": s["fuel_kg"],
                "fuel_idle_kg": s["fuel_idle_kg"], "fuel_drive_kg": s["fuel_drive_kg"],
                "max_motor_temperature_c": max(s["max_motor_temperature_c"].values()),
                "max_motor_power_w": s["max_motor_power_w"], "n_points": s["n_points"],
                "iterations": s["iterations"],
                "plan_latency_s": time.perf_counter() - started,
                "plan_cpu_s": time.process_time() - cpu}
