"""Plan tracking for the mock aircraft: a time-indexed reference, path projection and control.

Feed-forward: the planned torques and steering angle. Feedback: along-track position and
speed on the summed torque; course and cross-track error on the steering (a Stanley-type
law). All plain numpy; the mock aircraft node wraps `MockAircraft`.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from ..params import Params
from ..route.geometry import ProfilePath, RoutePath
from .disturbances import (
    BRAKE_DECELERATION_MAX,
    HOLD_DECELERATION,
    HOLD_STOP_SPEED,
    RESUME_TOLERANCE,
    Disturbances,
    Hold,
    stop_speed,
)
from .vehicle import V_CREEP, Command, State, rk4_step

ARRIVAL_DISTANCE = 0.5  # m before the path's end counts as arrived (a plan may end moving)
PARK_SPEED = 0.05  # m/s: slower, while the plan stands, the aircraft holds on its brakes
STOP_SPEED = 0.2  # m/s: stopped after the plan's end also counts as arrived
BRAKE_GAIN = 1.0  # 1/s: speed feedback on the stopping profile of a hold
NEAR = 40  # table samples (about 10 m) either side of the last match searched first
SEARCH = 400  # and, where the nearest of those is at that window's edge, this many


@dataclass(frozen=True)
class Reference:
    """Setpoints against time (s): along-track s, speed, torques, steering angle."""

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    torque_l: np.ndarray
    torque_r: np.ndarray
    steering: np.ndarray
    # the same arrays as Python lists, for at(): the times, and per time (s, v, T_l, T_r,
    # delta); set by __post_init__
    _times: list[float] = field(init=False, repr=False, compare=False)
    _rows: list[list[float]] = field(init=False, repr=False, compare=False)

    @classmethod
    def from_resampled(cls, out: Mapping[str, np.ndarray]) -> Reference:
        """From setpoint arrays (plan.setpoints.resample): t, s, v, torque_left, torque_right,
        steering_angle."""
        return cls(out["t"], out["s"], out["v"], out["torque_left"], out["torque_right"],
                   out["steering_angle"])

    @property
    def duration(self) -> float:
        """The last setpoint's time in s."""
        return float(self.t[-1])

    def from_zero(self) -> Reference:
        """The same reference with s counted from its start (a replan's s may start at s0)."""
        return self if self.s[0] == 0 else replace(self, s=self.s - self.s[0])

    def time_at(self, s: float) -> float:
        """The first time (s) the reference reaches along-track s (m); 0 before its start,
        its duration past its end."""
        i = int(np.clip(np.searchsorted(self.s, s, side="left"), 1, self.s.size - 1))
        ds = self.s[i] - self.s[i - 1]
        share = 0.0 if ds <= 0 else float(np.clip((s - self.s[i - 1]) / ds, 0.0, 1.0))
        return float(self.t[i - 1] + share * (self.t[i] - self.t[i - 1]))

    def __post_init__(self) -> None:
        # the same arrays as Python lists, for at(): one bisection and five scalar
        # interpolations per control step instead of five np.interp calls
        object.__setattr__(self, "_times", self.t.tolist())
        object.__setattr__(self, "_rows", np.column_stack(
            [self.s, self.v, self.torque_l, self.torque_r, self.steering]).tolist())

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        """(s, v, T_l, T_r, delta) at time t, linear between the samples (as np.interp);
        the first sample's before the start, held at the final values after the end."""
        times, rows = self._times, self._rows
        if t >= times[-1]:
            return rows[-1][0], 0.0, 0.0, 0.0, rows[-1][4]
        i = bisect_right(times, t)
        if i == 0:
            s, v, torque_l, torque_r, steering = rows[0]
            return s, v, torque_l, torque_r, steering
        t0, a, b = times[i - 1], rows[i - 1], rows[i]
        w = (t - t0) / (times[i] - t0)
        (s0, v0, l0, r0, d0), (s1, v1, l1, r1, d1) = a, b
        return s0 + w * (s1 - s0), v0 + w * (v1 - v0), l0 + w * (l1 - l0), r0 + w * (r1 - r0), \
            d0 + w * (d1 - d0)


