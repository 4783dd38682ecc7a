"""Batch throughput on Ray: movements per second for 1 and 2 workers, and Ray's overhead.

    .venv/bin/python benchmarks/bench_batch.py [--movements FILE] [--first N] [--workers 1 2]

Plans the first N movements of the day (default: the STR day, N = 60) with `taxi-plan batch`'s
engine, once per worker count, in one local Ray started with as many CPUs as the largest count.
Reports wall time (actors started, routes planned, results back; ray.init excluded), movements
and plans per second, and the speed-up over 1 worker. Ray's overhead per task two ways: the
round trip of a no-op actor call (sequential, and pipelined), and, for 1 worker, the wall time
less the plans' own latencies (measured inside the workers), per task. CPU seconds per plan
(measured in the workers) hardly depend on other load, so projections use them. Other load on
the machine changes every wall time here: the script prints the load average before and after.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from machine import describe

from taxi_planner.apps.batch import BatchOptions, import_ray, run_batch
from taxi_planner.apps.batch_worker import PlannerWorker
from taxi_planner.params import Params

DAY = Path(__file__).resolve().parents[2] / "shared" / "data" / "days" / "STR_day.geojson"


def ray_overhead(ray, calls: int) -> dict:
    """No-op actor round trips in ms: one at a time, and `calls` in flight at once."""
    actor = ray.remote(num_cpus=1)(PlannerWorker).remote(Params())
    ray.get(actor.ping.remote())  # started and warm
    times = []
    for _ in range(calls):
        t = time.perf_counter()
        ray.get(actor.ping.remote())
        times.append(time.perf_counter() - t)
    t = time.perf_counter()
    ray.get([actor.ping.remote() for _ in range(calls)])
    pipelined = (time.perf_counter() - t) / calls
    ray.kill(actor)
    return {"sequential_ms_median": 1e3 * statistics.median(times),
            "pipelined_ms_per_call": 1e3 * pipelined}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--movements", default=str(DAY))
    ap.add_argument("--first", type=int, default=60, help="plan the first N movements")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--calls", type=int, default=200, help="no-op calls for the overhead")
    ap.add_argument("--json", help="write the results as JSON to this file")
    args = ap.parse_args()
    features = json.loads(Path(args.movements).read_text())["features"][: args.first]
    ray = import_ray()
    load_before = os.getloadavg()
    os.environ.setdefault("RAY_worker_niceness", "0")  # as taxi-plan batch starts a local Ray
    ray.init(num_cpus=max(args.workers), include_dashboard=False, logging_level="ERROR",
             log_to_driver=False, object_store_memory=128 * 1024**2)
    results = {"machine": describe("ray"),
               "movements": len(features), "load_average_before": load_before, "runs": []}
    with tempfile.TemporaryDirectory() as tmp:
        day = Path(tmp) / "slice.geojson"
        day.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
        results["ray_overhead"] = ray_overhead(ray, args.calls)
        for workers in args.workers:
            opts = BatchOptions(str(day), str(Path(tmp) / f"out{workers}"), jobs=workers)
            summary = run_batch(opts, io.StringIO())
            c = summary["compute"]
            planned = summary["per_setting"][0]["planned"]
            results["runs"].append({
                "workers": workers, "wall_s": c["wall_time_s"], "plans": c["tasks"],
                "planned": planned, "movements_per_s": len(features) / c["wall_time_s"],
                "plans_per_s": c["tasks"] / c["wall_time_s"],
                "plan_latency_sum_s": c["plan_latency_sum_s"],
                "cpu_s_per_plan": c["plan_cpu_sum_s"] / max(c["tasks"], 1),
                "overhead_per_task_ms": 1e3 * (c["wall_time_s"] - c["plan_latency_sum_s"]
                                               / workers) / c["tasks"]})
    ray.shutdown()
    results["load_average_after"] = os.getloadavg()
    base = results["runs"][0]["movements_per_s"]
    print(f"{results['machine']}; first {len(features)} movements of {args.movements}")
    print(f"load average before {load_before[0]:.1f}, after "
          f"{results['load_average_after'][0]:.1f} (other work on the machine slows all rows)")
    print(f"{'workers':>8}{'wall [s]':>10}{'plans':>7}{'mov/s':>8}{'plans/s':>9}"
          f"{'speed-up':>10}{'sum of plans [s]':>18}{'CPU/plan [s]':>14}"
          f"{'overhead/task [ms]':>20}")
    for r in results["runs"]:
        print(f"{r['workers']:>8}{r['wall_s']:>10.1f}{r['plans']:>7}{r['movements_per_s']:>8.3f}"
              f"{r['plans_per_s']:>9.3f}{r['movements_per_s'] / base:>10.2f}"
              f"{r['plan_latency_sum_s']:>18.1f}{r['cpu_s_per_plan']:>14.2f}"
              f"{r['overhead_per_task_ms']:>20.1f}")
    o = results["ray_overhead"]
    print(f"Ray no-op actor call: {o['sequential_ms_median']:.2f} ms round trip, "
          f"{o['pipelined_ms_per_call']:.3f} ms per call pipelined")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
