"""Route input: the reference route, CSV files (x,y in m) and GeoJSON LineStrings (lon/lat).

GeoJSON is projected to a local metric frame: WGS-84 geodetic -> ECEF -> the east-north
tangent plane at the first vertex. Horizontal distances shrink by about d^3 / (6 R^2):
4 mm at 10 km, far below the grid spacing.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .reference import ReferenceRoute
from .schedule import per_vertex_values

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


@dataclass(frozen=True)
class RouteInput:
    """Route vertices in a local metric frame (m), with the name used in messages."""

    x: np.ndarray
    y: np.ndarray
    where: str
    times: np.ndarray | None = None  # s, per vertex, for recorded tracks
    speed_limit: np.ndarray | None = None  # m/s per vertex, to the next vertex; nan = none
    smooth: bool = False  # True where the points already sample a smooth path
    first_pose: int = 0  # input pose index of the first point (after a pushback was cut off)
    arrive_by: np.ndarray | None = None  # s after the start, per vertex: a deadline; nan = none
    dwell: np.ndarray | None = None  # s per vertex: a hold-short stop (v = 0) there; 0 = none


def lonlat_to_local(lon: ArrayLike, lat: ArrayLike, lon0: float,
                    lat0: float) -> tuple[np.ndarray, np.ndarray]:
    """East/north in m of (lon, lat) in degrees, in the tangent plane at (lon0, lat0)."""

    def ecef(lo: ArrayLike, la: ArrayLike) -> np.ndarray:
        lo, la = np.deg2rad(lo), np.deg2rad(la)
        n = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(la) ** 2)
        return np.array([n * np.cos(la) * np.cos(lo), n * np.cos(la) * np.sin(lo),
                         n * (1 - WGS84_E2) * np.sin(la)])

    d = ecef(np.asarray(lon, float), np.asarray(lat, float)) - ecef(lon0, lat0)[:, None]
    lo, la = np.deg2rad(lon0), np.deg2rad(lat0)
    east = -np.sin(lo) * d[0] + np.cos(lo) * d[1]
    north = -np.sin(la) * np.cos(lo) * d[0] - np.sin(la) * np.sin(lo) * d[1] + np.cos(la) * d[2]
    return east, north


def load_route(spec: str) -> RouteInput:
    """`reference`, a .csv file with header x,y, or a .geojson LineString in lon/lat."""
    if spec == "reference":
        x, y = ReferenceRoute().points()
        return RouteInput(x, y, "reference", smooth=True)
    path = Path(spec)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".geojson", ".json"):
        raise InputError(f"{spec}: unknown route format (use reference, .csv or .geojson)")
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{spec}: cannot read route ({exc.strerror})") from None
    return _read_csv(text, spec) if suffix == ".csv" else _read_geojson(text, spec)


def _read_csv(text: str, where: str) -> RouteInput:
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise InputError(f"{where}: empty file")
    header = [h.strip().lower() for h in rows[0]]
    if "x" not in header or "y" not in header:
        raise InputError(f"{where}: line 1: header must name columns x,y (got {','.join(header)})")
    cols = [header.index("x"), header.index("y")]
    has_limit = "speed_limit" in header
    if has_limit:
        cols.append(header.index("speed_limit"))
    values = []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            values.append([float(row[i]) if row[i].strip() else np.nan for i in cols])
        except (ValueError, IndexError):
            raise InputError(f"{where}: line {line}: x,y must be numbers (got {row})") from None
    arr = np.array(values, dtype=float).reshape(-1, len(cols))
    limit = _check_limits(arr[:, 2], where) if has_limit else None
    return RouteInput(arr[:, 0], arr[:, 1], where, speed_limit=limit)


def _check_limits(limit: np.ndarray, where: str) -> np.ndarray:
    bad = np.isfinite(limit) & ~(limit > 0)
    if bad.any():
        raise InputError(f"{where}: pose {int(np.argmax(bad))}: speed limit "
                         f"{limit[np.argmax(bad)]} must be positive (m/s)")
    return limit


def _read_geojson(text: str, where: str) -> RouteInput:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: line {exc.lineno}: invalid JSON ({exc.msg})") from None
    return route_from_geojson(doc, where)


def route_from_geojson(doc: object, where: str) -> RouteInput:
    """A route from a parsed GeoJSON object (as for a .geojson file); `where` names it in
    messages (for example one feature of a file of movements)."""
    coords: list[np.ndarray] = []  # per feature: (lon, lat) in degrees per vertex
    limits: list[np.ndarray] = []  # m/s per vertex, nan = none
    times: list[np.ndarray] = []  # s per vertex
    arrive: list[np.ndarray] = []  # s after the start per vertex, nan = none
    dwell: list[np.ndarray] = []  # s per vertex, 0 = none
    features = _line_features(doc, where)
    for k, feature in enumerate(features):
        key = f"features[{k}]" if len(features) > 1 else "geometry"
        geom = feature.get("geometry") or {}
        coordinates = geom.get("coordinates")  # missing (None): no parts, the error below
        parts = ([] if coordinates is None else
                 [coordinates] if geom.get("type") == "LineString" else coordinates)
        try:
            arr = np.concatenate([np.array(p, dtype=float).reshape(-1, np.shape(p)[-1])
                                  for p in parts])[:, :2]
        except (TypeError, ValueError, IndexError):
            raise InputError(f"{where}: {key}.coordinates must be [lon, lat] pairs") from None
        props = feature.get("properties") or {}
        per_vertex = props.get("speed_limits")
        if per_vertex is not None:
            lim = np.array([np.nan if v is None else v for v in per_vertex], dtype=float)
            if lim.size != len(arr):
                raise InputError(f"{where}: {key}.properties.speed_limits has {lim.size} "
                                 f"entries for {len(arr)} vertices")
        else:
            lim = np.full(len(arr), float(props.get("speed_limit") or np.nan))
        coords.append(arr)
        limits.append(lim)
        for out, name, empty in ((arrive, "arrive_by", np.nan), (dwell, "dwell_s", 0.0)):
            values = props.get(name)
            out.append(np.full(len(arr), empty) if values is None else per_vertex_values(
                values, len(arr), f"{key}.properties.{name}", where, empty))
        if props.get("times_s") is not None:
            times.append(np.asarray(props["times_s"], dtype=float))
    arr = np.concatenate(coords)
    lon, lat = arr[:, 0], arr[:, 1]
    bad = ~(np.isfinite(lon) & np.isfinite(lat)) | (np.abs(lat) > 90) | (np.abs(lon) > 180)
    if bad.any():
        raise InputError(f"{where}: pose {int(np.argmax(bad))} is not a valid lon/lat")
    x, y = lonlat_to_local(lon, lat, lon[0], lat[0])
    stamp = np.concatenate(times) if times else None
    if stamp is not None and stamp.shape != lon.shape:
        raise InputError(f"{where}: properties.times_s has {stamp.size} entries for "
                         f"{lon.size} vertices")
    limit = _check_limits(np.concatenate(limits), where)
    arrive_all, dwell_all = np.concatenate(arrive), np.concatenate(dwell)
    arrive_by = arrive_all if np.isfinite(arrive_all).any() else None
    wait = dwell_all if np.any(dwell_all != 0) else None
    return RouteInput(x, y, where, stamp, limit if np.isfinite(limit).any() else None,
                      arrive_by=arrive_by, dwell=wait)


def _line_features(doc: object, where: str) -> list[dict]:
    if not isinstance(doc, dict):
        raise InputError(f"{where}: not a GeoJSON object")
    kind = doc.get("type")
    lines = ("LineString", "MultiLineString")
    if kind == "FeatureCollection":
        found = [f for f in doc.get("features") or []
                 if isinstance(f, dict) and (f.get("geometry") or {}).get("type") in lines]
        if not found:
            raise InputError(f"{where}: features: no LineString feature")
        return found
    if kind == "Feature" and (doc.get("geometry") or {}).get("type") in lines:
        return [doc]
    if kind in lines:
        return [{"geometry": doc}]
    raise InputError(f"{where}: type: expected a LineString, Feature or FeatureCollection")

