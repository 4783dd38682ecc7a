"""Recorded taxi tracks (ADS-B): smoothing, the recorded speed profile, and its time and fuel.

Positions are noisy (several metres) and can jump between sources, so x(t) and y(t) are
first median-filtered (MEDIAN_WINDOW samples), then each fitted by a cubic smoothing
spline whose weight is chosen by generalised cross-validation (scipy's
make_smoothing_spline); speed is the spline's derivative. A smoothing spline minimises
curvature energy for its fit, so it does not invent wiggles. Standing still (speed below
STOP_SPEED) cannot be shown by a speed profile with v > 0: those seconds are taken out of
the profile and charged separately at APU idle fuel. A taxi-out recording that runs on into
the take-off roll is cut where the speed first exceeds TAKEOFF_SPEED.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypedDict

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.ndimage import median_filter

from ..errors import InputError
from ..model import vehicle as model
from ..model.sideslip import sideslip_from_speeds
from ..params import Params
from ..plan import Plan, plan_on_grid
from ..route.geometry import REVERSAL_ANGLE, Grid, ProfilePath, build_grid
from ..route.load import RouteInput
from ..route.smoothing import smooth_polyline

STOP_SPEED = 0.5  # m/s: slower than this counts as standing still
MEDIAN_WINDOW = 7  # samples of the running median taken before smoothing
TAKEOFF_SPEED = 20.0  # m/s (39 kt): faster than any taxiing; the take-off roll starts here
SAMPLE_DT = 1.0  # s, the smoothed track's time step
PATH_STEP = 40.0  # m, spacing of the track points the path is fitted to (finer keeps noise)
TRACK_DEVIATION = 5.0  # m, the fitted path stays this close to the smoothed track
TRACK_MIN_RADIUS = 4.0  # m
MIN_ADVANCE = 2.0  # m, a sample closer than this to the previous kept one is jitter


@dataclass(frozen=True)
class RecordedTrack:
    t: np.ndarray  # s, every SAMPLE_DT
    x: np.ndarray  # m, smoothed
    y: np.ndarray
    v: np.ndarray  # m/s
    moving: np.ndarray  # bool per sample
    stopped_time: float  # s
    raw_length: float  # m, chord length of the raw positions
    where: str
    cut_at_s: float | None = None  # s after the first sample where the take-off roll was cut


def smooth_track(route: RouteInput) -> RecordedTrack:
    """Smoothed positions and speed of a recorded track (needs per-vertex times)."""
    if route.times is None:
        raise InputError(f"{route.where}: a recorded track needs properties.times_s")
    t = np.asarray(route.times, float)
    if t.size < 5 or np.any(np.diff(t) <= 0):
        raise InputError(f"{route.where}: properties.times_s must increase strictly "
                         f"(and hold at least 5 samples)")
    # a running median first: ADS-B positions can alternate between sources (jumps of tens of
    # metres back and forth), which a least-squares smoother would follow
    mx = median_filter(route.x, size=MEDIAN_WINDOW, mode="nearest")
    my = median_filter(route.y, size=MEDIAN_WINDOW, mode="nearest")
    sx, sy = make_smoothing_spline(t, mx), make_smoothing_spline(t, my)
    tt = np.arange(t[0], t[-1] + 1e-9, SAMPLE_DT)
    v = np.hypot(sx.derivative()(tt), sy.derivative()(tt))
    fast = np.flatnonzero(v > TAKEOFF_SPEED)
    cut = None
    if fast.size:
        cut = float(tt[fast[0]] - t[0])
        tt, v = tt[:fast[0]], v[:fast[0]]
    moving = v >= STOP_SPEED
    stopped = float(np.sum(~moving[:-1]) * SAMPLE_DT)
    raw = float(np.sum(np.hypot(np.diff(route.x), np.diff(route.y))))
    return RecordedTrack(tt - t[0], sx(tt), sy(tt), v, moving, stopped, raw, route.where, cut)


class ProfileEvaluation(TypedDict):
    """A speed profile's time (s), APU fuel (kg) and peak efforts (N m, W, N), and whether
    they are within the e-taxi limits."""

    travel_time_s: float
    fuel_kg: float
    max_torque_nm: float
    max_motor_power_w: float
    max_nose_gear_force_n: float
    within_limits: bool


class RecordedEvaluation(ProfileEvaluation):
    """The recorded profile's, with the standstill (s, kg at APU idle), the pushback left out
    (m) and the totals with the standstill."""

    stopped_time_s: float
    stopped_fuel_kg: float
    pushback_left_out_m: float
    total_time_s: float
    total_fuel_kg: float


def track_path(track: RecordedTrack) -> tuple[ProfilePath, np.ndarray, np.ndarray, float]:
    """The path of the moving samples, their arc length s (m) and speed (m/s), and the
    length (m) left out before a reversal (a pushback)."""
    x, y, v = track.x[track.moving], track.y[track.moving], track.v[track.moving]
    keep = [0]  # drop the jitter around stops: keep points MIN_ADVANCE from the last kept
    for i in range(1, x.size):
        if np.hypot(x[i] - x[keep[-1]], y[i] - y[keep[-1]]) >= MIN_ADVANCE:
            keep.append(i)
    x, y, v = x[keep], y[keep], v[keep]
    heading = np.arctan2(np.diff(y), np.diff(x))
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    back = np.flatnonzero(turn > REVERSAL_ANGLE)
    dropped = 0.0
    if back.size:  # a pushback: compare the forward taxi after the last reversal
        start = int(back[-1]) + 1
        dropped = float(np.sum(np.hypot(np.diff(x[:start + 1]), np.diff(y[:start + 1]))))
        x, y, v = x[start:], y[start:], v[start:]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    # the path: the track every PATH_STEP, its corners filleted (clothoid-arc-clothoid within
    # TRACK_DEVIATION of it): clean curvature from noisy points
    knots = np.linspace(0.0, s[-1], max(int(s[-1] / PATH_STEP), 2) + 1)
    fit = smooth_polyline(np.interp(knots, s, x), np.interp(knots, s, y), TRACK_MIN_RADIUS,
                          TRACK_DEVIATION, track.where)
    path = ProfilePath(fit.s, fit.x, fit.y, fit.heading, fit.curvature, track.where)
    return path, s * path.length / s[-1], v, dropped


def evaluate_profile(grid: Grid, v: np.ndarray, params: Params) -> ProfileEvaluation:
    """Time, APU fuel and peak efforts of a given speed profile v(s) on the grid, by inverse
    dynamics with the planner's model (eqs. 23-25 solved for the efforts, eq. 14 fuel)."""
    ac, apu, mo = params.aircraft, params.apu, params.motor
    v = np.maximum(v, params.planner.start_speed)
    b = v * v
    a = 0.5 * np.gradient(b, grid.s)  # eq. (18)
    if params.planner.cornering_model == "sideslip":
        slip = sideslip_from_speeds(grid, b, params)[0]
    else:
        slip = model.Sideslip.zero(grid.n_points)
    eff = model.effort_map(grid.curvature, grid.curvature_rate, slip, ac).efforts(a, b)
    dt = model.interval_times(grid.s, v)
    flow = model.fuel_flow(eff[:, 0], eff[:, 1], v, ac, apu)
    power = np.maximum(*np.abs(model.wheel_powers(eff[:, 0], eff[:, 1], v, grid.curvature, ac)))
    return {"travel_time_s": float(dt.sum()),
            "fuel_kg": float(np.sum(dt * 0.5 * (flow[1:] + flow[:-1]))),
            "max_torque_nm": float(np.abs(eff[:, :2]).max()),
            "max_motor_power_w": float(power.max()),
            "max_nose_gear_force_n": float(np.abs(eff[:, 2]).max()),
            "within_limits": bool(np.abs(eff[:, :2]).max() <= mo.torque_max
                                  and power.max() <= mo.power_max
                                  and np.abs(eff[:, 2]).max() <= ac.nose_force_max)}


def compare(route: RouteInput, params: Params) -> tuple[
        RecordedTrack, Grid, tuple[np.ndarray, np.ndarray], RecordedEvaluation, dict[str, Plan]]:
    """Recorded against time-optimal and fuel-optimal plans on the same path: the track, the
    grid, the recorded speed (m/s) against s (m), its evaluation, and the plans by name."""
    track = smooth_track(route)
    path, s_rec, v_rec, pushback = track_path(track)
    grid = build_grid(path, params.planner)
    profile = evaluate_profile(grid, np.interp(grid.s, s_rec, v_rec), params)
    idle = params.apu.idle_fuel_flow * track.stopped_time
    recorded: RecordedEvaluation = {
        **profile, "stopped_time_s": track.stopped_time, "stopped_fuel_kg": idle,
        "pushback_left_out_m": pushback,
        "total_time_s": profile["travel_time_s"] + track.stopped_time,
        "total_fuel_kg": profile["fuel_kg"] + idle}
    plans = {name: plan_on_grid(grid, params.replace("planner", epsilon=eps))
             for name, eps in (("time_optimal", 1.0), ("fuel_optimal", 0.0))}
    return track, grid, (s_rec, v_rec), recorded, plans
