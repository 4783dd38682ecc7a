"""Table II of the paper: setups T, C, HT and HC on the reference route.

The route, the missing parameters and the heat budget were calibrated so that T gives
621.3 s and 17.9 kg and HT gives 654.3 s (README, "Calibration"); C and HC are predictions.
Table II pins the paper's cornering model and its power line (28).
"""

from __future__ import annotations

from ..errors import InfeasibleError
from ..params import Params
from ..plan import plan_route
from ..route.load import load_route

HEAT_LIMIT_HT = 1.2706e10  # N^2 m^2 s per motor: calibrated so that HT takes 654.3 s

# name, epsilon, heat limit, the paper's (time s, fuel kg)
SETUPS = (
    ("T", 1.0, None, (621.3, 17.9)),
    ("C", 0.0, None, (626.1, 17.8)),
    ("HT", 1.0, HEAT_LIMIT_HT, (654.3, 18.3)),
    ("HC", 0.0, HEAT_LIMIT_HT, (655.9, 18.2)),
)


def paper_setup(params: Params) -> Params:
    """The paper's problem (33): zero sideslip, and none of the flyability limits it does not
    have (temperature (13), steering angle and rate, jerk)."""
    return params.replace("planner", cornering_model="paper", thermal_limit="none",
                          jerk_max=None).replace("aircraft", steering_angle_max=None,
                                                 steering_rate_max=None)


def table2(params: Params | None = None) -> list[dict]:
    """One row per setup with the planned time and fuel beside the paper's."""
    params = paper_setup(params or Params()).replace("planner", power_model="line")
    route = load_route("reference")
    rows = []
    for name, eps, heat, (paper_t, paper_f) in SETUPS:
        row = {"name": name, "epsilon": eps, "heat_limit": heat,
               "paper_travel_time_s": paper_t, "paper_fuel_kg": paper_f}
        try:
            plan = plan_route(route, params.replace("planner", epsilon=eps, heat_limit=heat))
        except InfeasibleError as exc:
            rows.append({**row, "status": str(exc), "travel_time_s": None, "fuel_kg": None})
            continue
        rows.append({**row, "status": "optimal",
                     "travel_time_s": plan.summary["travel_time_s"],
                     "fuel_kg": plan.summary["fuel_kg"]})
    return rows