@dataclass(frozen=True)
class Gains:
    k_s: float = 0.04  # 1/s^2, along-track position
    k_v: float = 0.4  # 1/s, speed (critically damped with k_s)
    k_course: float = 1.5  # rad/rad, course error
    k_y: float = 0.5  # 1/s, cross-track (Stanley: atan(k_y e / v))
    v_soft: float = 1.0  # m/s, floor of v in the Stanley term


class PathProjector:
    """Nearest point on the smooth path, searched near the last match (routes do not jump)."""

    def __init__(self, path: RoutePath, near: tuple[float, float] | None = None):
        """`near`: a point (m) to start the search from (the whole path is searched once)."""
        table = path.table()
        self.s, self.x, self.y, self.heading = (table[k] for k in ("s", "x", "y", "heading"))
        self.length = path.length
        self._i = 0 if near is None else int(np.argmin((self.x - near[0]) ** 2
                                                      + (self.y - near[1]) ** 2))

    def _nearest(self, x: float, y: float, half: int) -> tuple[int, bool]:
        """The nearest table sample within `half` samples of the last match, and whether it
        is at that window's edge inside the path (a nearer one may lie beyond)."""
        lo, hi = max(self._i - half, 0), min(self._i + half, self.s.size)
        i = lo + int(np.argmin((self.x[lo:hi] - x) ** 2 + (self.y[lo:hi] - y) ** 2))
        return i, i in (lo, hi - 1) and 0 < i < self.s.size - 1

    def project(self, x: float, y: float) -> tuple[float, float, float]:
        """(s, cross-track error (m, + left of the path), path heading) at the match."""
        i, at_edge = self._nearest(x, y, NEAR)
        if at_edge:
            i, _ = self._nearest(x, y, SEARCH)
        self._i = i
        h = self.heading[i]
        dx, dy = x - self.x[i], y - self.y[i]
        along = dx * math.cos(h) + dy * math.sin(h)
        cross = -dx * math.sin(h) + dy * math.cos(h)
        return min(max(float(self.s[i]) + along, 0.0), self.length), cross, float(h)


def path_from_poses(x: ArrayLike, y: ArrayLike, heading: ArrayLike,
                    step: float = 0.5) -> ProfilePath:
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


def _end(path: RoutePath) -> tuple[float, float]:
    geo = path.sample(np.array([path.length]))
    return float(geo["x"][0]), float(geo["y"][0])


