"""`taxi-demo`: route publisher, planner and mock aircraft in one process over real DDS.

One executor, localhost-only discovery and a private domain id. The route is published, the
planner plans it, the mock aircraft drives the plan in fast simulated time, and the planned
and executed time and fuel are printed side by side. Disturbances (a hold, a motor derating,
a resistive force) and a deadline run the loop on the mock's simulated clock.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from ..apps.support import OneLineArgumentParser, report, write_json
from ..errors import InfeasibleError, InputError
from ..params import check_value
from ..sim.disturbances import Disturbances
from .convert import LATCHED, to_nanoseconds
from .mock_aircraft_node import MockAircraftNode
from .planner_node import PlannerNode
from .route_publisher_node import RoutePublisherNode, check_arrive_by

FAST = 2000.0  # default time scale: as fast as it runs
ONLINE = 20.0  # default time scale with disturbances or a deadline (the planner replans)


def _values(msg) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


def _num(text: str | None):
    return None if text in (None, "None", "null") else float(text)


def _stamp_ns(text: str) -> int:
    """A stamp as stamp_text writes it ("sec.nanosec") in nanoseconds."""
    sec, _, nanosec = text.partition(".")
    return int(sec) * 1_000_000_000 + int(nanosec)


def _mock_overrides(d: Disturbances, time_scale: float, online: bool) -> list[Parameter]:
    out = [Parameter("time_scale", value=float(time_scale))]
    if online:
        out.append(Parameter("pause_while_planning", value=True))
    for name in ("hold_s", "hold_duration", "derate_time", "derate_factor", "resistive_force"):
        value = getattr(d, name)
        out.append(Parameter(name, value="null" if value is None else float(value)))
    return out


def run_demo(route: str = "reference", epsilon: float | None = None,
             heat_limit: float | None = None, time_scale: float | None = None,
             timeout: float = 900.0, progress=None,
             disturbances: Disturbances | None = None, arrive_by: float | None = None,
             replan: bool = True) -> dict:
    """Run the closed loop; returns the summary dict.

    disturbances: the mock aircraft's (hold, derating, resistive force); arrive_by: a
    deadline at the route's end, s after the route's stamp; replan: False sets the planner's
    replan_period to 0. With any of these the planner runs on the mock's simulated time
    (use_sim_time), the mock pauses while the planner plans, and time_scale defaults to
    ONLINE instead of FAST. A derating is passed on to the planner (motor.torque_max times
    the factor) when the mock's torque limit drops.

    Raises InputError for a bad route, InfeasibleError when the planner reports one, and
    TimeoutError if the aircraft has not arrived within `timeout` wall seconds.
    """
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    d = disturbances or Disturbances()
    online = d != Disturbances() or arrive_by is not None or not replan
    if time_scale is None:
        time_scale = ONLINE if online else FAST
    overrides = _planner_overrides(epsilon, heat_limit, online, replan)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=150 + os.getpid() % 80)
    nodes: list[Node] = []
    executor = SingleThreadedExecutor(context=ctx)
    try:
        mock = MockAircraftNode(context=ctx, parameter_overrides=_mock_overrides(
            d, time_scale, online))
        nodes.append(mock)
        # the route is stamped on the simulated clock, which the mock starts now
        publisher = RoutePublisherNode(route, stamp=mock.sim_stamp(), arrive_by=arrive_by,
                                       context=ctx)
        nodes.append(publisher)
        planner = PlannerNode(context=ctx, parameter_overrides=overrides)
        nodes.append(planner)
        probe = rclpy.create_node("taxi_demo", context=ctx)
        nodes.append(probe)
        got: dict = {}
        replans: list[dict] = []  # the values of each replanned status
        plans: list[dict] = []  # per setpoints message: its start and peak motor torque

        def on_status(msg: DiagnosticArray) -> None:
            got["plan"] = msg
            if _values(msg).get("state") == "replanned":
                replans.append(_values(msg))

        def on_setpoints(msg: JointTrajectory) -> None:
            if msg.points:
                plans.append({"stamp_ns": to_nanoseconds(msg.header.stamp), "peak_torque_nm":
                              max(abs(e) for p in msg.points for e in p.effort[1:3])})

        probe.create_subscription(DiagnosticArray, "plan_status", on_status, LATCHED)
        probe.create_subscription(JointTrajectory, "setpoints", on_setpoints, LATCHED)
        probe.create_subscription(DiagnosticArray, "tracking_status",
                                  lambda m: got.__setitem__("track", m), LATCHED)
        for node in nodes:
            executor.add_node(node)
        _spin_to_arrival(executor, got, planner, d, publisher.route, timeout, progress)
        return _summary(got, replans, plans, publisher.message, arrive_by, replan, d)
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=ctx)


def _planner_overrides(epsilon: float | None, heat_limit: float | None, online: bool,
                       replan: bool) -> list[Parameter]:
    """The planner's parameters for the demo: epsilon, heat_limit (N^2 m^2 s), use_sim_time when
    online, replan_period 0 (s) without replanning."""
    overrides = []
    if epsilon is not None:
        overrides.append(Parameter("planner.epsilon", value=float(epsilon)))
    if heat_limit is not None:
        overrides.append(Parameter("planner.heat_limit", value=float(heat_limit)))
    if online:
        overrides.append(Parameter("use_sim_time", value=True))
    if not replan:
        overrides.append(Parameter("replan_period", value=0.0))
    return overrides


def _spin_to_arrival(executor, got: dict, planner: PlannerNode, d: Disturbances, route,
                     timeout: float, progress) -> None:
    """Spin until the mock aircraft reports arrival; raise on a planner error or after
    `timeout` wall seconds. A derating is passed on to the planner (motor.torque_max, N m)."""
    torque_max = planner.get_parameter("motor.torque_max").value
    derated = d.derate_time is None
    length = float(np.sum(np.hypot(np.diff(route.x), np.diff(route.y))))
    end, last_print = time.monotonic() + timeout, 0.0
    while True:
        executor.spin_once(timeout_sec=0.05)
        plan = got.get("plan")
        if plan is not None and plan.status[0].level == DiagnosticStatus.ERROR and not \
                plan.status[0].message.startswith("replan failed"):  # else the plan stays
            reason = plan.status[0].message
            raise (InfeasibleError if reason.startswith("infeasible") else InputError)(reason)
        track = got.get("track")
        if track is not None and _values(track).get("arrived") == "True":
            break
        if not derated and track is not None and _num(_values(track).get(
                "torque_limit_nm")) not in (None, torque_max):
            # the integrator tells the planner (which replans on a parameter change)
            planner.set_parameters([Parameter("motor.torque_max",
                                              value=d.derate_factor * torque_max)])
            derated = True
        if time.monotonic() > end:
            raise TimeoutError(f"the closed loop did not finish within {timeout:.0f} s")
        if progress and track is not None and "sim_time_s" in _values(track) \
                and time.monotonic() - last_print > 0.5:
            v = _values(track)
            print(f"\r{v['state']:>7}: t = {float(v['sim_time_s']):6.1f} s, "
                  f"s = {float(v['along_track_s_m']):6.0f} / {length:.0f} m, "
                  f"cross-track {float(v['cross_track_error_m']):+.2f} m", end="",
                  file=progress, flush=True)
            last_print = time.monotonic()
    if progress:
        print(file=progress)


def _summary(got: dict, replans: list[dict], plans: list[dict], route_msg, arrive_by,
             replan: bool, d: Disturbances) -> dict:
    """The run's summary from the last plan_status and tracking_status (s, kg, m, degC)."""
    planned, executed = _values(got["plan"]), _values(got["track"])
    route_ns = to_nanoseconds(route_msg.header.stamp)
    arrival = (_stamp_ns(executed["run_started_stamp"]) - route_ns) * 1e-9 + _num(
        executed["travel_time_s"])
    return {
        "replans": [{"reason": r["reason"], "start_s_m": _num(r["start_s_m"]),
                     "speed_jump_mps": _num(r["speed_jump_mps"]),
                     "start_speed_from": r["start_speed_from"],
                     "latency_ms": _num(r["latency_ms"]),
                     "solve_time_ms": _num(r["solve_time_ms"]),
                     "deadline": r.get("deadline")} for r in replans],
        "plans": [{"start_s": (p["stamp_ns"] - route_ns) * 1e-9,
                   "peak_torque_nm": p["peak_torque_nm"]} for p in plans],
        "planned": {"travel_time_s": _num(planned["travel_time_s"]),
                    "fuel_kg": _num(planned["fuel_kg"])},
        "deadline_s": arrive_by,
        "replanning": replan,
        "disturbances": dict(vars(d)),
        "executed": {
            "travel_time_s": _num(executed["travel_time_s"]),
            "arrival_s": arrival,
            "arrival_vs_deadline_s": None if arrive_by is None else arrival - arrive_by,
            "plans": int(executed["plans"]),
            "fuel_kg": _num(executed["fuel_kg"]),
            "fuel_drive_kg": _num(executed["fuel_drive_kg"]),
            "hold_started_s": _num(executed["hold_started_s"]),
            "hold_released_s": _num(executed["hold_released_s"]),
            "hold_stopped_at_m": _num(executed["hold_stopped_at_m"]),
            "final_position_error_m": _num(executed["final_position_error_m"]),
            "max_cross_track_error_m": _num(executed["max_cross_track_error_m"]),
            "max_motor_temperature_c": {
                "left": _num(executed["max_temperature_left_c"]),
                "right": _num(executed["max_temperature_right_c"])}},
    }


