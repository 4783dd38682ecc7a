"""Disturbances of the mock aircraft: a hold ground control orders, a motor derating and a
constant resistive force (issue 10). Plain numpy.

A hold at route s = S brakes the aircraft to rest at S along the stopping profile of
`StopProfile` (the speed from which it still stops in the distance left, at
HOLD_DECELERATION or the share BRAKE_SHARE of what the motors give there, whichever is less),
holds it on the wheel brakes for the duration, then lets it go on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..params import Params
from .vehicle import V_CREEP

HOLD_DECELERATION = 0.5  # m/s^2: the braking a hold asks for where the motors give it
BRAKE_SHARE = 0.8  # of the motors' braking torque the profile uses; the rest is for feedback
DECELERATION_FLOOR = 0.05  # m/s^2: the profile's least deceleration (a strong tailwind)
HOLD_STOP_SPEED = 0.05  # m/s: braking for a hold, below this speed the brakes take over
PROFILE_TOP_SPEED = 40.0  # m/s: the stopping profile's table ends here
PROFILE_POINTS = 401


def _finite(name: str, value, lo: float | None = None, unit: str = "") -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (lo is not None and value < lo):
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

    def __post_init__(self):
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


def braking_deceleration(v: np.ndarray, params: Params, torque_limit: float,
                         resistive_force: float) -> np.ndarray:
    """The deceleration (m/s^2) a hold brakes with at speed v (m/s): BRAKE_SHARE of both
    motors' braking torque (eqs. 11-12 with the torque limit), rolling resistance and the
    resistive force, capped at HOLD_DECELERATION, at least DECELERATION_FLOOR."""
    ac, mo = params.aircraft, params.motor
    omega = np.maximum(np.asarray(v, dtype=float), 1e-9) / ac.wheel_radius
    torque = np.minimum(torque_limit, mo.power_max / omega)
    force = (2.0 * BRAKE_SHARE * torque / ac.wheel_radius
             + ac.rolling_resistance * np.tanh(np.asarray(v) / V_CREEP) + resistive_force)
    return np.clip(force / ac.mass, DECELERATION_FLOOR, HOLD_DECELERATION)


class StopProfile:
    """The largest speed from which the aircraft still stops in a given distance."""

    def __init__(self, params: Params, torque_limit: float, resistive_force: float):
        self.v = np.linspace(0.0, PROFILE_TOP_SPEED, PROFILE_POINTS)
        self.decel = braking_deceleration(self.v, params, torque_limit, resistive_force)
        integrand = self.v / self.decel  # ds = v dv / a
        self.d = np.concatenate([[0.0], np.cumsum(0.5 * (integrand[1:] + integrand[:-1])
                                                  * np.diff(self.v))])

    def speed(self, distance: float) -> float:
        """m/s allowed with `distance` m to go (0 at or past the stop)."""
        return 0.0 if distance <= 0 else float(np.interp(distance, self.d, self.v))

    def deceleration(self, v: float) -> float:
        return float(np.interp(v, self.v, self.decel))


class Hold:
    """One hold's progress: pending (driving or braking towards S), held (at rest), released."""

    def __init__(self, s_stop: float, duration: float):
        self.s_stop, self.duration = s_stop, duration
        self.phase = "pending"
        self.braking = False  # the stopping profile commands the aircraft this step
        self.started: float | None = None  # run time it came to rest (s)
        self.released: float | None = None  # run time it went on (s)
        self.stopped_at: float | None = None  # route s where it came to rest (m)

    @property
    def held(self) -> bool:
        return self.phase == "held"