class MockAircraft:
    """The simulated aircraft following a plan: state, controller, disturbances and tracking
    statistics. `time` is the run time (s); the reference is indexed at time - ref_start."""

    def __init__(self, params: Params, path: RoutePath, reference: Reference,
                 rate_hz: float = 100.0, gains: Gains = Gains(),
                 disturbances: Disturbances | None = None):
        self.params, self.reference, self.gains = params, reference.from_zero(), gains
        self.dt = 1.0 / rate_hz
        self.projector = PathProjector(path)
        geo = path.sample(np.array([0.0]))
        amb = params.motor.start_temperature  # the motors start at the plan's temperature
        self.state = State(x=float(geo["x"][0]), y=float(geo["y"][0]),
                           psi=float(geo["heading"][0]), vx=float(self.reference.v[0]),
                           theta_l=amb, theta_r=amb)
        self.time, self.ref_start, self.route_base = 0.0, 0.0, 0.0
        self.s, self.cross_track, self.along_error = 0.0, 0.0, 0.0
        self.max_cross_track = 0.0
        self.max_temperature = [amb, amb]
        self.arrival_time: float | None = None
        self.end = _end(path)
        self.plans = 1
        self.disturbances = disturbances or Disturbances()
        self.hold = self._new_hold(self.disturbances)
        self._limits: tuple[float, Params] | None = None

    @staticmethod
    def _new_hold(d: Disturbances) -> Hold | None:
        return None if d.hold_s is None else Hold(d.hold_s, d.hold_duration)

    def set_disturbances(self, d: Disturbances) -> None:
        """New disturbances from now on; a changed hold is ordered afresh."""
        if (d.hold_s, d.hold_duration) != (self.disturbances.hold_s,
                                          self.disturbances.hold_duration):
            if self.hold is not None and self.hold.held:
                self._release(self.hold)
            self.hold = self._new_hold(d)
        self.disturbances, self._limits = d, None

    def follow(self, path: RoutePath, reference: Reference, t_offset: float) -> None:
        """Go on along a new plan of the same route from the current state: the new path (the
        projector starts near the aircraft) and reference, indexed at `t_offset` s now
        (clipped to the reference's span). Route s, the hold and the statistics carry on."""
        route_s = self.route_s
        self.reference = reference.from_zero()
        self.projector = PathProjector(path, near=(self.state.x, self.state.y))
        self.s, self.cross_track, _ = self.projector.project(self.state.x, self.state.y)
        self.route_base = route_s - self.s
        self.ref_start = self.time - min(max(t_offset, 0.0), self.reference.duration)
        self.end = _end(path)
        self.plans += 1
        if self.hold is not None and self.hold.phase == "resuming":
            self.hold.phase = "released"  # the new plan starts from the aircraft's state

    @property
    def arrived(self) -> bool:
        return self.arrival_time is not None

    @property
    def route_s(self) -> float:
        """Along the route since its start (m), across plan switches."""
        return self.route_base + self.s

    @property
    def ref_time(self) -> float:
        return self.time - self.ref_start

    @property
    def torque_limit(self) -> float:
        """The motor torque bound now (N m): motor.torque_max, derated from derate_time."""
        return self.disturbances.torque_limit(self.time, self.params.motor.torque_max)

    def _vehicle(self) -> Params:
        """The vehicle's parameters with the torque bound now."""
        limit = self.torque_limit
        if self._limits is None or self._limits[0] != limit:
            self._limits = (limit, self.params if limit == self.params.motor.torque_max
                            else self.params.replace("motor", torque_max=limit))
        return self._limits[1]

    def _steer(self, delta_ff: float, heading: float, cross: float, speed: float) -> float:
        g, st = self.gains, self.state
        course = st.psi + math.atan2(st.vy, max(st.vx, 1e-3))
        return (delta_ff - g.k_course * _wrap(course - heading)
                - math.atan(g.k_y * cross / max(speed, g.v_soft)))

    def command(self) -> Command:
        """The control command now: the plan's feed-forward with the tracking feedback, on
        the brakes while held or while the plan stands, the stopping profile of a pending
        hold."""
        g, ac, st = self.gains, self.params.aircraft, self.state
        hold = self.hold
        if hold is not None and hold.held:
            return Command(0.0, 0.0, self.reference.at(self.reference.time_at(self.s))[4], True)
        s, cross, heading = self.projector.project(st.x, st.y)
        if hold is not None and hold.phase == "resuming":  # the plan waits for the aircraft
            self.ref_start = self.time - self.reference.time_at(s)
        s_ref, v_ref, t_l, t_r, delta_ff = self.reference.at(self.ref_time)
        self.s, self.cross_track, self.along_error = s, cross, s_ref - s
        speed = math.hypot(st.vx, st.vy)
        if v_ref <= 0.0 and speed < PARK_SPEED and (hold is None or hold.phase != "resuming"):
            # the plan stands (a hold-short stop's dwell): on the brakes, as a pilot does; at
            # rest the course, and so the steering feedback, is undefined
            return Command(0.0, 0.0, delta_ff, parked=True)
        if hold is not None and hold.phase == "resuming" and speed >= v_ref - RESUME_TOLERANCE:
            hold.phase = "released"
        extra = ac.wheel_radius * ac.mass * (g.k_s * (s_ref - s) + g.k_v * (v_ref - speed))
        # no yaw-rate feedback on differential torque: in tight corners the planned yaw rate
        # is (kappa - beta') v, and pulling it toward kappa v fought the planned sideslip
        cmd = Command(t_l + 0.5 * extra, t_r + 0.5 * extra,
                      self._steer(delta_ff, heading, cross, speed))
        if hold is not None and hold.phase == "pending":
            cmd = self._brake_for(hold, cmd, speed, heading, cross)
        return cmd

    def _brake_for(self, hold: Hold, cmd: Command, speed: float, heading: float,
                   cross: float) -> Command:
        """The stopping profile's command where it asks for less than the plan's: the
        motors where it needs a push, else the wheel brakes (motors off)."""
        ac = self.params.aircraft
        v_cap = stop_speed(hold.s_stop - self.route_s)
        accel = (-HOLD_DECELERATION if v_cap > 0 else 0.0) + BRAKE_GAIN * (v_cap - speed)
        force = (ac.mass * accel + ac.rolling_resistance * math.tanh(speed / V_CREEP)
                 + self.disturbances.resistive_force)  # N, from the motors (+) or brakes (-)
        hold.braking = force * ac.wheel_radius < cmd.torque_l + cmd.torque_r
        if not hold.braking:
            return cmd
        # the plan's differential torque and steering where the aircraft is, not where the
        # plan would be by now
        _, _, t_l, t_r, delta_ff = self.reference.at(self.reference.time_at(self.s))
        steer = self._steer(delta_ff, heading, cross, speed)
        if force < 0:
            return Command(0.0, 0.0, steer, brake=min(-force, ac.mass * BRAKE_DECELERATION_MAX))
        push = force * ac.wheel_radius
        return Command(0.5 * (push + t_l - t_r), 0.5 * (push - t_l + t_r), steer)

    def _release(self, hold: Hold) -> None:
        """Off the brakes: the plan waits for the aircraft until it is back at its speed."""
        hold.phase, hold.released = "resuming", self.time
        self.ref_start = self.time - self.reference.time_at(self.s)

    def _update_hold(self, hold: Hold) -> None:
        if hold.phase == "pending" and hold.braking and \
                math.hypot(self.state.vx, self.state.vy) < HOLD_STOP_SPEED:
            hold.phase, hold.started, hold.stopped_at = "held", self.time, self.route_s
            hold.braking = False
        elif hold.held:
            assert hold.started is not None  # set as it came to rest, with phase "held"
            if self.time - hold.started >= hold.duration - 1e-9:
                self._release(hold)

    def step(self) -> None:
        """One control and integration step of 1/rate_hz seconds."""
        cmd = self.command()
        self.state = rk4_step(self.state, cmd, self.dt, self._vehicle(),
                              self.disturbances.resistive_force)
        self.time += self.dt
        self.max_temperature = [max(self.max_temperature[0], self.state.theta_l),
                                max(self.max_temperature[1], self.state.theta_r)]
        if self.hold is not None:
            self._update_hold(self.hold)
        busy = self.hold is not None and (self.hold.held or self.hold.braking)
        if not self.arrived and not busy:
            self.max_cross_track = max(self.max_cross_track, abs(self.cross_track))
            stopped = (self.ref_time >= self.reference.duration
                       and abs(self.state.vx) < STOP_SPEED)
            if self.s >= self.projector.length - ARRIVAL_DISTANCE or stopped:
                self.arrival_time = self.time

    def advance(self, duration: float) -> None:
        """Simulate `duration` seconds of simulated time (stops early on arrival)."""
        for _ in range(max(int(round(duration / self.dt)), 1)):
            if self.arrived:
                return
            self.step()

    def summary(self) -> dict:
        """The run so far: time, fuel, tracking errors, temperatures, plans and the hold."""
        st, hold = self.state, self.hold
        return {
            "travel_time_s": self.arrival_time if self.arrived else None,
            "fuel_kg": st.fuel,
            "fuel_drive_kg": st.fuel - self.params.apu.idle_fuel_flow * self.time,
            "final_position_error_m": math.hypot(st.x - self.end[0], st.y - self.end[1]),
            "max_cross_track_error_m": self.max_cross_track,
            "max_motor_temperature_c": {"left": self.max_temperature[0],
                                        "right": self.max_temperature[1]},
            "plans": self.plans,
            "torque_limit_nm": self.torque_limit,
            "hold_started_s": None if hold is None else hold.started,
            "hold_released_s": None if hold is None else hold.released,
            "hold_stopped_at_m": None if hold is None else hold.stopped_at,
        }


def run_closed_loop(mock: MockAircraft, margin: float = 60.0) -> dict:
    """Drive the rest of the plan (until arrival, or `margin` seconds, plus a hold's
    duration, after the reference's end)."""
    limit = mock.reference.duration + margin + (0.0 if mock.hold is None else
                                                mock.hold.duration)
    while not mock.arrived and mock.ref_time < limit:
        mock.step()
    return mock.summary()
