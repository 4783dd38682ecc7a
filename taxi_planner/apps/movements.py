"""A day of movements: a GeoJSON FeatureCollection, one feature a movement (gate to runway or
runway to gate). Movements that share a route (the same vertices and speed limits) share a key,
so each distinct route is planned once.

Here too, below the batch's parts that share them, the records it makes of the movements: a
route's planning result (PlanResult, from batch_worker), a movement's table row (MovementRow,
batch_results) and a point of the day's time-fuel front (FrontPoint).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TypedDict

import numpy as np

from ..errors import InputError
from ..route.load import RouteInput, route_from_geojson

ROUTE_PROPERTIES = ("speed_limit", "speed_limits")  # the properties that change a plan


class _PlanOutcome(TypedDict):
    status: str  # planned or failed
    error_kind: str  # "" where planned; else input, infeasible, verification or internal
    error: str  # the one-line reason ("" where planned)
    plan_latency_s: float  # wall time of the planning call (nan where not measured)
    plan_cpu_s: float  # its CPU time (nan where not measured)


class PlanResult(_PlanOutcome, total=False):
    """One route's result at one setting (batch_worker); a failed one has the outcome only.
    SI units, temperatures in degC."""

    planned_length_m: float
    travel_time_s: float
    fuel_kg: float
    fuel_idle_kg: float
    fuel_drive_kg: float
    max_motor_temperature_c: float
    max_motor_power_w: float
    n_points: int
    iterations: int


class MovementRow(TypedDict):
    """A movement's row of the batch's table at one setting (batch_results.COLUMNS): its
    route's result, None where the result has none (a failure), and the engine-taxi fuel and
    the times of day (s after midnight) where known."""

    index: int
    id: str
    type: str
    epsilon: float
    route_key: str | None
    route_length_m: float | None
    status: str
    error_kind: str
    error: str
    travel_time_s: float | None
    fuel_kg: float | None
    fuel_idle_kg: float | None
    fuel_drive_kg: float | None
    max_motor_temperature_c: float | None
    max_motor_power_w: float | None
    plan_latency_s: float | None
    plan_cpu_s: float | None
    planned_length_m: float | None
    n_points: int | None
    iterations: int | None
    engine_taxi_two_kg: float | None
    engine_taxi_one_kg: float | None
    start_s: float | None
    end_s: float | None


class FrontPoint(TypedDict):
    """The day's totals at one setting, over the movements planned at every setting."""

    epsilon: float
    movements: int
    travel_time_s: float
    fuel_kg: float


@dataclass(frozen=True)
class Movement:
    """One movement. `route` is None where its geometry could not be read (`error` says why).
    Times are seconds after midnight: departures carry the scheduled end (take-off slot),
    arrivals the scheduled start."""

    index: int  # position in the file
    id: str
    type: str
    route: RouteInput | None
    key: str | None  # the route's identity; equal keys plan identically
    error: str | None
    scheduled_start_s: float | None
    scheduled_end_s: float | None

    @property
    def route_length_m(self) -> float:
        """Length of the given polyline in m (nan where it could not be read)."""
        if self.route is None:
            return float("nan")
        return float(np.sum(np.hypot(np.diff(self.route.x), np.diff(self.route.y))))


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes (what --resume checks the input against)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _route_key(feature: dict) -> str:
    props = feature.get("properties") or {}
    ident = {"geometry": feature.get("geometry"),
             **{k: props.get(k) for k in ROUTE_PROPERTIES}}
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:16]


def _seconds(value, where: str, key: str) -> float | None:
    """A property's JSON value (null, a number or anything else) as seconds."""
    if value is None:
        return None
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{where}: properties.{key} must be seconds (got {value!r})") from None
    if not np.isfinite(out):
        raise InputError(f"{where}: properties.{key} must be finite (got {value!r})")
    return out


def _movement(index: int, feature: object, path: str) -> Movement:
    where = f"{path}: features[{index}]"
    if not isinstance(feature, dict):
        return Movement(index, f"#{index}", "unknown", None, None,
                        f"{where}: not a GeoJSON Feature", None, None)
    props = feature.get("properties") or {}
    ident = str(props["id"]) if props.get("id") is not None else f"#{index}"
    where = f"{where} (id {ident})"
    kind = str(props.get("type") or "unknown")
    route, key, error = None, None, None
    try:
        start = _seconds(props.get("scheduled_start_s"), where, "scheduled_start_s")
        end = _seconds(props.get("scheduled_end_s"), where, "scheduled_end_s")
        route = route_from_geojson({"type": "Feature", "geometry": feature.get("geometry"),
                                    "properties": props}, where)
        key = _route_key(feature)
    except InputError as exc:
        start = end = None
        error = str(exc)
    return Movement(index, ident, kind, route, key, error, start, end)


def load_movements(path: str) -> list[Movement]:
    """Every feature of a FeatureCollection as a movement. A feature that cannot be read is a
    movement with its one-line error; only an unreadable file is an error here."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read movements ({exc.strerror})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: line {exc.lineno}: invalid JSON ({exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise InputError(f"{path}: type: expected a FeatureCollection of movements")
    features = doc.get("features")
    if not isinstance(features, list) or not features:
        raise InputError(f"{path}: features: no movements")
    return [_movement(k, f, path) for k, f in enumerate(features)]
