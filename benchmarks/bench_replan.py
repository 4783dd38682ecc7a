"""Replanning latency: the core's, cold against warm-started.

Core: the route is loaded; a fuel-optimal plan from the start of the route (default params)
is the previous plan. At 1/4, 1/2 and 3/4 of the route the rest is replanned from the
previous plan's state there (its speed and held acceleration: StartState), cold and
warm-started from the previous plan (plan_route(warm=...)); the latency is plan_route's wall
time (grid preparation, the sequential convex loop, post-processing and verification), the
median and worst of --repeats. On the reference route and on YSSY_r1 (3.2 km, from
../shared/data/routes; left out with a message if absent).

Node (node_latency): the planner node in-process over real DDS (Fast DDS, localhost), on
simulated time that this benchmark publishes on /clock (use_sim_time, replan_period 0.1 s).
After the node's first plan, the benchmark sets the clock to the plan's time at 1/4, 1/2
and 3/4 of the route (in turn, --repeats rounds) and publishes one odometry message there,
NODE_LAG m behind the plan's position (so a replan is due); the clock then runs at the wall
clock's rate. The latency is the wall time from publishing that odometry to receiving the
setpoints stamped with its stamp: the replan check's cadence, the solve process (the warm
replan, pickling both ways) and DDS.

Each measurement is a function returning its rows; the JSON holds them per section ("core",
"node"), beside "machine".

Run: `.venv/bin/python benchmarks/bench_replan.py [--repeats 3] [--json out.json]`.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # threads slow the banded solves here

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from machine import cpu_model  # noqa: E402

from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import Plan, plan_route  # noqa: E402
from taxi_planner.route.load import RouteInput, load_route  # noqa: E402
from taxi_planner.route.schedule import StartState  # noqa: E402

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "routes"
SHARES = (0.25, 0.5, 0.75)  # replan points, as shares of the route length


def machine() -> dict:
    """Where the numbers come from: platform, CPU model and count, load, library versions."""
    import clarabel
    import scipy

    cpu = cpu_model()
    return {"platform": platform.platform(), "cpu": cpu, "cpu_count": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0], "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__,
            "clarabel": clarabel.__version__,
            "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}


def routes() -> list[tuple[str, RouteInput]]:
    """The reference route and, where ../shared has it, YSSY_r1."""
    out = [("reference", load_route("reference"))]
    yssy = SHARED / "YSSY_r1.geojson"
    if yssy.exists():
        out.append(("YSSY_r1", load_route(str(yssy))))
    else:
        print(f"YSSY_r1 left out: {yssy} is absent")
    return out


def state_at(plan: Plan, share: float) -> StartState:
    """The previous plan's state at `share` of its route: s (m), speed, held acceleration."""
    s = share * float(plan.grid.s[-1])
    k = int(np.searchsorted(plan.grid.s, s, side="right")) - 1
    return StartState(s, float(np.interp(s, plan.grid.s, plan.v)), float(plan.a[k]))


