"""`taxi-plan batch`: plan a day of movements on Ray, with the saving against engine taxi.

Each distinct route (and setting) is planned once, by a pool of Ray actors that keep the
planner's imports warm, and its result is shared among the movements that use it. A failed
movement is a row with its one-line reason. Rows are appended to OUT/journal.jsonl as they
finish, so `--resume` can skip them; at the end the table (Parquet and CSV), the summary JSON
and the figures are written from the journal. Ray and pyarrow (the `batch` extra) are imported
here only, and only when a batch runs.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TextIO, TypedDict

from ..errors import InputError
from ..params import Params, check_value, load_params
from ..route.load import RouteInput
from . import batch_figures, batch_results
from .batch_results import SettingSummary
from .batch_worker import PlannerWorker, failure
from .engine_taxi import A320_ENGINE
from .movements import FrontPoint, Movement, MovementRow, PlanResult, file_digest, load_movements
from .progress import Progress

EXTRA_MISSING = ("taxi-plan batch needs the batch extra (Ray and pyarrow), and {name} is not "
                 "installed: pip install -e '.[batch]'")
LOCAL_OBJECT_STORE = 256 * 1024**2  # bytes; results are small dicts
META, JOURNAL = "batch.json", "journal.jsonl"
PROBE_TIMEOUT_S = 5.0


def import_ray() -> ModuleType:
    """Ray, or an InputError naming the extra when it (or pyarrow) is not installed."""
    try:
        import pyarrow  # noqa: F401
        import ray
    except ImportError as exc:
        raise InputError(EXTRA_MISSING.format(name=exc.name or "ray")) from None
    return ray


@dataclass
class BatchOptions:
    movements: str
    out: str
    epsilons: list[float] = field(default_factory=list)  # empty: the config's epsilon
    config: str | None = None
    jobs: int | None = None  # workers; None: the CPUs (local) or the cluster's CPUs
    address: str | None = None  # join this Ray cluster instead of starting a local one
    resume: bool = False
    pareto: bool = False


@dataclass(frozen=True)
class Task:
    """One distinct route at one setting, and the movements that share it."""

    key: str
    epsilon: float
    route: RouteInput
    movements: tuple[int, ...]
    work: float  # route length in m, the progress bar's measure of work


class _Compute(TypedDict):
    tasks: int  # routes and settings planned
    rows_resumed: int
    jobs: int  # workers
    address: str  # the Ray cluster's, or local
    plan_latency_sum_s: float
    plan_cpu_sum_s: float


class Compute(_Compute, total=False):
    """What the batch computed, and on what (the summary's compute)."""

    wall_time_s: float  # from the first plan to the last; set at the end


class _BatchSummary(TypedDict):
    movements_file: str
    movements: int
    distinct_routes: int
    settings: list[float]  # the epsilons
    primary_epsilon: float  # the one compared with engine taxi
    per_setting: list[SettingSummary]
    engine_taxi_assumptions: dict[str, str | float]
    compute: Compute
    files: list[str]  # written under --out


class BatchSummary(_BatchSummary, total=False):
    """OUT/summary.json; the day's front with --pareto."""

    front: list[FrontPoint]


def settings(opts: BatchOptions, params: Params) -> list[float]:
    """The epsilons to plan: as given (or the config's), plus 0 and 1 with --pareto."""
    eps = list(dict.fromkeys(opts.epsilons or [params.planner.epsilon]))
    for e in eps:
        check_value("planner", "epsilon", e, "--")
    if opts.pareto:
        eps += [e for e in (0.0, 1.0) if e not in eps]
    return [float(e) for e in eps]


def build_tasks(movements: list[Movement], epsilons: list[float],
                done: set[tuple[int, float]]) -> list[Task]:
    """Group the movements still to plan by (route, setting); longest routes first, so that
    the last tasks are short and the workers finish together."""
    # per (route key, setting): its first movement's route (named as that movement) and its
    # movements
    groups: dict[tuple[str, float], tuple[RouteInput, list[Movement]]] = {}
    for m in movements:
        if m.route is None or m.key is None:  # unreadable (a movement has both or neither)
            continue
        for e in epsilons:
            if (m.index, e) not in done:
                groups.setdefault((m.key, e), (m.route, []))[1].append(m)
    tasks = [Task(key, e, route, tuple(m.index for m in ms), ms[0].route_length_m)
             for (key, e), (route, ms) in groups.items()]
    return sorted(tasks, key=lambda t: (-t.work, t.key, t.epsilon))


class Journal:
    """OUT/journal.jsonl: one JSON row per line, flushed as each route finishes."""

    def __init__(self, path: Path, keep: bool):
        self.path = path
        try:
            self.fh = open(path, "a" if keep else "w")
        except OSError as exc:
            raise InputError(f"{path}: cannot write ({exc.strerror})") from None
        if keep and self.fh.tell() and not path.read_bytes().endswith(b"\n"):
            self.fh.write("\n")  # end a line cut off by an interruption

    def write(self, row: MovementRow) -> None:
        self.fh.write(json.dumps(row) + "\n")

    def flush(self) -> None:
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()

    @staticmethod
    def read(path: Path) -> list[MovementRow]:
        """The rows written so far (none without a journal)."""
        if not path.exists():
            return []
        rows: list[MovementRow] = []
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a line cut off by an interruption: that movement is planned again
        return rows


def _meta(opts: BatchOptions, params: Params) -> dict:
    text = json.dumps(params.to_dict(), sort_keys=True)
    return {"movements": str(opts.movements), "movements_sha256": file_digest(opts.movements),
            "parameters": params.to_dict(),
            "parameters_sha256": hashlib.sha256(text.encode()).hexdigest()}


def _previous_rows(out: Path, meta: dict) -> list[MovementRow]:
    try:
        old = json.loads((out / META).read_text())
    except (OSError, json.JSONDecodeError):
        raise InputError(f"{out}: no batch to resume ({META} is missing or unreadable)") from None
    for key, what in (("movements_sha256", "movements file"),
                      ("parameters_sha256", "parameters")):
        if old.get(key) != meta[key]:
            raise InputError(f"--resume: {out} holds a batch with other {what}; use another "
                             f"--out or drop --resume")
    return Journal.read(out / JOURNAL)


def run_tasks(ray: ModuleType, tasks: list[Task], params: Params, jobs: int,
              on_result: Callable[[Task, PlanResult], None]) -> None:
    """Run the tasks on `jobs` Ray actors, one task in flight per actor; on_result(task,
    result) is called in the driver as each finishes. A worker that dies fails its task and
    is replaced."""
    worker = ray.remote(num_cpus=1)(PlannerWorker)
    queue = deque(tasks)
    pending: dict = {}  # Ray's object ref of each task in flight: (its actor, the task)

    def submit(actor) -> None:
        if queue:
            task = queue.popleft()
            pending[actor.plan.remote(task.route, task.epsilon)] = (actor, task)

    for _ in range(min(jobs, len(tasks))):
        submit(worker.remote(params))
    while pending:
        (ref,), _ = ray.wait(list(pending), num_returns=1)
        actor, task = pending.pop(ref)
        try:
            result = ray.get(ref)
        except ray.exceptions.RayActorError as exc:
            result = failure("internal", f"internal error: the worker died ({exc})")
            actor = worker.remote(params)
        except ray.exceptions.RayTaskError as exc:
            result = failure("internal", f"internal error: {exc}".splitlines()[0])
        on_result(task, result)
        submit(actor)


def _probe(address: str) -> None:
    """A HOST:PORT address must answer within seconds (ray.init would retry for minutes)."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        return  # "auto", "ray://..." and the like: left to Ray
    try:
        socket.create_connection((host, int(port)), timeout=PROBE_TIMEOUT_S).close()
    except OSError as exc:
        raise InputError(f"--address {address}: no Ray cluster answers there "
                         f"({exc.strerror or exc})") from None


def _start_ray(ray: ModuleType, opts: BatchOptions) -> tuple[int, bool]:
    """Connect (or start a local Ray) and return (workers, whether this call started it)."""
    started = False
    if opts.address:
        _probe(opts.address)
    if not ray.is_initialized():
        kwargs = dict(include_dashboard=False, logging_level="ERROR", log_to_driver=False)
        try:
            if opts.address:
                ray.init(address=opts.address, **kwargs)
            else:
                # Ray nices its workers to 15 to keep its own daemons responsive; here the
                # workers are the job, and at 15 a machine shared with other work gives them
                # a small fraction of their CPUs. Normal priority for a local Ray:
                os.environ.setdefault("RAY_worker_niceness", "0")
                ray.init(num_cpus=opts.jobs or os.cpu_count() or 1,
                         object_store_memory=LOCAL_OBJECT_STORE, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = f"--address {opts.address}" if opts.address else "local Ray"
            raise InputError(f"{where}: cannot start ({str(exc).splitlines()[0]})") from None
        started = True
    cpus = int(ray.cluster_resources().get("CPU", 0))
    jobs = opts.jobs or cpus
    if jobs > cpus:
        if started:
            ray.shutdown()
        raise InputError(f"--jobs {jobs}: the Ray cluster has {cpus} CPUs")
    return jobs, started


def run_batch(opts: BatchOptions, err: TextIO) -> BatchSummary:
    """Plan every movement of opts.movements; write the results under opts.out and return
    the summary. Progress goes to the stream `err`."""
    ray = import_ray()
    if opts.jobs is not None and opts.jobs < 1:
        raise InputError(f"--jobs {opts.jobs}: must be at least 1")
    params = load_params(opts.config)
    epsilons = settings(opts, params)
    movements = load_movements(opts.movements)
    out = Path(opts.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{out}: cannot create the output folder ({exc.strerror})") from None
    meta = _meta(opts, params)
    rows: dict[tuple[int, float], MovementRow] = {}  # per (movement, setting)
    if opts.resume:
        rows = {(r["index"], r["epsilon"]): r for r in _previous_rows(out, meta)
                if r["epsilon"] in epsilons and r["index"] < len(movements)}
    skipped = len(rows)
    (out / META).write_text(json.dumps({**meta, "epsilons": epsilons}, indent=1))
    journal = Journal(out / JOURNAL, keep=opts.resume)
    engine = A320_ENGINE
    for m in movements:
        for e in epsilons:
            if m.route is None and (m.index, e) not in rows:
                assert m.error is not None  # a movement without its route has its error
                rows[(m.index, e)] = batch_results.movement_row(
                    m, e, failure("input", m.error), engine)
                journal.write(rows[(m.index, e)])
    journal.flush()
    tasks = build_tasks(movements, epsilons, set(rows))
    progress = Progress(len(movements) * len(epsilons), sum(t.work for t in tasks), err,
                        skipped=len(rows),
                        failed=sum(r["status"] != "planned" for r in rows.values()))
    compute: Compute = {"tasks": len(tasks), "rows_resumed": skipped, "jobs": 0,
                        "address": opts.address or "local", "plan_latency_sum_s": 0.0,
                        "plan_cpu_sum_s": 0.0}

    def on_result(task: Task, result: PlanResult) -> None:
        for i in task.movements:
            row = batch_results.movement_row(movements[i], task.epsilon, result, engine)
            rows[(i, task.epsilon)] = row
            journal.write(row)
        journal.flush()
        compute["plan_latency_sum_s"] += result.get("plan_latency_s") or 0.0
        compute["plan_cpu_sum_s"] += result.get("plan_cpu_s") or 0.0
        progress.update(len(task.movements), len(task.movements) * (result["status"] != "planned"),
                        task.work)

    started = time.perf_counter()
    try:
        if tasks:
            compute["jobs"], started_ray = _start_ray(ray, opts)
            print(f"{opts.movements}: {len(movements)} movements, "
                  f"{len({m.key for m in movements if m.key})} distinct routes, "
                  f"{len(tasks)} plans to make on {compute['jobs']} workers "
                  f"({compute['address']} Ray)", file=err, flush=True)
            try:
                run_tasks(ray, tasks, params, compute["jobs"], on_result)
            finally:
                if started_ray:
                    ray.shutdown()
        progress.close()
    finally:
        journal.close()
    compute["wall_time_s"] = time.perf_counter() - started
    ordered = [rows[(m.index, e)] for m in movements for e in epsilons]
    return _write_outputs(out, opts, movements, epsilons, ordered, compute)


def _write_outputs(out: Path, opts: BatchOptions, movements: list[Movement],
                   epsilons: list[float], rows: list[MovementRow],
                   compute: Compute) -> BatchSummary:
    batch_results.write_parquet(rows, str(out / "movements.parquet"))
    batch_results.write_csv(rows, str(out / "movements.csv"))
    primary = epsilons[0]
    summary: BatchSummary = {
        "movements_file": str(opts.movements), "movements": len(movements),
        "distinct_routes": len({m.key for m in movements if m.key}),
        "settings": epsilons, "primary_epsilon": primary,
        "per_setting": [batch_results.setting_summary(rows, e) for e in epsilons],
        "engine_taxi_assumptions": A320_ENGINE.assumptions(),
        "compute": compute,
        "files": ["movements.parquet", "movements.csv", "summary.json",
                  "fuel_vs_length.png", "cumulative_fuel.png"],
    }
    batch_figures.plot_fuel_vs_length(rows, primary, str(out / "fuel_vs_length.png"))
    batch_figures.plot_cumulative_fuel(rows, primary, str(out / "cumulative_fuel.png"))
    if opts.pareto:
        summary["front"] = batch_results.day_front(rows, epsilons)
        batch_figures.plot_pareto(rows, summary["front"], str(out / "pareto.png"))
        summary["files"].append("pareto.png")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def summary_lines(summary: BatchSummary) -> list[str]:
    """The day's totals and the saving against engine taxi, for the terminal."""
    c, eng = summary["compute"], summary["engine_taxi_assumptions"]
    lines = [f"{summary['movements_file']}: {summary['movements']} movements, "
             f"{summary['distinct_routes']} distinct routes; {c['tasks']} plans in "
             f"{c['wall_time_s']:.0f} s on {c['jobs']} workers ({c['rows_resumed']} rows resumed)"]
    for s in summary["per_setting"]:
        tot, sav, eng_kg = s["totals_planned"], s["saving"], s["engine_taxi_kg"]
        kinds = ", ".join(f"{k} {n}" for k, n in s["failed_by_kind"].items())
        lines.append(f"epsilon {s['epsilon']:g}: planned {s['planned']}, failed {s['failed']}"
                     + (f" ({kinds})" if kinds else ""))
        lines += [f"  {n} x {reason}" for reason, n in list(s["failure_reasons"].items())[:5]]
        if s["planned"]:
            lines.append(f"  e-taxi: {tot['fuel_kg']:,.0f} kg APU fuel (idle "
                         f"{tot['fuel_idle_kg']:,.0f}, drive {tot['fuel_drive_kg']:,.0f}), "
                         f"{tot['travel_time_s'] / 3600:.1f} h taxiing, "
                         f"{tot['route_length_m'] / 1e3:,.0f} km")
            lines.append(f"  engine taxi ({eng['engine']} at idle, {eng['idle_fuel_flow']} kg/s "
                         f"per engine, same time): two engines {eng_kg['two_engines']:,.0f} kg, "
                         f"one engine {eng_kg['one_engine']:,.0f} kg")
            lines.append(f"  saving: {sav['vs_two_engines_kg']:,.0f} kg "
                         f"({sav['vs_two_engines_pct']:.1f} %) against two engines, "
                         f"{sav['vs_one_engine_kg']:,.0f} kg ({sav['vs_one_engine_pct']:.1f} %) "
                         f"against one")
    return lines
