"""Route in, verified plan out: the plan record (record), the pipeline (route), the
sequential convex loop (sequential), verification and post-processing (verify), setpoints
(setpoints), warm starts (warm) and replanning (replan).

The names a caller needs are importable from here."""

from .record import Plan
from .route import plan_on_grid, plan_route
from .setpoints import blended_steering, resample, setpoint_arrays

__all__ = ["Plan", "blended_steering", "plan_on_grid", "plan_route", "resample",
           "setpoint_arrays"]