def _print_summary(result: dict, out) -> None:
    p, e = result["planned"], result["executed"]
    temp = e["max_motor_temperature_c"]
    print(f"{'':10}{'time [s]':>10}{'fuel [kg]':>11}", file=out)
    print(f"{'planned':10}{p['travel_time_s']:10.1f}{p['fuel_kg']:11.3f}", file=out)
    print(f"{'executed':10}{e['travel_time_s']:10.1f}{e['fuel_kg']:11.3f}", file=out)
    print(f"final position error {e['final_position_error_m']:.2f} m, max cross-track error "
          f"{e['max_cross_track_error_m']:.2f} m, max motor temperature L/R "
          f"{temp['left']:.1f} / {temp['right']:.1f} degC", file=out)
    print(f"plans received {e['plans']}, drive fuel {e['fuel_drive_kg']:.3f} kg", file=out)
    if e["hold_started_s"] is not None:
        print(f"held at s = {e['hold_stopped_at_m']:.1f} m from t = {e['hold_started_s']:.1f} "
              f"to {e['hold_released_s']:.1f} s", file=out)
    if result["deadline_s"] is not None:
        print(f"arrived {e['arrival_s']:.1f} s after the route's stamp, deadline "
              f"{result['deadline_s']:.1f} s ({e['arrival_vs_deadline_s']:+.1f} s)", file=out)


