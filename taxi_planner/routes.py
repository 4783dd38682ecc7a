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

from .errors import InputError
from .reference import ReferenceRoute

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


@dataclass(frozen=True)
class RouteInput:
    """Route vertices in a local metric frame (m), with the name used in messages."""

    x: np.ndarray
    y: np.ndarray
    where: str
    times: np.ndarray | None = None  # s, per vertex, for recorded tracks


def lonlat_to_local(lon, lat, lon0: float, lat0: float) -> tuple[np.ndarray, np.ndarray]:
    """East/north in m of (lon, lat) in degrees, in the tangent plane at (lon0, lat0)."""

    def ecef(lo, la):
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
        return RouteInput(x, y, "reference")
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
    ix, iy = header.index("x"), header.index("y")
    xs, ys = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            xs.append(float(row[ix]))
            ys.append(float(row[iy]))
        except (ValueError, IndexError):
            raise InputError(f"{where}: line {line}: x,y must be numbers (got {row})") from None
    return RouteInput(np.array(xs), np.array(ys), where)


def _read_geojson(text: str, where: str) -> RouteInput:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: line {exc.lineno}: invalid JSON ({exc.msg})") from None
    feature = _first_line_feature(doc, where)
    geom = feature.get("geometry") or {}
    coords = geom.get("coordinates")
    if geom.get("type") == "MultiLineString" and isinstance(coords, list):
        coords = [pt for part in coords for pt in part]
    try:
        arr = np.array(coords, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: geometry.coordinates must be [lon, lat] pairs") from None
    if arr.ndim != 2 or arr.shape[1] < 2 or arr.shape[0] == 0:
        raise InputError(f"{where}: geometry.coordinates must be a list of [lon, lat] pairs")
    lon, lat = arr[:, 0], arr[:, 1]
    bad = ~(np.isfinite(lon) & np.isfinite(lat)) | (np.abs(lat) > 90) | (np.abs(lon) > 180)
    if bad.any():
        raise InputError(f"{where}: pose {int(np.argmax(bad))} is not a valid lon/lat")
    x, y = lonlat_to_local(lon, lat, lon[0], lat[0])
    times = (feature.get("properties") or {}).get("times_s")
    if times is not None:
        times = np.asarray(times, dtype=float)
        if times.shape != lon.shape:
            raise InputError(f"{where}: properties.times_s has {times.size} entries for "
                             f"{lon.size} vertices")
    return RouteInput(x, y, where, times)


def _first_line_feature(doc, where: str) -> dict:
    if not isinstance(doc, dict):
        raise InputError(f"{where}: not a GeoJSON object")
    kind = doc.get("type")
    if kind == "FeatureCollection":
        for feature in doc.get("features") or []:
            if (feature.get("geometry") or {}).get("type") in ("LineString", "MultiLineString"):
                return feature
        raise InputError(f"{where}: features: no LineString feature")
    if kind == "Feature":
        return doc
    if kind in ("LineString", "MultiLineString"):
        return {"geometry": doc}
    raise InputError(f"{where}: type: expected a LineString, Feature or FeatureCollection")
