"""The batch's results: one row per movement and setting, the day's totals and the saving
against engine taxi. Plain Python; pyarrow is imported only to write Parquet."""

from __future__ import annotations

import csv
import math
import re
from collections import Counter
from typing import Literal, TypedDict

from ..errors import InputError
from .engine_taxi import EngineIdle
from .movements import FrontPoint, Movement, MovementRow, PlanResult

COLUMNS = {  # name: Parquet type; units in the names (s, m, kg, c = degC, w = W)
    "index": "int64", "id": "string", "type": "string", "epsilon": "float64",
    "route_key": "string", "route_length_m": "float64", "status": "string",
    "error_kind": "string", "error": "string", "travel_time_s": "float64",
    "fuel_kg": "float64", "fuel_idle_kg": "float64", "fuel_drive_kg": "float64",
    "max_motor_temperature_c": "float64", "max_motor_power_w": "float64",
    "plan_latency_s": "float64", "plan_cpu_s": "float64", "planned_length_m": "float64",
    "n_points": "int64", "iterations": "int64", "engine_taxi_two_kg": "float64",
    "engine_taxi_one_kg": "float64", "start_s": "float64", "end_s": "float64",
}
PLACE = re.compile(r"^.*?features\[\d+\](?: \(id [^)]*\))?:\s*")  # file: features[k] (id X):
NUMBER = re.compile(r"-?\d[\d,]*(\.\d+)?")
# the results that are summed over the planned rows
Summed = Literal["route_length_m", "travel_time_s", "fuel_kg", "fuel_idle_kg", "fuel_drive_kg",
                 "engine_taxi_two_kg", "engine_taxi_one_kg"]


class Totals(TypedDict):
    """Sums over the planned movements (m, s, kg) and the hottest motor (degC, None: none)."""

    route_length_m: float
    travel_time_s: float
    fuel_kg: float
    fuel_idle_kg: float
    fuel_drive_kg: float
    max_motor_temperature_c: float | None


class EngineTaxiFuel(TypedDict):
    """kg of engine taxi at idle over the planned movements' travel times."""

    two_engines: float
    one_engine: float


class Saving(TypedDict):
    """e-taxi's saving against engine taxi in kg and % (None where engine taxi burns none)."""

    vs_two_engines_kg: float
    vs_two_engines_pct: float | None
    vs_one_engine_kg: float
    vs_one_engine_pct: float | None


class SettingSummary(TypedDict):
    """The day at one setting: counts, failures by kind and reason, totals and the saving."""

    epsilon: float
    movements: int
    planned: int
    failed: int
    failed_by_kind: dict[str, int]
    failure_reasons: dict[str, int]  # reason_class: count, most common first
    planned_by_type: dict[str, int]
    totals_planned: Totals
    engine_taxi_kg: EngineTaxiFuel
    saving: Saving


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _result(x: float | None) -> float:
    """A planned row's result (only a failed row's are None)."""
    assert x is not None, "a planned row without its result"
    return x


def movement_row(m: Movement, epsilon: float, result: PlanResult,
                 engine: EngineIdle) -> MovementRow:
    """The table row of movement m at setting epsilon from its route's result."""
    t = result.get("travel_time_s")
    start, end = m.scheduled_start_s, m.scheduled_end_s
    if t is not None and start is None and end is not None:
        start = end - t
    if t is not None and end is None and start is not None:
        end = start + t
    return {"index": m.index, "id": m.id, "type": m.type, "epsilon": float(epsilon),
            "route_key": m.key, "route_length_m": _finite(m.route_length_m),
            "status": result.get("status"), "error_kind": result.get("error_kind"),
            "error": result.get("error"), "travel_time_s": t,
            "fuel_kg": result.get("fuel_kg"), "fuel_idle_kg": result.get("fuel_idle_kg"),
            "fuel_drive_kg": result.get("fuel_drive_kg"),
            "max_motor_temperature_c": result.get("max_motor_temperature_c"),
            "max_motor_power_w": result.get("max_motor_power_w"),
            "plan_latency_s": _finite(result.get("plan_latency_s")),
            "plan_cpu_s": _finite(result.get("plan_cpu_s")),
            "planned_length_m": result.get("planned_length_m"),
            "n_points": result.get("n_points"), "iterations": result.get("iterations"),
            "engine_taxi_two_kg": None if t is None else float(engine.fuel(t, 2)),
            "engine_taxi_one_kg": None if t is None else float(engine.fuel(t, 1)),
            "start_s": start, "end_s": end}