def _pair(text: str, option: str, names: tuple[str, str]) -> tuple[float, float]:
    """'A:B' as two numbers; InputError naming the option."""
    a, sep, b = text.partition(":")
    try:
        if not sep:
            raise ValueError
        return float(a), float(b)
    except ValueError:
        raise InputError(f"{option} {text!r}: expected {names[0]}:{names[1]}") from None


def disturbances_from_args(args) -> Disturbances:
    """The mock's disturbances from --hold, --derate and --resistive-force; InputError
    naming the option."""
    values = {}
    for option, given, names in (("--hold", args.hold, ("hold_s", "hold_duration")),
                                 ("--derate", args.derate, ("derate_time", "derate_factor"))):
        if given is not None:
            pair = dict(zip(names, _pair(given, option, ("S", "SECONDS") if option == "--hold"
                                         else ("T", "K"))))
            try:
                Disturbances(**pair)
            except InputError as exc:
                raise InputError(f"{option}: {exc}") from None
            values.update(pair)
    if args.resistive_force is not None:
        try:
            Disturbances(resistive_force=args.resistive_force)
        except InputError as exc:
            raise InputError(f"--resistive-force: {exc}") from None
        values["resistive_force"] = args.resistive_force
    return Disturbances(**values)


def main(argv: list[str] | None = None) -> int:
    parser = OneLineArgumentParser(prog="taxi-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--route", default="reference",
                        help="reference, a .csv (x,y in m) or a .geojson (lon/lat)")
    parser.add_argument("--json", help="write the summary JSON to FILE, or - for stdout")
    parser.add_argument("--epsilon", type=float, help="objective weight, 1 = time, 0 = fuel")
    parser.add_argument("--heat-limit", type=float, help="heat budget in N^2 m^2 s")
    parser.add_argument("--time-scale", type=float,
                        help=f"simulated seconds per wall second (default {FAST:g}: as fast "
                        f"as it runs; {ONLINE:g} with the options below)")
    parser.add_argument("--hold", metavar="S:SECONDS",
                        help="ground control holds the aircraft SECONDS at route s = S m")
    parser.add_argument("--derate", metavar="T:K",
                        help="from T s after the start the motor torque bound is K times "
                        "motor.torque_max (the planner is told)")
    parser.add_argument("--resistive-force", type=float, metavar="N",
                        help="constant force against the motion in N (headwind, upslope)")
    parser.add_argument("--arrive-by", type=float, metavar="SECONDS",
                        help="deadline at the route's end, s after the route's stamp")
    parser.add_argument("--no-replan", action="store_true",
                        help="the planner does not replan (replan_period 0)")
    try:
        args = parser.parse_args(argv)
        if args.epsilon is not None:
            check_value("planner", "epsilon", args.epsilon, "--")
        if args.heat_limit is not None:
            check_value("planner", "heat_limit", args.heat_limit, "--")
        if args.time_scale is not None and not args.time_scale > 0:
            raise InputError(f"--time-scale = {args.time_scale} must be positive")
        disturbances = disturbances_from_args(args)
        arrive_by = check_arrive_by(args.arrive_by, "--arrive-by")
        out = sys.stderr if args.json == "-" else sys.stdout
        result = run_demo(args.route, args.epsilon, args.heat_limit, args.time_scale,
                          progress=sys.stderr, disturbances=disturbances,
                          arrive_by=arrive_by, replan=not args.no_replan)
        _print_summary(result, out)
        if args.json:
            write_json(result, args.json)
    except Exception as exc:  # noqa: BLE001 - one line and an exit code, never a traceback
        return report(exc, sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
