"""The plan record: a verified plan's arrays, its summary and its JSON (the CLI contract)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import vehicle as model
from ..params import Params
from ..route.geometry import Grid
from ..route.schedule import StartState
from .warm import ReversalRowsS


@dataclass
class Plan:
    """A verified plan; SI units. Every array has one entry per grid point.

    The discretisation is staggered: t, v, the sideslip and the motor temperatures are node
    values; the acceleration and the efforts (torques, nose-gear force, steering angle, main
    gear forces, powers, fuel flow) are held over each interval, entry i from node i to node
    i+1 (the last entry repeats the last interval's). A held torque is what a controller gets
    as a setpoint (resample). steering_rate and the jerk are the steps between neighbouring
    intervals over the time between their midpoints, at the interior nodes (0 at the ends).
    With hold-short stops (grid.dwell) t is the arrival time at each node: the aircraft
    stands at node k from t[k] for grid.dwell[k] (v = 0 there), then drives the interval.
    """

    grid: Grid
    params: Params
    epsilon: float
    heat_limit: float | None
    cornering_model: str
    t: np.ndarray  # s, arrival time
    v: np.ndarray  # m/s
    a: np.ndarray  # m/s^2, held per interval
    torque_left: np.ndarray  # N m
    torque_right: np.ndarray  # N m
    nose_gear_force: np.ndarray  # N, F_yf
    main_gear_force_left: np.ndarray  # N
    main_gear_force_right: np.ndarray  # N
    steering_angle: np.ndarray  # rad
    steering_rate: np.ndarray  # rad/s
    power_left: np.ndarray  # W
    power_right: np.ndarray  # W
    fuel_flow: np.ndarray  # kg/s
    temperature_left: np.ndarray  # degC
    temperature_right: np.ndarray  # degC
    sideslip: np.ndarray  # rad, beta per grid node
    slip: model.Sideslip  # beta, beta', beta'' per interval that the efforts were solved for
    summary: dict = field(default_factory=dict)
    start: StartState | None = None  # where the plan starts, if not from s = 0 at start_speed
    # the sequential loop's rows against reversals, (node s in m, direction) per signal
    # (F_yf, T_r - T_l), for a warm start from this plan (plan.warm.seed_from_plan)
    reversal_rows: ReversalRowsS = field(default_factory=lambda: (set(), set()))

    def held(self, key: str) -> np.ndarray:
        """An interval quantity (a, torque_left, ...) with one entry per interval."""
        return getattr(self, key)[:-1]

    def solution_dict(self) -> dict[str, list[float]]:
        keys = ["t", "v", "a", "torque_left", "torque_right", "nose_gear_force",
                "steering_angle", "main_gear_force_left", "main_gear_force_right"]
        if self.cornering_model != "paper":
            keys.append("sideslip")
        return {k: getattr(self, k).tolist() for k in keys}

    def departures(self) -> np.ndarray:
        """s: the time the aircraft leaves each node, t plus the dwell there."""
        return self.t if self.grid.dwell is None else self.t + self.grid.dwell

    def to_dict(self) -> dict:
        """The plan JSON of the CLI contract."""
        g = self.grid
        objective: dict[str, object] = {"epsilon": self.epsilon, "heat_limit": self.heat_limit}
        if g.deadline is not None:
            objective["deadlines"] = [{"s_m": float(g.s[k]), "arrive_by_s": float(g.deadline[k])}
                                      for k in g.deadline_nodes]
        return {"status": "optimal", "cornering_model": self.cornering_model,
                "objective": objective,
                "summary": self.summary, "parameters": self.params.to_dict(),
                "grid": self.grid.to_dict(), "solution": self.solution_dict()}