def reason_class(message: str) -> str:
    """A failure message without its place: the part after the location, numbers as N."""
    return NUMBER.sub("N", PLACE.sub("", message, count=1))


def _sum(rows: list[MovementRow], key: Summed) -> float:
    """The sum of a result over planned rows."""
    return float(sum(_result(r[key]) for r in rows))


def setting_summary(rows: list[MovementRow], epsilon: float) -> SettingSummary:
    """The day's totals at one setting: counts, failures, fuel, time and the saving."""
    mine = [r for r in rows if r["epsilon"] == epsilon]
    ok = [r for r in mine if r["status"] == "planned"]
    failed = [r for r in mine if r["status"] != "planned"]
    etaxi, two, one = (_sum(ok, "fuel_kg"), _sum(ok, "engine_taxi_two_kg"),
                       _sum(ok, "engine_taxi_one_kg"))
    return {
        "epsilon": epsilon, "movements": len(mine), "planned": len(ok), "failed": len(failed),
        "failed_by_kind": dict(Counter(r["error_kind"] for r in failed)),
        "failure_reasons": dict(Counter(reason_class(r["error"]) for r in failed)
                                .most_common()),
        "planned_by_type": dict(Counter(r["type"] for r in ok)),
        "totals_planned": {
            "route_length_m": _sum(ok, "route_length_m"),
            "travel_time_s": _sum(ok, "travel_time_s"), "fuel_kg": etaxi,
            "fuel_idle_kg": _sum(ok, "fuel_idle_kg"), "fuel_drive_kg": _sum(ok, "fuel_drive_kg"),
            "max_motor_temperature_c": max((_result(r["max_motor_temperature_c"]) for r in ok),
                                           default=None)},
        "engine_taxi_kg": {"two_engines": two, "one_engine": one},
        "saving": {
            "vs_two_engines_kg": two - etaxi,
            "vs_two_engines_pct": 100 * (two - etaxi) / two if two else None,
            "vs_one_engine_kg": one - etaxi,
            "vs_one_engine_pct": 100 * (one - etaxi) / one if one else None},
    }


def day_front(rows: list[MovementRow], epsilons: list[float]) -> list[FrontPoint]:
    """The day's time-fuel front: totals per setting over the movements planned at every
    setting (so the points compare like with like)."""
    by_index: dict[int, dict[float, MovementRow]] = {}
    for r in rows:
        if r["status"] == "planned":
            by_index.setdefault(r["index"], {})[r["epsilon"]] = r
    common = [v for v in by_index.values() if all(e in v for e in epsilons)]
    return [{"epsilon": e, "movements": len(common),
             "travel_time_s": float(sum(_result(v[e]["travel_time_s"]) for v in common)),
             "fuel_kg": float(sum(_result(v[e]["fuel_kg"]) for v in common))}
            for e in sorted(epsilons)]


def write_csv(rows: list[MovementRow], target: str) -> None:
    """The rows as CSV, in the columns' order (COLUMNS)."""
    try:
        with open(target, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
            w.writeheader()
            w.writerows(rows)
    except OSError as exc:
        raise InputError(f"{target}: cannot write ({exc.strerror})") from None


def write_parquet(rows: list[MovementRow], target: str) -> None:
    """The rows as Parquet with the columns' types (COLUMNS)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = pa.schema([(name, getattr(pa, kind)()) for name, kind in COLUMNS.items()])
    table = pa.Table.from_pylist([{k: r.get(k) for k in COLUMNS} for r in rows], schema=schema)
    try:
        pq.write_table(table, target)
    except OSError as exc:
        raise InputError(f"{target}: cannot write ({exc})") from None