def timed(repeats: int, *args, **kwargs) -> tuple[list[float], Plan]:
    """plan_route's wall times (s) over `repeats` calls, and the last plan."""
    times, plan = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = plan_route(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return times, plan


def core_latency(repeats: int) -> list[dict]:
    """Per route and replan point: cold and warm replan latency (ms: median, worst),
    solves, and the warm replan's time and fuel relative to the cold one's."""
    params = Params()
    rows = []
    print(f"core replanning latency, plan_route wall time, median / worst of {repeats}")
    print(f"{'route':>10} {'share':>5} {'s m':>7} {'points':>6} {'cold ms':>15} {'solves':>6} "
          f"{'warm ms':>15} {'solves':>6} {'speed-up':>8} {'d time':>9} {'d fuel':>9} "
          f"{'prep/build/solve ms':>19}")
    for name, route in routes():
        # not timed: the first plan of a process also pays for loading the compiled code
        previous = plan_route(route, params)
        for share in SHARES:
            start = state_at(previous, share)
            cold_t, cold = timed(repeats, route, params, start=start)
            warm_t, warm = timed(repeats, route, params, start=start, warm=previous)
            r = {"route": name, "share": share, "s_m": start.s, "speed_mps": start.speed,
                 "acceleration_mps2": start.acceleration, "points": warm.grid.n_points,
                 "cold_median_ms": statistics.median(cold_t) * 1e3,
                 "cold_worst_ms": max(cold_t) * 1e3, "cold_solves": cold.summary["iterations"],
                 "warm_median_ms": statistics.median(warm_t) * 1e3,
                 "warm_worst_ms": max(warm_t) * 1e3, "warm_solves": warm.summary["iterations"],
                 "warm_start": warm.summary["warm_start"],
                 # of the last warm replan: route preparation, conic builds, solver
                 "warm_prepare_ms": warm.summary["prepare_time_s"] * 1e3,
                 "warm_build_ms": warm.summary["build_time_s"] * 1e3,
                 "warm_solve_ms": warm.summary["solve_time_s"] * 1e3,
                 "warm_start_fallback": warm.summary.get("warm_start_fallback"),
                 "cold_travel_time_s": cold.summary["travel_time_s"],
                 "cold_fuel_kg": cold.summary["fuel_kg"],
                 "travel_time_rel": warm.summary["travel_time_s"] / cold.summary["travel_time_s"]
                 - 1, "fuel_rel": warm.summary["fuel_kg"] / cold.summary["fuel_kg"] - 1}
            rows.append(r)
            print(f"{name:>10} {share:5.2f} {start.s:7.0f} {r['points']:6d} "
                  f"{r['cold_median_ms']:7.0f} / {r['cold_worst_ms']:5.0f} {r['cold_solves']:6d} "
                  f"{r['warm_median_ms']:7.0f} / {r['warm_worst_ms']:5.0f} {r['warm_solves']:6d} "
                  f"{r['cold_median_ms'] / r['warm_median_ms']:7.1f}x "
                  f"{r['travel_time_rel']:9.1e} {r['fuel_rel']:9.1e} "
                  f"{r['warm_prepare_ms']:5.0f} {r['warm_build_ms']:5.0f} {r['warm_solve_ms']:6.0f}"
                  + ("" if r["warm_start"] else f"  cold fallback: {r['warm_start_fallback']}"),
                  flush=True)
    return rows


NODE_LAG = 20.0  # m behind the plan: the odometry that makes the node replan


def node_latency(repeats: int) -> list[dict]:
    """Per route and replan point: odometry message to replanned setpoints, wall ms."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rows = []
    print(f"node replanning latency: odometry {NODE_LAG:.0f} m behind the plan to replanned "
          f"setpoints, wall ms over {repeats} rounds")
    for name, route in routes():
        bench = _NodeBench()
        try:
            rows += bench.run(name, route, repeats)
        finally:
            bench.close()
        for share in SHARES:
            lat = [r["latency_ms"] for r in rows if r["route"] == name and r["share"] == share]
            print(f"{name:>10} {share:5.2f}  median {statistics.median(lat):7.0f} ms, worst "
                  f"{max(lat):7.0f} ms", flush=True)
    return rows


class _NodeBench:
    """A planner node on simulated time, and a probe that owns the clock and the odometry."""

    def __init__(self):
        import rclpy
        from nav_msgs.msg import Odometry
        from nav_msgs.msg import Path as PathMsg
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rosgraph_msgs.msg import Clock
        from trajectory_msgs.msg import JointTrajectory

        from taxi_planner.ros.convert import LATCHED
        from taxi_planner.ros.planner_node import PlannerNode

        self.rclpy, self.Clock, self.Odometry = rclpy, Clock, Odometry
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=231)  # apart from the tests (< 230)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.planner = PlannerNode(context=self.ctx, parameter_overrides=[
            Parameter("use_sim_time", value=True), Parameter("replan_period", value=0.1)])
        self.probe = rclpy.create_node("bench_replan", context=self.ctx)
        self.setpoints: list = []  # (wall s received, message)
        self.profile = None  # the latest plan's speed_profile
        self.probe.create_subscription(JointTrajectory, "setpoints", lambda m: self.setpoints
                                       .append((time.perf_counter(), m)), LATCHED)
        self.probe.create_subscription(PathMsg, "speed_profile", self._on_profile, LATCHED)
        self.clock = self.probe.create_publisher(Clock, "/clock", 10)
        self.odom = self.probe.create_publisher(Odometry, "odom", 10)
        self.route_pub = self.probe.create_publisher(PathMsg, "route", LATCHED)
        for node in (self.planner, self.probe):
            self.ex.add_node(node)
        self.base = (1_000 * 1_000_000_000, time.perf_counter())  # sim ns at a wall time

    def _on_profile(self, msg) -> None:
        if msg.poses:
            self.profile = msg

    def tick(self) -> int:
        """Publish the simulated clock (running at the wall clock's rate), spin once."""
        now = self.base[0] + int((time.perf_counter() - self.base[1]) * 1e9)
        self.clock.publish(self.Clock(clock=_time(now)))
        self.ex.spin_once(timeout_sec=0.005)
        return now

    def until(self, cond, timeout: float = 300.0) -> None:
        end = time.perf_counter() + timeout
        while not cond():
            if time.perf_counter() > end:
                raise TimeoutError("the planner node did not answer")
            self.tick()

    def stamped(self, stamp: int):
        """The wall time the setpoints stamped `stamp` (ns) arrived, or None."""
        from taxi_planner.ros.convert import to_nanoseconds

        return next((w for w, m in self.setpoints if to_nanoseconds(m.header.stamp) == stamp),
                    None)

    def run(self, name: str, route: RouteInput, repeats: int) -> list[dict]:
        from taxi_planner.ros.convert import route_to_path

        for _ in range(20):
            self.tick()
        rows = []
        for rnd in range(repeats):  # each round from a new first plan of the route
            self.profile = None
            # the clock on by 10 s: the last odometry is stale, so the route is planned anew
            self.base = (self.tick() + 10_000_000_000, time.perf_counter())
            self.route_pub.publish(route_to_path(route, "map", _time(self.tick())))
            self.until(lambda: self.profile is not None)
            first = _poses(self.profile)[0]  # the first plan's positions
            for share in SHARES:
                # the point at `share` of the route, on the served (latest) plan: its time
                # there, and the position NODE_LAG m behind it
                target = first[int(np.searchsorted(_arc(first), share * _arc(first)[-1]))]
                xy, t = _poses(self.profile)
                s = _arc(xy)
                k = int(np.argmin(np.hypot(*(xy - target).T)))
                j = int(np.searchsorted(s, s[k] - NODE_LAG))
                self.base = (int(t[k]), time.perf_counter())
                stamp = self.tick()
                msg = self.Odometry()
                msg.header.stamp, msg.header.frame_id = _time(stamp), "map"
                msg.pose.pose.position.x, msg.pose.pose.position.y = map(float, xy[j])
                msg.twist.twist.linear.x = float(
                    (s[k + 1] - s[k - 1]) / (t[k + 1] - t[k - 1]) * 1e9)
                sent = time.perf_counter()
                self.odom.publish(msg)
                self.until(lambda stamp=stamp: self.stamped(stamp) is not None
                           and _poses(self.profile)[1][0] == stamp)  # and its profile
                rows.append({"route": name, "round": rnd, "share": share,
                             "latency_ms": (self.stamped(stamp) - sent) * 1e3})
        return rows

    def close(self) -> None:
        self.ex.shutdown()
        self.planner.destroy_node()
        self.probe.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def _poses(profile) -> tuple[np.ndarray, np.ndarray]:
    """A speed_profile's positions (m) and stamps (ns)."""
    from taxi_planner.ros.convert import to_nanoseconds

    return (np.array([(p.pose.position.x, p.pose.position.y) for p in profile.poses]),
            np.array([to_nanoseconds(p.header.stamp) for p in profile.poses]))


def _arc(xy: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def _time(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="plans per measurement")
    parser.add_argument("--json", help="write the machine and every row here")
    args = parser.parse_args()
    where = machine()
    print(f"machine: {where['cpu']}, {where['cpu_count']} CPUs, {where['platform']}, load "
          f"{where['load_average_1min']:.2f}, OPENBLAS_NUM_THREADS={where['openblas_threads']}")
    out = {"machine": where, "core": core_latency(args.repeats),
           "node": node_latency(args.repeats)}
    out["machine"]["load_average_1min_after"] = os.getloadavg()[0]
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
