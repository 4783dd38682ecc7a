"""Plan tracking for the mock aircraft: a time-indexed reference, path projection and control.

Feed-forward: the planned torques and steering angle. Feedback: along-track position and
speed on the summed torque; course and cross-track error on the steering (a Stanley-type
law). All plain numpy; the mock aircraft node wraps `MockAircraft`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Params
from ..route.geometry import ProfilePath, SmoothPath
from .vehicle import Command, State, rk4_step

ARRIVAL_DISTANCE = 0.5  # m before the path's end counts as arrived (a plan may end moving)
STOP_SPEED = 0.2  # m/s: stopped after the plan's end also counts as arrived


@dataclass(frozen=True)
class Reference:
    """Setpoints against time (s): along-track s, speed, torques, steering angle."""

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    torque_l: np.ndarray
    torque_r: np.ndarray
    steering: np.ndarray

    @classmethod
    def from_resampled(cls, out: dict) -> Reference:
        return cls(out["t"], out["s"], out["v"], out["torque_left"], out["torque_right"],
                   out["steering_angle"])

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        """(s, v, T_l, T_r, delta) at time t; held at the final values after the end."""
        if t >= self.t[-1]:
            return float(self.s[-1]), 0.0, 0.0, 0.0, float(self.steering[-1])
        return tuple(float(np.interp(t, self.t, a)) for a in
                     (self.s, self.v, self.torque_l, self.torque_r, self.steering))


@dataclass(frozen=True)
class Gains:
    k_s: float = 0.04  # 1/s^2, along-track position
    k_v: float = 0.4  # 1/s, speed (critically damped with k_s)
    k_course: float = 1.5  # rad/rad, course error
    k_y: float = 0.5  # 1/s, cross-track (Stanley: atan(k_y e / v))
    v_soft: float = 1.0  # m/s, floor of v in the Stanley term


class PathProjector:
    """Nearest point on the smooth path, searched near the last match (routes do not jump)."""

    def __init__(self, path: SmoothPath):
        table = path.table()
        self.s, self.x, self.y, self.heading = (table[k] for k in ("s", "x", "y", "heading"))
        self.length = path.length
        self._i = 0

    def project(self, x: float, y: float) -> tuple[float, float, float]:
        """(s, cross-track error (m, + left of the path), path heading) at the match."""
        lo = max(self._i - 400, 0)
        hi = min(self._i + 400, self.s.size)
        d2 = (self.x[lo:hi] - x) ** 2 + (self.y[lo:hi] - y) ** 2
        i = lo + int(np.argmin(d2))
        self._i = i
        h = self.heading[i]
        dx, dy = x - self.x[i], y - self.y[i]
        along = dx * math.cos(h) + dy * math.sin(h)
        cross = -dx * math.sin(h) + dy * math.cos(h)
        return float(np.clip(self.s[i] + along, 0.0, self.length)), cross, h


def path_from_poses(x, y, heading, step: float = 0.5) -> ProfilePath:
    """The path through published poses (m, rad), as the planner's grid gives it.

    Cubic Hermite curves between consecutive poses (positions and unit tangents scaled by the
    chord), sampled about every `step` m; arc length by chords of the samples, curvature from
    the heading. Within 1e-3 m of a circular arc for chord/radius up to 0.5.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    h = np.unwrap(np.asarray(heading, dtype=float))
    chord = np.hypot(np.diff(x), np.diff(y))
    n = np.maximum(np.ceil(chord / step).astype(int), 1)
    seg = np.repeat(np.arange(chord.size), n)
    u = (np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    u = np.append(u, 1.0)
    seg = np.append(seg, chord.size - 1)
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, \
        u**3 - u**2
    length = chord[seg]
    px = (h00 * x[seg] + h10 * length * np.cos(h[seg]) + h01 * x[seg + 1]
          + h11 * length * np.cos(h[seg + 1]))
    py = (h00 * y[seg] + h10 * length * np.sin(h[seg]) + h01 * y[seg + 1]
          + h11 * length * np.sin(h[seg + 1]))
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))])
    d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
    dx = (d00 * x[seg] + d10 * length * np.cos(h[seg]) + d01 * x[seg + 1]
          + d11 * length * np.cos(h[seg + 1]))
    dy = (d00 * y[seg] + d10 * length * np.sin(h[seg]) + d01 * y[seg + 1]
          + d11 * length * np.sin(h[seg + 1]))
    psi = np.unwrap(np.arctan2(dy, dx))
    return ProfilePath(s, px, py, psi, np.gradient(psi, s), "speed_profile")


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class MockAircraft:
    """The simulated aircraft following a plan: state, controller and tracking statistics."""

    def __init__(self, params: Params, path: SmoothPath, reference: Reference,
                 rate_hz: float = 100.0, gains: Gains = Gains()):
        self.params, self.reference, self.gains = params, reference, gains
        self.dt = 1.0 / rate_hz
        self.projector = PathProjector(path)
        geo = path.sample(np.array([0.0]))
        amb = params.motor.start_temperature  # the motors start at the plan's temperature
        self.state = State(x=float(geo["x"][0]), y=float(geo["y"][0]),
                           psi=float(geo["heading"][0]), vx=float(reference.v[0]),
                           theta_l=amb, theta_r=amb)
        self.time = 0.0
        self.s, self.cross_track, self.along_error = 0.0, 0.0, 0.0
        self.max_cross_track = 0.0
        self.max_temperature = [amb, amb]
        self.arrival_time: float | None = None
        self.end = (float(path.sample(np.array([path.length]))["x"][0]),
                    float(path.sample(np.array([path.length]))["y"][0]))

    @property
    def arrived(self) -> bool:
        return self.arrival_time is not None

    def command(self) -> Command:
        g, ac, st = self.gains, self.params.aircraft, self.state
        s_ref, v_ref, t_l, t_r, delta_ff = self.reference.at(self.time)
        s, cross, heading = self.projector.project(st.x, st.y)
        self.s, self.cross_track, self.along_error = s, cross, s_ref - s
        speed = math.hypot(st.vx, st.vy)
        extra = ac.wheel_radius * ac.mass * (g.k_s * (s_ref - s) + g.k_v * (v_ref - speed))
        course = st.psi + math.atan2(st.vy, max(st.vx, 1e-3))
        steer = (delta_ff - g.k_course * _wrap(course - heading)
                 - math.atan(g.k_y * cross / max(speed, g.v_soft)))
        # no yaw-rate feedback on differential torque: in tight corners the planned yaw rate
        # is (kappa - beta') v, and pulling it toward kappa v fought the planned sideslip
        return Command(t_l + 0.5 * extra, t_r + 0.5 * extra, steer)

    def step(self) -> None:
        """One control and integration step of 1/rate_hz seconds."""
        cmd = self.command()
        self.state = rk4_step(self.state, cmd, self.dt, self.params)
        self.time += self.dt
        self.max_temperature = [max(self.max_temperature[0], self.state.theta_l),
                                max(self.max_temperature[1], self.state.theta_r)]
        if not self.arrived:
            self.max_cross_track = max(self.max_cross_track, abs(self.cross_track))
            stopped = self.time >= self.reference.duration and abs(self.state.vx) < STOP_SPEED
            if self.s >= self.projector.length - ARRIVAL_DISTANCE or stopped:
                self.arrival_time = self.time

    def advance(self, duration: float) -> None:
        """Simulate `duration` seconds of simulated time (stops early on arrival)."""
        for _ in range(max(int(round(duration / self.dt)), 1)):
            if self.arrived:
                return
            self.step()

    def summary(self) -> dict:
        st = self.state
        return {
            "travel_time_s": self.arrival_time if self.arrived else None,
            "fuel_kg": st.fuel,
            "final_position_error_m": math.hypot(st.x - self.end[0], st.y - self.end[1]),
            "max_cross_track_error_m": self.max_cross_track,
            "max_motor_temperature_c": {"left": self.max_temperature[0],
                                        "right": self.max_temperature[1]},
        }


def run_closed_loop(mock: MockAircraft, margin: float = 60.0) -> dict:
    """Drive the whole plan (until arrival, or the plan's end plus `margin` seconds)."""
    limit = mock.reference.duration + margin
    while not mock.arrived and mock.time < limit:
        mock.step()
    return mock.summary()
