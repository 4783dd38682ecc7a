"""Disturbances of the mock aircraft: a hold ground control orders, a motor derating and a
constant resistive force. Plain numpy.

A hold at route s = S stops the aircraft at S on its wheel brakes: it brakes along the
stopping profile v = sqrt(2 a (S - s)) with a = HOLD_DECELERATION (a firm taxi stop; the
e-taxi motors alone give far less at speed, where their power bound (12) caps the torque),
from where that profile is slower than the plan; ordered too late, it brakes at
BRAKE_DECELERATION_MAX and stops past S. It stands on the brakes for the duration, then goes
on along the plan, which waits for it until it is back at the plan's speed there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ..errors import InputError

HOLD_DECELERATION = 1.0  # m/s^2: the stopping profile of a hold
BRAKE_DECELERATION_MAX = 2.5  # m/s^2: the wheel brakes' most (well inside mu g)
HOLD_STOP_SPEED = 0.05  # m/s: braking for a hold, below this speed the brakes hold it
RESUME_TOLERANCE = 0.2  # m/s: after a hold, back on the plan within this of its speed


def _finite(name: str, value: object, lo: float | None = None, unit: str = "") -> float:
    """value as a float, or an InputError naming it unless it is a finite number (not a
    bool) of at least lo."""
    if (not isinstance(value, (int, float)) or isinstance(value, bool)
            or not math.isfinite(value) or (lo is not None and value < lo)):
        bound = "" if lo is None else f" >= {lo:g}"
        raise InputError(f"{name} = {value!r} must be a finite number{bound} {unit}".rstrip())
    return float(value)


@dataclass(frozen=True)
class Disturbances:
    """What the world does to the aircraft; the defaults do nothing.

    hold_s: route s (m, driven along the route since its start) where ground control stops
    the aircraft, None for no hold; hold_duration: s at rest there. derate_time: s after the
    run starts from which the motor torque is clipped to derate_factor * motor.torque_max
    (the power bound is unchanged), None for never. resistive_force: N along -x body (a
    headwind or an upslope; negative: a tailwind or a downslope).
    """

    hold_s: float | None = None
    hold_duration: float = 0.0
    derate_time: float | None = None
    derate_factor: float = 1.0
    resistive_force: float = 0.0

    def __post_init__(self) -> None:
        if self.hold_s is not None:
            _finite("hold_s", self.hold_s, 0.0, "m")
        _finite("hold_duration", self.hold_duration, 0.0, "s")
        if self.derate_time is not None:
            _finite("derate_time", self.derate_time, 0.0, "s")
        k = _finite("derate_factor", self.derate_factor)
        if not 0.0 < k <= 1.0:
            raise InputError(f"derate_factor = {k:g} must be in (0, 1]")
        _finite("resistive_force", self.resistive_force, None, "N")

    def torque_limit(self, t: float, torque_max: float) -> float:
        """The motor torque bound (N m) at run time t (s)."""
        if self.derate_time is not None and t >= self.derate_time:
            return self.derate_factor * torque_max
        return torque_max


def stop_speed(distance: float) -> float:
    """The stopping profile: m/s allowed with `distance` m to go (0 at or past the stop)."""
    return math.sqrt(2.0 * HOLD_DECELERATION * distance) if distance > 0 else 0.0


HoldPhase = Literal["pending", "held", "resuming", "released"]


class Hold:
    """One hold's progress: pending (driving or braking towards S), held (at rest on the
    brakes), resuming (the plan waits for the aircraft to reach its speed), released."""

    def __init__(self, s_stop: float, duration: float):
        """s_stop: route s (m) to stop at; duration: s at rest there."""
        self.s_stop, self.duration = s_stop, duration
        self.phase: HoldPhase = "pending"
        self.braking = False  # the stopping profile commands the aircraft this step
        self.started: float | None = None  # run time it came to rest (s)
        self.released: float | None = None  # run time it went on (s)
        self.stopped_at: float | None = None  # route s where it came to rest (m)

    @property
    def held(self) -> bool:
        return self.phase == "held"
