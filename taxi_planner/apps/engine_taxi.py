"""Fuel of taxiing on the main engines at idle thrust, the baseline that e-taxi saves against.

The idle fuel flow is the ICAO Aircraft Engine Emissions Databank's value at the idle point
of the LTO cycle (7 % of rated thrust, sea-level static, ISA) for an A320-class engine.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class EngineIdle:
    """An engine's idle (7 %) fuel flow, per engine, with its source."""

    engine: str = "CFM56-5B4/3"
    databank_uid: str = "8CM055"
    idle_fuel_flow: float = 0.102  # kg/s per engine at 7 % of rated thrust
    rated_thrust_kn: float = 120.1
    aircraft: str = "A320-200 (A320-214)"
    source: str = ("ICAO Aircraft Engine Emissions Databank (EASA), UID 8CM055, fuel flow "
                   "at the idle point (7 % F00); read from the databank's values as compiled "
                   "in the OpenAP engine table (engines.csv)")

    def fuel(self, travel_time_s: ArrayLike, engines: int) -> np.ndarray:
        """Fuel in kg of `engines` engines at idle for `travel_time_s` seconds."""
        return engines * self.idle_fuel_flow * np.asarray(travel_time_s, dtype=float)

    def assumptions(self) -> dict[str, str | float]:
        """The engine-taxi assumptions as they go into the summary JSON."""
        return {**asdict(self), "idle_fuel_flow_unit": "kg/s per engine",
                "taxi_time": "the planned e-taxi travel time of the same route and setting "
                             "(the movements carry no recorded taxi times)",
                "engines": "two engines, and one engine (single-engine taxi)",
                "excluded": "APU during engine taxi (assumed off), engine warm-up before "
                            "take-off and cool-down after landing, breakaway thrust, "
                            "queueing and stops (both sides would idle there)"}


A320_ENGINE = EngineIdle()
